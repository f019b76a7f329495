"""Small array helpers shared by the result objects."""

from __future__ import annotations

import numpy as np


def read_only(a, dtype=None) -> np.ndarray:
    """Return a read-only copy of ``a`` (optionally cast to ``dtype``): results are shared through caches,
    so nobody may mutate them in place."""
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out

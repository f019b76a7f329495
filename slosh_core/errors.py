"""The project's runtime-outcome errors (a leaf: it imports nothing of slosh_core).

Bad input is a ``ValueError`` (CLI exit 2); a valid input whose response leaves the model's domain or
diverges is a :class:`ModelError`, a ``RuntimeError`` (CLI exit 3, through
:class:`~slosh_core.integrate.IntegrationError`).
"""

from __future__ import annotations

import math


class ModelError(RuntimeError):
    """The state left the model's domain at time ``t`` (nondimensional): it is not finite, the mass matrix
    is not positive definite, or a coordinate exceeds the amplitude bound (the response diverged).

    A runtime outcome of valid input, not bad input: deliberately not a ``ValueError``.
    """

    def __init__(self, message: str, t: float = math.nan):
        super().__init__(message)
        self.t = t

"""Linear analysis: natural sloshing frequencies ``ν_n`` and the coupled frequencies ``ν_a, ν_b`` of (X, q1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

from .coefficients import slosh_coefficients
from .params import SystemParams


@dataclass(frozen=True)
class LinearFrequencies:
    """Undamped nondimensional frequencies (units of ``sqrt(k/M)``): ``nu`` per mode, ``nu_a < nu_b`` of the
    coupled (X, q1) pair, and ``nu_structure = 1/sqrt(1 + μ)`` of the structure with frozen liquid."""

    nu: tuple[float, ...]
    nu_a: float
    nu_b: float
    nu_structure: float


def linear_frequencies(params: SystemParams) -> LinearFrequencies:
    """Return the :class:`LinearFrequencies` of ``params`` from the linearized Lagrangian."""
    c = slosh_coefficients(params)
    i1 = c.modes.index((1, 1, "cos"))
    mass = np.array([[1 + params.mu, c.coupling_x[i1]], [c.coupling_x[i1], c.M0[i1, i1]]])
    stiffness = np.diag([1.0, c.K[i1, i1]])
    low, high = np.sqrt(eigh(stiffness, mass, eigvals_only=True))
    return LinearFrequencies(tuple(float(v) for v in c.nu), float(low), float(high), float(1 / np.sqrt(1 + params.mu)))

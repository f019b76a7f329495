"""Bessel sloshing modes of an upright circular cylinder and a quadrature rule on its cross-section.

Lengths are in units of the tank diameter ``d`` (radius ``a = 1/2``). Mode ``(m, n, cs)`` is
``ψ = A J_m(k r) cos(mθ)`` (``cs='cos'``) or ``sin(mθ)``, with ``k a = j'_{m,n}`` the n-th positive zero
of ``J_m'`` (zero normal velocity at the wall) and ``A`` such that ``(1/S)∫_S ψ² dS = 1``, ``S = πa²``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.special import jn_zeros, jnp_zeros, jv, jvp

from .params import Mode

RADIUS = 0.5
"""Tank radius in units of the diameter."""


def bessel_prime_zero(m: int, n: int) -> float:
    """Return ``j'_{m,n}``, the n-th positive zero of ``J_m'`` (for m = 0, the zeros of ``J_1``)."""
    return float(jn_zeros(1, n)[-1] if m == 0 else jnp_zeros(m, n)[-1])


def wave_number(mode: Mode, radius: float = RADIUS) -> float:
    """Return the radial wave number ``k`` (1/length) of ``mode``: ``k a = j'_{m,n}``."""
    return bessel_prime_zero(mode[0], mode[1]) / radius


def normalization(mode: Mode, radius: float = RADIUS) -> float:
    """Return ``A`` with ``(1/S)∫ψ² dS = 1``, from ``∫_0^a J_m(kr)² r dr = a²/2 (1 - m²/(ka)²) J_m(ka)²``."""
    m = mode[0]
    ka = bessel_prime_zero(m, mode[1])
    radial = radius**2 / 2 * (1 - m**2 / ka**2) * jv(m, ka) ** 2
    angular = 2 * np.pi if m == 0 else np.pi
    return float(np.sqrt(np.pi * radius**2 / (radial * angular)))


@dataclass(frozen=True)
class DiscQuadrature:
    """Nodes and weights on the disc ``r < a``: Gauss–Legendre in ``r`` (weight ``r dr``), uniform in ``θ``.

    The θ rule is exact for trigonometric polynomials of degree below ``n_theta``; the r rule converges
    spectrally for the smooth (entire) Bessel integrands. ``w`` already contains ``r dr dθ``.
    """

    r: np.ndarray
    theta: np.ndarray
    w: np.ndarray

    @classmethod
    def build(cls, n_r: int = 48, n_theta: int = 40, radius: float = RADIUS) -> DiscQuadrature:
        """Return the tensor-product rule with ``n_r`` radial and ``n_theta`` angular nodes (flattened)."""
        x, wx = np.polynomial.legendre.leggauss(n_r)
        r = radius * (x + 1) / 2
        wr = radius / 2 * wx * r
        theta = 2 * np.pi * np.arange(n_theta) / n_theta
        wt = np.full(n_theta, 2 * np.pi / n_theta)
        rr, tt = np.meshgrid(r, theta, indexing="ij")
        return cls(r=rr.ravel(), theta=tt.ravel(), w=np.outer(wr, wt).ravel())


def mode_fields(mode: Mode, r: np.ndarray, theta: np.ndarray, radius: float = RADIUS) -> tuple[np.ndarray, ...]:
    """Return ``(ψ, ∂ψ/∂x, ∂ψ/∂y)`` of ``mode`` at the polar points ``(r, θ)`` (Cartesian gradient)."""
    m, _, cs = mode
    k = wave_number(mode, radius)
    amp = normalization(mode, radius)
    radial = amp * jv(m, k * r)
    d_radial = amp * k * jvp(m, k * r)
    # J_m(kr)/r is entire for m >= 1; evaluate it through the recurrence to avoid 0/0 at the centre.
    over_r = amp * k * (jv(m - 1, k * r) + jv(m + 1, k * r)) / (2 * m) if m > 0 else np.zeros_like(r)
    if cs == "cos":
        ang, d_ang = np.cos(m * theta), -m * np.sin(m * theta)
    else:
        ang, d_ang = np.sin(m * theta), m * np.cos(m * theta)
    psi = radial * ang
    d_r = d_radial * ang
    d_t = over_r * d_ang  # (1/r) ∂ψ/∂θ
    c, s = np.cos(theta), np.sin(theta)
    return psi, d_r * c - d_t * s, d_r * s + d_t * c


def wall_value(mode: Mode, theta: float = 0.0, radius: float = RADIUS) -> float:
    """Return ``ψ(a, θ)`` of ``mode``, the wave height per unit modal coordinate at the wall."""
    psi, _, _ = mode_fields(mode, np.array([radius]), np.array([theta]), radius)
    return float(psi[0])


@lru_cache(maxsize=32)
def sampled_modes(modes: tuple[Mode, ...], n_r: int = 48, n_theta: int = 40) -> tuple[DiscQuadrature, np.ndarray]:
    """Return the quadrature and the array ``(3, n_modes, n_nodes)`` of ``ψ, ∂xψ, ∂yψ`` at its nodes."""
    quad = DiscQuadrature.build(n_r, n_theta)
    data = np.array([mode_fields(mode, quad.r, quad.theta) for mode in modes]).transpose(1, 0, 2)
    data.setflags(write=False)
    return quad, data

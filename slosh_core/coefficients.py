"""Modal integrals → coefficient tensors of the sloshing Lagrangian (docs/model.md §6–§8); truncations.

All quantities are nondimensional (mass ``M``, length ``d``, time ``sqrt(M/k)``). The sloshing kinetic
energy is ``T = ½ q̇ᵀ 𝕄(q) q̇`` with ``𝕄(q) = M0 + M1[..., j] q_j + M2[..., j, l] q_j q_l`` (``M2``
symmetric in ``j, l``), from ``𝕄 = Gᵀ A⁻¹ G`` expanded to second order in ``q``. The potential energy
is ``U = ½ qᵀ K q + U4[i,j,k,l] q_i q_j q_k q_l`` (gravity + linear capillarity, quartic capillarity).
The structure couples through ``T_c = Ẋ (c_x · q̇) + Ẏ (c_y · q̇)`` (liquid first moment, exact).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .arrays import read_only
from .modes import RADIUS, sampled_modes, wall_value, wave_number
from .params import Mode, SystemParams

AREA = math.pi * RADIUS**2
"""Cross-section ``S`` in units of d²."""

DEFAULT_QUADRATURE = (48, 40)
"""(radial, angular) nodes of the disc rule; converged to ~1e-13 for the default modes (see tests)."""


PRIMARY_ORDER, DRIVEN_ORDER, REMOTE_ORDER = 1, 2, 3
"""Narimanov–Moiseev orders (docs/model.md §8.1): ``ε`` for the primary pair, ``ε²`` for the modes that
quadratic products of primary modes drive, ``ε³`` for the rest."""


def mode_order(mode: Mode) -> int:
    """Return the Narimanov–Moiseev order of ``mode = (m, n, …)`` by the theory's rule (docs/model.md §8.1).

    1 for the primary pair ``(1, 1)``; 2 for the families ``m = 0`` and ``m = 2`` (every radial index ``n``),
    which products of two ``m = 1`` modes drive (``cos θ cos θ`` holds the azimuthal orders 0 and 2 only);
    3 for every other mode (``m = 1`` with ``n ≥ 2``, ``m ≥ 3``), first reached at third order.
    """
    m, n = mode[0], mode[1]
    if (m, n) == (1, 1):
        return PRIMARY_ORDER
    return DRIVEN_ORDER if m in (0, 2) else REMOTE_ORDER


@dataclass(frozen=True)
class GeometricIntegrals:
    """Surface integrals that depend only on ``h/d`` and the mode set (density 1, units of d)."""

    k: np.ndarray  # wave numbers
    kappa: np.ndarray  # k tanh(k h)
    gram: np.ndarray  # ∫ψ_i ψ_j
    grad_gram: np.ndarray  # ∫∇ψ_i·∇ψ_j
    M0: np.ndarray
    M1: np.ndarray
    M2: np.ndarray
    quartic_grad: np.ndarray  # ∫(∇ψi·∇ψj)(∇ψk·∇ψl), fully symmetrized
    moment_x: np.ndarray  # ∫ x ψ_n
    moment_y: np.ndarray  # ∫ y ψ_n
    psi_wall: np.ndarray  # ψ_n(a, 0)


def _symmetrize_last_two(t: np.ndarray) -> np.ndarray:
    return 0.5 * (t + np.swapaxes(t, -1, -2))


def _clean(t: np.ndarray, rel: float = 1e-12) -> np.ndarray:
    """Zero entries below ``rel`` x max|t|: they vanish by symmetry and are quadrature round-off."""
    t = np.array(t, dtype=float)
    scale = np.max(np.abs(t)) if t.size else 0.0
    t[np.abs(t) < rel * scale] = 0.0
    t.setflags(write=False)
    return t


@lru_cache(maxsize=32)
def geometric_integrals(h: float, modes: tuple[Mode, ...], quadrature: tuple[int, int] = DEFAULT_QUADRATURE):
    """Return the :class:`GeometricIntegrals` for depth ``h`` (in units of d) and ``modes``.

    Second-order expansion in q of ``𝕄 = Gᵀ A⁻¹ G`` with (docs/model.md §6.3; density factored out)
    ``G_ni = ∫ψ_iψ_n(1 + κ_n η + ½k_n²η²)``, ``A_nk = κ_n S δ_nk + ∫η F0_nk + ½∫η² F1_nk``.
    """
    quad, fields_ = sampled_modes(modes, *quadrature)
    psi, gx, gy = fields_
    w = quad.w
    k = np.array([wave_number(m) for m in modes])
    kappa = k * np.tanh(k * h)

    gram = np.einsum("iq,jq,q->ij", psi, psi, w)
    grad = np.einsum("iq,jq->ijq", gx, gx) + np.einsum("iq,jq->ijq", gy, gy)  # ∇ψi·∇ψj at nodes
    grad_gram = np.einsum("ijq,q->ij", grad, w)
    pp = np.einsum("iq,jq->ijq", psi, psi)

    G0 = gram
    G1 = kappa[:, None, None] * np.einsum("nq,iq,jq,q->nij", psi, psi, psi, w)
    G2 = 0.5 * (k**2)[:, None, None, None] * np.einsum("nq,iq,jq,lq,q->nijl", psi, psi, psi, psi, w)
    A0 = 0.5 * (gram * kappa[None, :] + gram * kappa[:, None])
    F0 = grad + np.einsum("n,k,nkq->nkq", kappa, kappa, pp)
    F1 = (kappa[:, None] + kappa[None, :])[:, :, None] * grad + (
        np.outer(k**2, kappa) + np.outer(kappa, k**2)
    )[:, :, None] * pp
    A1 = np.einsum("jq,nkq,q->nkj", psi, F0, w)
    A2 = 0.5 * np.einsum("jq,lq,nkq,q->nkjl", psi, psi, F1, w)

    B = np.linalg.inv(A0)
    M0 = G0.T @ B @ G0
    BG0 = B @ G0  # (n, b)
    G0B = G0.T @ B  # (a, n)
    M1 = (
        np.einsum("naj,nb->abj", G1, BG0)
        + np.einsum("an,nbj->abj", G0B, G1)
        - np.einsum("an,nmj,mb->abj", G0B, A1, BG0)
    )
    M2 = (
        np.einsum("najl,nb->abjl", G2, BG0)
        + np.einsum("an,nbjl->abjl", G0B, G2)
        + np.einsum("naj,nm,mbl->abjl", G1, B, G1)
        - np.einsum("naj,nm,mpl,pb->abjl", G1, B, A1, BG0)
        - np.einsum("an,nmj,mp,pbl->abjl", G0B, A1, B, G1)
        + np.einsum("an,nmj,mp,prl,rb->abjl", G0B, A1, B, A1, BG0)
        - np.einsum("an,nmjl,mb->abjl", G0B, A2, BG0)
    )
    M1 = 0.5 * (M1 + M1.transpose(1, 0, 2))
    M2 = _symmetrize_last_two(0.5 * (M2 + M2.transpose(1, 0, 2, 3)))

    quartic = np.einsum("ijq,klq,q->ijkl", grad, grad, w)
    perms = list(itertools.permutations(range(4)))
    quartic = sum(quartic.transpose(p) for p in perms) / len(perms)

    x = quad.r * np.cos(quad.theta)
    y = quad.r * np.sin(quad.theta)
    return GeometricIntegrals(
        k=_clean(k, 0),
        kappa=_clean(kappa, 0),
        gram=_clean(gram),
        grad_gram=_clean(grad_gram),
        M0=_clean(M0),
        M1=_clean(M1),
        M2=_clean(M2),
        quartic_grad=_clean(quartic),
        moment_x=_clean(psi @ (w * x)),
        moment_y=_clean(psi @ (w * y)),
        psi_wall=_clean(np.array([wall_value(m) for m in modes])),
    )


Masks = tuple[np.ndarray, np.ndarray, np.ndarray]
"""Boolean masks of the kept entries of ``(M1, M2, U4)``, shapes ``(n,)*3``, ``(n,)*4``, ``(n,)*4``."""


def _nm_masks(order: np.ndarray) -> Masks:
    """Return the Narimanov–Moiseev masks (the terms of L up to ε⁴)."""
    m1 = (order[:, None, None] + order[None, :, None] + order[None, None, :]) <= 4
    prim = order == 1
    all4 = prim[:, None, None, None] & prim[None, :, None, None] & prim[None, None, :, None] & prim[None, None, None, :]
    return m1, all4, all4


def _full_masks(order: np.ndarray) -> Masks:
    """Return masks keeping everything of the second-order expansion."""
    n = len(order)
    return np.ones((n,) * 3, bool), np.ones((n,) * 4, bool), np.ones((n,) * 4, bool)


TRUNCATIONS: dict[str, Callable[[np.ndarray], Masks]] = {"nm": _nm_masks, "full": _full_masks}
"""Truncations of the Lagrangian by name: ``rule(order) -> (M1, M2, U4) masks`` from the modes'
Narimanov–Moiseev orders (:func:`mode_order`: 1 primary, 2 driven, 3 remote). A new truncation is one entry here
and its name in :data:`~slosh_core.params.TRUNCATION_NAMES` (which validates parameters; tests check
that both name the same truncations)."""


def truncation_masks(modes: tuple[Mode, ...], truncation: str) -> Masks:
    """Return boolean masks for ``(M1, M2, U4)`` keeping the Lagrangian's terms of ``truncation`` (:data:`TRUNCATIONS`).

    ``'nm'``: ``M1[a,b,j]`` where ``o_a + o_b + o_j <= 4``; ``M2`` and ``U4`` only where every index is a
    primary mode (terms up to ε⁴ of L; a mode of order 3 keeps no nonlinear term, only its linear ones).
    ``'full'``: everything of the second-order expansion.
    """
    if truncation not in TRUNCATIONS:
        raise ValueError(f"truncation = {truncation!r} is not allowed: use one of {tuple(TRUNCATIONS)}")
    return TRUNCATIONS[truncation](np.array([mode_order(m) for m in modes]))


@dataclass(frozen=True)
class SloshCoefficients:
    """Nondimensional coefficients of the sloshing Lagrangian for one parameter set (after truncation).

    ``rho`` liquid density (``m_L = ρ S h = μ``), ``g`` gravity and ``sigma`` surface tension in the
    time scale ``sqrt(M/k)``; ``nu`` the linear sloshing frequencies ``sqrt(K_nn/M0_nn)``;
    ``coupling_x = ρ ∫xψ_n`` (only the planar primary mode is nonzero), ``coupling_y = ρ ∫yψ_n``;
    ``psi_wall`` the wave height at ``(a, 0)`` per unit ``q_n``.
    """

    modes: tuple[Mode, ...]
    rho: float
    g: float
    sigma: float
    k: np.ndarray
    kappa: np.ndarray
    nu: np.ndarray
    M0: np.ndarray
    M1: np.ndarray
    M2: np.ndarray
    K: np.ndarray
    U4: np.ndarray
    coupling_x: np.ndarray
    coupling_y: np.ndarray
    psi_wall: np.ndarray
    liquid_mass: float


def frozen_array(a) -> np.ndarray:
    """Return a read-only float copy of ``a``."""
    return read_only(a, float)


@lru_cache(maxsize=64)
def _coefficients_cached(h_d: float, mu: float, nu1: float, B0: float, modes: tuple[Mode, ...], truncation: str):
    geo = geometric_integrals(h_d, modes)
    rho = mu / (AREA * h_d)
    i1 = modes.index((1, 1, "cos"))
    k1a = geo.k[i1] * RADIUS
    capillary = 0.0 if math.isinf(B0) else 1.0 / B0
    g = nu1**2 / (geo.kappa[i1] * (1 + k1a**2 * capillary))
    sigma = rho * g * RADIUS**2 * capillary
    m1, m2, m4 = truncation_masks(modes, truncation)
    M0 = rho * geo.M0
    K = rho * g * geo.gram + sigma * geo.grad_gram
    U4 = -sigma / 8 * geo.quartic_grad * m4
    return SloshCoefficients(
        modes=modes,
        rho=rho,
        g=g,
        sigma=sigma,
        k=geo.k,
        kappa=geo.kappa,
        nu=frozen_array(np.sqrt(np.diag(K) / np.diag(M0))),
        M0=frozen_array(M0),
        M1=frozen_array(rho * geo.M1 * m1),
        M2=frozen_array(rho * geo.M2 * m2),
        K=frozen_array(K),
        U4=frozen_array(U4),
        coupling_x=frozen_array(rho * geo.moment_x),
        coupling_y=frozen_array(rho * geo.moment_y),
        psi_wall=geo.psi_wall,
        liquid_mass=mu,
    )


def slosh_coefficients(params: SystemParams) -> SloshCoefficients:
    """Return the (cached) :class:`SloshCoefficients` of ``params`` (depends on h/d, μ, ν1, B0, modes, truncation)."""
    return _coefficients_cached(params.h / params.d, params.mu, params.nu1, params.B0, params.modes, params.truncation)


def classical_sloshing_mass_ratio(h_over_a: float) -> float:
    """Return ``m1/m_L = 2 tanh(ξ h/a) / (ξ (h/a) (ξ² - 1))`` (ξ = j'_{1,1}), the textbook first-mode mass."""
    xi = wave_number((1, 1, "cos"), 1.0)
    return 2 * math.tanh(xi * h_over_a) / (xi * h_over_a * (xi**2 - 1))

"""The free surface ``η(r, θ, t) = Σ_n q_n(t) ψ_n(r, θ)`` reconstructed from the modal coordinates.

Units: ``r`` and ``η`` in tank diameters ``d`` (radius ``a = 1/2``), ``θ`` in radians measured from the
excitation axis X (θ = 0), counter-clockwise seen from above (towards +Y). Every mode of the model's mode
set contributes (not only the paper's five); each ``ψ_n`` has zero mean over the disc (``k a`` is a zero of
``J_m'``), so the liquid's volume is conserved exactly (docs/model.md §11).

Crest angle: the wall trace's first azimuthal harmonic, ``η(a, θ) ≈ c(t) cos θ + s(t) sin θ + …``, gives the
crest direction ``θ_c = atan2(s, c)`` and the harmonic's amplitude ``√(c² + s²)``. A planar wave keeps
``s = 0`` (θ_c jumps between 0 and π twice a period); a swirl turns θ_c monotonically, once per period.
Using the first harmonic instead of the arg-max of the trace keeps θ_c smooth when the m = 2 and m = 0
modes distort the wave.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .equations import Model
from .modes import RADIUS, DiscQuadrature, mode_fields
from .params import Mode

PLANAR_RTOL = 0.01
"""A wave is swirling when the transverse first harmonic exceeds this fraction of the in-line one (the
sweeps' q2 criterion, ``max|q2| > 0.01 max|q1|``, read off the surface instead of the coordinates)."""


@dataclass(frozen=True)
class PolarGrid:
    """A plotting grid on the disc: ``r`` (n_r,) from 0 to ``a`` inclusive, ``theta`` (n_theta,) uniform in
    ``[0, 2π)`` (the view closes the circle). Units of d and radians."""

    r: np.ndarray
    theta: np.ndarray

    @classmethod
    def build(cls, n_r: int = 24, n_theta: int = 96) -> PolarGrid:
        """Return the grid with ``n_r >= 2`` radii and ``n_theta >= 8`` angles; a bad size is refused."""
        for name, value, low in (("n_r", n_r, 2), ("n_theta", n_theta, 8)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= 2048:
                raise ValueError(f"{name} = {value!r} is not allowed: it must be a whole number in [{low}, 2048]")
        return cls(np.linspace(0.0, RADIUS, int(n_r)), 2 * np.pi * np.arange(int(n_theta)) / int(n_theta))


def _modal_slots(model: Model) -> tuple[np.ndarray, tuple[Mode, ...]]:
    """Return the indices of the sloshing coordinates in ``P`` and their modes, in the same order."""
    modes = tuple(model.slosh.modes)
    return np.array([model.index(f"q{k + 1}") for k in range(len(modes))]), modes


@lru_cache(maxsize=16)
def _shapes(modes: tuple[Mode, ...], n_r: int, n_theta: int, gradient: bool) -> np.ndarray:
    """Return ``ψ_n`` (and its Cartesian gradient) on the :class:`PolarGrid` of that size: ``(k, n_modes, n_r,
    n_theta)``, ``k = 1`` or ``3`` (ψ, ∂xψ, ∂yψ)."""
    grid = PolarGrid.build(n_r, n_theta)
    rr, tt = np.meshgrid(grid.r, grid.theta, indexing="ij")
    fields = np.array([mode_fields(m, rr.ravel(), tt.ravel()) for m in modes])  # (modes, 3, points)
    out = fields.transpose(1, 0, 2).reshape(3, len(modes), n_r, n_theta)[: 3 if gradient else 1]
    out = np.ascontiguousarray(out)
    out.setflags(write=False)
    return out


@lru_cache(maxsize=16)
def _wall_shapes(modes: tuple[Mode, ...], n_theta: int) -> np.ndarray:
    """Return ``ψ_n(a, θ_j)`` (n_modes, n_theta) on ``n_theta`` uniform angles."""
    theta = 2 * np.pi * np.arange(n_theta) / n_theta
    out = np.array([mode_fields(m, np.full(n_theta, RADIUS), theta)[0] for m in modes])
    out.setflags(write=False)
    return out


def _modal(model: Model, P) -> tuple[np.ndarray, tuple[Mode, ...]]:
    """Return the sloshing coordinates ``q`` (..., n_modes) of states ``P`` (..., ndof), checked."""
    P = np.asarray(P, dtype=float)
    if P.ndim == 0 or P.shape[-1] != model.ndof:
        raise ValueError(f"states have shape {P.shape}: the last axis must be the {model.ndof} coordinates "
                         f"{list(model.dof_names)}")
    if not np.all(np.isfinite(P)):
        raise ValueError("states are not finite: the free surface of a NaN or infinite state does not exist")
    slots, modes = _modal_slots(model)
    return P[..., slots], modes


def free_surface(model: Model, P, grid: PolarGrid | None = None) -> np.ndarray:
    """Return ``η`` (units of d) on ``grid`` for states ``P`` (..., ndof): shape ``(..., n_r, n_theta)``."""
    grid = grid or PolarGrid.build()
    q, modes = _modal(model, P)
    psi = _shapes(modes, grid.r.size, grid.theta.size, False)[0]
    return np.tensordot(q, psi, axes=(-1, 0))


def surface_slope(model: Model, P, grid: PolarGrid | None = None) -> np.ndarray:
    """Return ``|∇η|`` (dimensionless: η and r both in d) on ``grid`` for states ``P``: ``(..., n_r, n_theta)``."""
    grid = grid or PolarGrid.build()
    q, modes = _modal(model, P)
    _, dx, dy = _shapes(modes, grid.r.size, grid.theta.size, True)
    return np.hypot(np.tensordot(q, dx, axes=(-1, 0)), np.tensordot(q, dy, axes=(-1, 0)))


def wall_trace(model: Model, P, n_theta: int = 96) -> np.ndarray:
    """Return ``η(a, θ_j)`` (units of d) on ``n_theta`` uniform angles for states ``P``: ``(..., n_theta)``."""
    PolarGrid.build(2, n_theta)  # validates n_theta
    q, modes = _modal(model, P)
    return q @ _wall_shapes(modes, int(n_theta))


def first_harmonic(wall: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(c, s)``, the cos θ and sin θ Fourier coefficients of wall traces ``(..., n_theta)``."""
    wall = np.asarray(wall, dtype=float)
    n = wall.shape[-1]
    theta = 2 * np.pi * np.arange(n) / n
    return wall @ np.cos(theta) * (2.0 / n), wall @ np.sin(theta) * (2.0 / n)


def crest_angle(wall: np.ndarray) -> np.ndarray:
    """Return the crest direction ``θ_c = atan2(s, c)`` in ``(-π, π]`` of wall traces ``(..., n_theta)``."""
    c, s = first_harmonic(wall)
    return np.arctan2(s, c)


@dataclass(frozen=True)
class CrestMotion:
    """How the wall crest moves over a history.

    ``swirling`` is the surface's classification (transverse harmonic ``max|s| > PLANAR_RTOL · max|c|`` and above
    ``floor``); ``sense`` ``'counter-clockwise'`` (towards +Y from +X, seen from above), ``'clockwise'`` or
    ``'none'`` (planar: the crest stays on the X axis); ``turns_per_period`` the mean rate of the unwrapped
    crest angle in turns per forcing period (``±1`` for a synchronous swirl, 0 for a planar wave);
    ``monotonic`` whether the unwrapped angle never turns back over the window. ``in_line`` and
    ``transverse`` are ``max|c|`` and ``max|s|`` (units of d).
    """

    swirling: bool
    sense: str
    turns_per_period: float
    monotonic: bool
    in_line: float
    transverse: float

    def describe(self) -> str:
        """Return one sentence for the dashboard, e.g. 'the crest turns counter-clockwise, 1.00 turn per period'."""
        if not self.swirling:
            return "planar wave: the crest stays on the excitation axis (θ = 0 or π)"
        return f"swirl: the crest turns {self.sense}, {abs(self.turns_per_period):.2f} turn per forcing period"


def crest_motion(t: np.ndarray, wall: np.ndarray, nu_x: float, floor: float = 1e-9) -> CrestMotion:
    """Return the :class:`CrestMotion` of wall traces ``wall`` (n_t, n_theta) sampled at times ``t`` (n_t,).

    ``nu_x`` is the forcing frequency (the period ``2π/ν_x`` sets the unit of the rate). The angle is unwrapped
    only while the first harmonic is above ``floor`` (d); samples must be closer than half a turn of the crest.
    """
    t = np.asarray(t, dtype=float)
    c, s = first_harmonic(wall)
    if t.ndim != 1 or c.shape != t.shape or t.size < 2:
        raise ValueError(f"need at least 2 times with one wall trace each: t has shape {t.shape}, wall {np.shape(wall)}")
    if not (math.isfinite(nu_x) and nu_x > 0):
        raise ValueError(f"nu_x = {nu_x!r} is not allowed: the forcing frequency must be finite and > 0")
    in_line, transverse = float(np.max(np.abs(c))), float(np.max(np.abs(s)))
    swirling = transverse > floor and transverse > PLANAR_RTOL * in_line
    if not swirling:
        return CrestMotion(False, "none", 0.0, False, in_line, transverse)
    theta = np.unwrap(np.arctan2(s, c))
    turns = (theta[-1] - theta[0]) / (2 * np.pi)
    periods = (t[-1] - t[0]) * nu_x / (2 * np.pi)
    rate = turns / periods
    steps = np.diff(theta)
    monotonic = bool(np.all(steps > 0) or np.all(steps < 0))
    sense = "counter-clockwise" if rate > 0 else "clockwise"
    return CrestMotion(True, sense, float(rate), monotonic, in_line, transverse)


def rotate_modal(model: Model, P, quarter_turns: int = 1) -> np.ndarray:
    """Return states ``P`` whose surface is the surface of ``P`` turned by ``quarter_turns × 90°`` (counter-clockwise).

    A pair ``c cos mθ + s sin mθ`` turned by ``φ`` has ``c' = c cos mφ − s sin mφ``, ``s' = c sin mφ + s cos mφ``
    (for the paper's modes: ``(q1, q2) → (−q2, q1)``, ``q3 → q3``, ``(q4, q5) → −(q4, q5)``). Only the sloshing
    coordinates change (the structure's X, Y do not enter η). A mode set in which an m ≥ 1 mode lacks its
    partner has no such rotation: refused.
    """
    q, modes = _modal(model, P)
    slots, _ = _modal_slots(model)
    out = np.array(P, dtype=float, copy=True)
    phi = quarter_turns * np.pi / 2
    index = {mode: k for k, mode in enumerate(modes)}
    for k, (m, n, cs) in enumerate(modes):
        if m == 0:
            continue
        partner = index.get((m, n, "sin" if cs == "cos" else "cos"))
        if partner is None:
            raise ValueError(f"mode {(m, n, cs)} has no {'sin' if cs == 'cos' else 'cos'} partner in this mode set: "
                             "its surface cannot be turned by 90°")
        c, s = (q[..., k], q[..., partner]) if cs == "cos" else (q[..., partner], q[..., k])
        cm, sm = round(math.cos(m * phi)), round(math.sin(m * phi))
        out[..., slots[k]] = c * cm - s * sm if cs == "cos" else c * sm + s * cm
    return out


def mean_level(model: Model, P, n_r: int = 48, n_theta: int = 40) -> np.ndarray:
    """Return the disc average ``(1/S)∫_S η dS`` (units of d) of states ``P``: zero when volume is conserved.

    Gauss–Legendre in r and uniform in θ (:class:`~slosh_core.modes.DiscQuadrature`), not the plotting grid.
    """
    q, modes = _modal(model, P)
    quad = DiscQuadrature.build(n_r, n_theta)
    psi = np.array([mode_fields(m, quad.r, quad.theta)[0] for m in modes])
    return (q @ (psi @ quad.w)) / (np.pi * RADIUS**2)

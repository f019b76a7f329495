"""What the tank view draws, as plain arrays: mode shapes on the plotting grid, the tank's outline, the colour limit,
the sample a time picks, the validity class and the crest's motion of a history.

The browser combines the shapes with the modal coordinates of the shown sample (``η = Σ_n q_n ψ_n``, the history
columns the plots already hold), so a frame costs the server nothing and the animation runs at the browser's pace.
Units: lengths in tank diameters ``d`` (radius ``a = 1/2``), time nondimensional, ``θ`` in radians from the
excitation axis X, counter-clockwise seen from above (:mod:`slosh_core.surface`). No Panel or Bokeh here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from slosh_core import Model, SimulationResult, SystemParams, build_model
from slosh_core.surface import CrestMotion, PolarGrid, crest_motion, free_surface, wall_trace
from slosh_core.validity import SLOPE_LIMITS, WALL_LIMITS, Validity, classify, of_simulation, of_states

GRID_LIMITS = {"n_r": (2, 64), "n_theta": (8, 360)}
"""Grid sizes the tank view accepts: the browser redraws ``n_r × n_theta`` cells at every frame."""

TAIL_FRACTION = 0.1
"""The crest's motion is judged over the last 10 % of the shown history (the summary's tail maxima use the same)."""

WALL_PERIODS = 8
"""Forcing periods the unrolled wall shows, ending at the shown time."""

LIMIT_STATES = 500
"""The colour limit is taken over the states of largest wall wave and as many spread through the history."""

REST = 1e-9
"""Below this wave amplitude (d) the surface counts as at rest."""


@dataclass(frozen=True)
class ModalBasis:
    """The free surface per unit of each modal coordinate: ``surface[n]`` is ``ψ_n`` on ``grid`` (n_r, n_theta)
    and ``wall[n]`` is ``ψ_n(a, θ_j)`` (n_theta), for the history columns ``names`` (dimensionless: η and q in d)."""

    names: tuple[str, ...]
    grid: PolarGrid
    surface: np.ndarray
    wall: np.ndarray


def modal_basis(model: Model, grid: PolarGrid) -> ModalBasis:
    """Return the :class:`ModalBasis` of ``model`` on ``grid``: the surface of each unit state, for the coordinates
    that move the surface (the sloshing modes; the structure's X and Y do not)."""
    unit = np.eye(model.ndof)
    surface = free_surface(model, unit, grid)
    wall = wall_trace(model, unit, grid.theta.size)
    moves = [i for i in range(model.ndof) if np.any(surface[i] != 0)]
    return ModalBasis(tuple(model.dof_names[i] for i in moves), grid, surface[moves], wall[moves])


def tank_grid(n_r, n_theta) -> PolarGrid:
    """Return the plotting grid of ``n_r`` radii and ``n_theta`` angles; sizes outside :data:`GRID_LIMITS` are refused."""
    for name, value in (("n_r", n_r), ("n_theta", n_theta)):
        low, high = GRID_LIMITS[name]
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
            raise ValueError(f"Tank view grid: {name} = {value!r} is not allowed: it must be a whole number "
                             f"from {low} to {high}")
    return PolarGrid.build(int(n_r), int(n_theta))


@dataclass(frozen=True)
class TankShape:
    """The tank as drawn: liquid depth ``depth = h/d`` and, with a baffle, the ring's inner radius
    ``baffle_inner = a - w/d`` and depth ``baffle_depth = D/d`` below the mean surface (None without one)."""

    depth: float
    baffle_inner: float | None = None
    baffle_depth: float | None = None


def tank_shape(params: SystemParams) -> TankShape:
    """Return the :class:`TankShape` of ``params`` (cm converted to units of d)."""
    if not params.baffle:
        return TankShape(params.h / params.d)
    return TankShape(params.h / params.d, 0.5 - params.baffle_w / params.d, params.baffle_D / params.d)


def sample_index(t: np.ndarray, time) -> int:
    """Return the index of the sample of times ``t`` nearest to ``time``; a time outside the history is refused."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        raise ValueError("Tank view: there is no computed history to pick a time from yet")
    if isinstance(time, bool) or not isinstance(time, (int, float, np.number)) or not math.isfinite(time):
        raise ValueError(f"Tank view: time t = {time!r} is not allowed: it must be a number")
    half = 0.5 * (t[-1] - t[-2]) if t.size > 1 else 0.0
    if not t[0] - half <= time <= t[-1] + half:
        raise ValueError(f"Tank view: time t = {time:g} is not allowed: the computed history spans "
                         f"t = {t[0]:g} … {t[-1]:g}")
    right = int(np.searchsorted(t, time))
    if right == 0:
        return 0
    if right == t.size:
        return t.size - 1
    return right if t[right] - time < time - t[right - 1] else right - 1


def surface_limit(model: Model, P, grid: PolarGrid) -> float:
    """Return ``max |η|`` (d) on ``grid`` over the states ``P`` (n, ndof), for a colour scale symmetric about the mean
    level: over the :data:`LIMIT_STATES` states of largest wall wave and as many spread evenly (all of a short one)."""
    P = np.atleast_2d(np.asarray(P, dtype=float))
    if len(P) > 2 * LIMIT_STATES:
        wall = np.abs(wall_trace(model, P, grid.theta.size)).max(axis=-1)
        highest = np.argpartition(wall, -LIMIT_STATES)[-LIMIT_STATES:]
        P = P[np.union1d(highest, np.linspace(0, len(P) - 1, LIMIT_STATES).astype(int))]
    return float(np.abs(free_surface(model, P, grid)).max()) if len(P) else 0.0


def tail(t: np.ndarray, fraction: float = TAIL_FRACTION) -> np.ndarray:
    """Return the mask of the samples of times ``t`` in the last ``fraction`` of their span."""
    t = np.asarray(t, dtype=float)
    return t >= t[-1] - fraction * (t[-1] - t[0]) if t.size else np.zeros(0, dtype=bool)


def crest_of(model: Model, t: np.ndarray, P, nu_x: float, n_theta: int) -> CrestMotion | None:
    """Return the :class:`~slosh_core.surface.CrestMotion` of states ``P`` at times ``t`` over their last
    :data:`TAIL_FRACTION` (None with fewer than two samples there)."""
    settled = tail(t)
    if settled.sum() < 2:
        return None
    return crest_motion(t[settled], wall_trace(model, np.asarray(P)[settled], n_theta), nu_x)


@dataclass(frozen=True)
class TankReport:
    """What the tank view says about a history: its validity class (:mod:`slosh_core.validity`), the crest's motion
    over its settled tail (None if too short), the colour limit ``max |η|`` (d) and the wall image's span in time."""

    validity: Validity
    crest: CrestMotion | None
    limit: float
    window: float


def wall_window(nu_x: float) -> float:
    """Return the time span of :data:`WALL_PERIODS` forcing periods ``2π/ν_x``."""
    return WALL_PERIODS * 2 * np.pi / nu_x


def run_report(result: SimulationResult, grid: PolarGrid) -> TankReport:
    """Return the :class:`TankReport` of a recompute run over its whole history (transients included)."""
    model = build_model(result.params)
    return TankReport(of_simulation(result), crest_of(model, result.t, result.P, result.params.nu_x, grid.theta.size),
                      surface_limit(model, result.P, grid), wall_window(result.params.nu_x))


def chunk_measures(model: Model, P, grid: PolarGrid) -> tuple[float, float, float]:
    """Return ``(η_w/a, max |∇η|, max |η|)`` of states ``P``: what a live piece adds to the window's maxima."""
    v = of_states(model, P)
    return v.max_wall_wave_over_a, v.max_slope, surface_limit(model, P, grid)


def window_report(measures: list[tuple[float, float, float]], crest: CrestMotion | None, nu_x: float) -> TankReport:
    """Return the :class:`TankReport` of a live window from its pieces' :func:`chunk_measures`."""
    wall, slope, limit = (max(column) for column in zip(*measures))
    return TankReport(classify(wall, slope), crest, limit, wall_window(nu_x))


def validity_text(v: Validity) -> str:
    """Return the validity class with its two measures and limits, as Markdown for the run's summary."""
    return (f"Model validity: **{v.cls}** (wall wave η_w/a = {v.max_wall_wave_over_a:.3f}: inside ≤ {WALL_LIMITS[0]:g}, "
            f"marginal ≤ {WALL_LIMITS[1]:g}; steepest slope |∇η| = {v.max_slope:.3f}: inside ≤ {SLOPE_LIMITS[0]:.3f}, "
            f"marginal ≤ {SLOPE_LIMITS[1]:.3f}).")


def crest_text(crest: CrestMotion | None) -> str:
    """Return the crest's motion in words (with what the wall image shows), or why there is none."""
    if crest is None:
        return "Too few samples to judge the crest's motion."
    if max(crest.in_line, crest.transverse) <= REST:
        return "The surface is at rest."
    pattern = "diagonal stripes" if crest.swirling else "a standing pattern"
    return f"Over the last {TAIL_FRACTION:.0%} of the history: {crest.describe()} (the unrolled wall shows {pattern})."

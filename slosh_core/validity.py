"""Where the weakly nonlinear model holds: the largest wall wave, the steepest slope, and a class.

The multimodal model expands the liquid domain about the mean free surface (docs/model.md §6.2), so its small
parameter is the wave steepness: ``k₁ η_w`` with ``k₁ a = 1.8412`` and ``η_w`` the wall-wave amplitude. A
result is classified by two measures, both dimensionless:

- ``max_wall_wave_over_a``: ``max_{θ,t} |η(a, θ, t)| / a`` (η in d, a = d/2);
- ``max_slope``: ``max_{r,θ,t} |∇η|``.

Classes (``inside`` / ``marginal`` / ``outside``), limits :data:`WALL_LIMITS` and :data:`SLOPE_LIMITS`,
justified in docs/model.md §11 from where slosh's own 'nm' and 'full' truncations
start to disagree (``python benchmarks/validity_thresholds.py`` measures it on 60 planar runs of Systems A and
B): up to ``η_w/a = 0.15`` the two agree to 1 %, except near the secondary resonance ``2ν_x ≈ ν(0,1)`` where
they differ by up to 6 %; between 0.15 and 0.30 by up to 7 %; beyond 0.30 by up to 46 %, and there the
'full' mass matrix loses positive definiteness in 14 of 19 runs. A result's class
is the worse of its two measures' classes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.special import jv

from .equations import Model, build_model
from .integrate import simulate
from .modes import RADIUS, bessel_prime_zero, mode_fields
from .params import Mode, SystemParams
from .surface import PolarGrid, surface_slope, wall_trace

CLASSES = ("inside", "marginal", "outside")
WALL_LIMITS = (0.15, 0.30)
"""``η_w / a`` up to the first value is ``inside``, up to the second ``marginal``, beyond ``outside``."""
PLANAR_SLOPE_PER_WALL = (bessel_prime_zero(1, 1) / 2) / float(jv(1, bessel_prime_zero(1, 1)))
"""``max|∇η| / (η_w/a)`` of the planar primary wave ``J₁(k₁r) cos θ``: its steepest point is the centre, where
``|∇η| = q A k₁/2``, against ``η_w = q A J₁(k₁a)``; ``(k₁a/2)/J₁(k₁a) = 1.582``."""
SLOPE_LIMITS = (WALL_LIMITS[0] * PLANAR_SLOPE_PER_WALL, WALL_LIMITS[1] * PLANAR_SLOPE_PER_WALL)
"""``|∇η|`` limits (0.237, 0.475): the wall limits carried over with :data:`PLANAR_SLOPE_PER_WALL`, so a pure
planar wave gets the same class from both measures and shorter, steeper waves (m = 2, m = 0 content) are
caught by the slope."""

_WALL_GRID = 96
_SLOPE_GRID = (16, 64)
_SLOPE_STATES = 1000


@dataclass(frozen=True)
class Validity:
    """The validity measures of one result (see the module docstring); ``cls`` is one of :data:`CLASSES`.
    ``bound`` is True when the measures are upper bounds (sweep rows, built from tail maxima per coordinate)."""

    max_wall_wave_over_a: float
    max_slope: float
    cls: str
    bound: bool = False

    def to_dict(self) -> dict:
        """Return the JSON object ``{"max_wall_wave_over_a", "max_slope", "class"}`` (+ ``"bound"`` if set)."""
        out = {"max_wall_wave_over_a": self.max_wall_wave_over_a, "max_slope": self.max_slope, "class": self.cls}
        if self.bound:
            out["bound"] = True
        return out


def _class_of(value: float, limits: tuple[float, float]) -> int:
    if not math.isfinite(value):
        return 2
    return 0 if value <= limits[0] else 1 if value <= limits[1] else 2


def classify(wall_over_a: float, slope: float) -> Validity:
    """Return the :class:`Validity` of the measures ``wall_over_a`` (``η_w/a``) and ``slope`` (``|∇η|``)."""
    worst = max(_class_of(wall_over_a, WALL_LIMITS), _class_of(slope, SLOPE_LIMITS))
    return Validity(float(wall_over_a), float(slope), CLASSES[worst])


def of_states(model: Model, P) -> Validity:
    """Return the :class:`Validity` of states ``P`` (n, ndof): maxima over all of them.

    The wall wave uses 96 angles at every state. The slope is evaluated on a 16 × 64 polar grid at the
    1000 states of largest wall wave and at 1000 more spread evenly through the history (all states of a
    shorter one): steep slopes come with high waves, and the even spread catches steep short waves.
    """
    P = np.atleast_2d(np.asarray(P, dtype=float))
    wall = np.abs(wall_trace(model, P, _WALL_GRID)).max(axis=-1)
    if len(P) > 2 * _SLOPE_STATES:
        highest = np.argpartition(wall, -_SLOPE_STATES)[-_SLOPE_STATES:]
        picks = np.union1d(highest, np.linspace(0, len(P) - 1, _SLOPE_STATES).astype(int))
        P = P[picks]
    slope = surface_slope(model, P, PolarGrid.build(*_SLOPE_GRID)).max()
    return classify(float(wall.max()) / RADIUS, float(slope))


def of_simulation(result, tail_fraction: float | None = None) -> Validity:
    """Return the :class:`Validity` of a :class:`~slosh_core.integrate.SimulationResult`: over its whole history
    (``tail_fraction=None``, transients included) or over the last ``tail_fraction`` of its time span."""
    P = result.P
    if tail_fraction is not None:
        if not 0 < tail_fraction <= 1:
            raise ValueError(f"tail_fraction = {tail_fraction!r} is not allowed: it must be in (0, 1]")
        P = P[result.t >= result.t[-1] - tail_fraction * (result.t[-1] - result.t[0])]
    return of_states(build_model(result.params), P)


def of_orbit(orbit, samples: int = 128) -> Validity:
    """Return the :class:`Validity` of a :class:`~slosh_core.periodic.PeriodicOrbit` over one period.

    The period is integrated again from ``orbit.y0`` with ``samples`` RK4 steps (the orbit's own map, to
    the shooting's accuracy).
    """
    period = orbit.period
    res = simulate(orbit.params, t_end=period, dt=period / samples, initial=np.asarray(orbit.y0))
    return of_simulation(res)


@lru_cache(maxsize=32)
def _pair_gains(modes: tuple[Mode, ...]) -> tuple[tuple[tuple[int, ...], float, float], ...]:
    """Return, per azimuthal pair of ``modes`` (same m, n), its coordinate slots, ``max |ψ(a)|`` and the largest
    slope ``max |∇ψ|`` of one unit of the pair (rotation invariant, so any cos/sin combination of radius 1)."""
    grid = PolarGrid.build(64, 8)
    rr, tt = np.meshgrid(grid.r, grid.theta, indexing="ij")
    pairs: dict[tuple[int, int], list[int]] = {}
    for k, (m, n, _) in enumerate(modes):
        pairs.setdefault((m, n), []).append(k)
    out = []
    for (m, n), slots in pairs.items():
        cos_mode = (m, n, "cos")
        psi, dx, dy = mode_fields(cos_mode, rr.ravel(), tt.ravel())
        wall = abs(mode_fields(cos_mode, np.array([RADIUS]), np.array([0.0]))[0][0])
        out.append((tuple(slots), float(wall), float(np.hypot(dx, dy).max())))
    return tuple(out)


def of_amplitudes(params: SystemParams, amplitude: dict[str, float]) -> Validity:
    """Return an upper-bound :class:`Validity` from per-coordinate maxima ``amplitude`` (``'q1'`` … in d).

    A pair of modes ``(m, n, cos|sin)`` is one wave ``R cos(m(θ - θ₀))`` with ``R ≤ √(A_cos² + A_sin²)``; the
    bound adds the pairs' wall heights and slopes. It is exact for a planar wave of one pair and at most √2
    high for a circular swirl (where ``A_cos = A_sin = R``). Used for sweep rows, which keep tail maxima only.
    """
    modes = tuple(params.modes)
    amp = np.array([float(amplitude.get(f"q{k + 1}", np.nan)) for k in range(len(modes))])
    wall = slope = 0.0
    for slots, wall_gain, slope_gain in _pair_gains(modes):
        radius = float(np.sqrt(np.sum(amp[list(slots)] ** 2)))
        wall += wall_gain * radius
        slope += slope_gain * radius
    v = classify(wall / RADIUS, slope)
    return Validity(v.max_wall_wave_over_a, v.max_slope, v.cls, bound=True)


def of_sweep(result) -> list[Validity | None]:
    """Return the upper-bound :class:`Validity` of each row of a :class:`~slosh_core.SweepResult` (None where the
    row was not computed), from the row's tail maxima (:func:`of_amplitudes`)."""
    return [of_amplitudes(result.params, {name: values[k] for name, values in result.amplitude.items()})
            if result.status[k] == 0 else None for k in range(len(result.nu_x))]

"""What the Response and Bifurcation tabs compute: their settings, and immutable requests that run in a worker.

- :class:`AnalysisSettings`: the frequency range and solver settings of the sweeps (shared by the
  stability analyses, so all plots cover the same ``ν_x`` range) and the ``E_ex`` range of the
  bifurcation set. Choosing a preset sets the paper's values (System B: Fig. 11's 0.5–1.3, step 0.01,
  ``t_per`` 2500, ``dt`` 0.5; System A: 0.75–1.15, step 0.005, ``dt`` 0.1, the accuracy the stability
  benchmark's brute-force sweeps use).
- :class:`SweepRequest`: up and down sweeps of the current parameters and of the comparison cases, run
  together as batched lanes by :func:`slosh_core.sweep_many` (cached on disk per lane by slosh_core).
- :class:`DiagramRequest`, :class:`SetRequest`: :func:`~slosh_core.bifurcation_points` at the
  current ``E_ex`` and :func:`~slosh_core.bifurcation_set`, shared by all sessions of the process
  (:data:`STABILITY_RESULTS`).

A request holds only validated, immutable values, so a worker never sees the user's later changes; the
requests compare equal when they would compute the same thing (``ν_x`` is left out: the grid sets it).
No Panel import.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields

import numpy as np
import param

from slosh_core import (
    BifurcationDiagram,
    BifurcationSet,
    BifurcationSetOptions,
    CancelToken,
    SweepResults,
    SweepSettings,
    SystemParams,
    bifurcation_points,
    bifurcation_set,
    frequency_grid,
    linear_frequencies,
    sweep_many,
)
from slosh_core.bifurcation.plane_validity import ValidityMap, planar_validity_map
from slosh_core.engine import MAX_LANE_STEPS
from slosh_core.linear import LinearFrequencies
from slosh_core.paper import FIG11_NU, FIG11_SETTINGS, LARGE_DAMPER, SMALL_DAMPER
from slosh_core.progress import Progress, as_progress

from .jobs import LoopProgress, SharedResults, server_setting
from .state import default_baffle

COMPARISONS = {"none": "This system only", "baffle": "Baffle on / off",
               "damper": f"ζ_x {SMALL_DAMPER:g} / {LARGE_DAMPER:g}", "fig11": "Fig. 11: all four"}
"""One-click comparisons of the Response tab: overlaid sweeps of variants of the current parameters."""

VALIDITY_NU_POINTS, VALIDITY_E_POINTS = 25, 10
"""Grid of the set plane's validity map (planar orbits by batched shooting: about 0.7 s for 25 × 10)."""

MAX_FREQUENCIES = 401
"""Most frequencies of a dashboard sweep (the CLI takes more): keeps one student's sweep to seconds."""

SWEEP_FIELDS = ("nu_from", "nu_to", "nu_step", "t_per", "dt")
SET_FIELDS = ("E_from", "E_to", "E_count")

PRESET_SETTINGS = {
    "A": {"nu_from": 0.75, "nu_to": 1.15, "nu_step": 0.005, "t_per": 2500.0, "dt": 0.1},
    "A-h/a=2": {"nu_from": 0.75, "nu_to": 1.15, "nu_step": 0.005, "t_per": 2500.0, "dt": 0.1},
    "B": {**dict(zip(("nu_from", "nu_to", "nu_step"), FIG11_NU)), "t_per": FIG11_SETTINGS.t_per,
          "dt": FIG11_SETTINGS.dt},
}
"""Sweep settings a preset brings (a custom system keeps the current ones)."""

STABILITY_RESULTS = SharedResults(max_items=32)
"""Bifurcation diagrams and sets already computed in this process, by request."""


def scheduler_address() -> str | None:
    """Return the Dask scheduler for sweeps from ``$SLOSH_SCHEDULER`` (None: this process's threads)."""
    return os.environ.get("SLOSH_SCHEDULER") or None


class AnalysisSettings(param.Parameterized):
    """Frequency range and sweep settings (Response and Bifurcation tabs), ``E_ex`` range of the set.

    Bounds are the first validation; :func:`~slosh_core.frequency_grid` and
    :class:`~slosh_core.SweepSettings` check the combinations and give the message the page shows.
    """

    nu_from = param.Number(0.75, bounds=(0.05, 5.0), label="ν_x from", doc="Lowest excitation frequency.")
    nu_to = param.Number(1.15, bounds=(0.05, 5.0), label="ν_x to", doc="Highest excitation frequency.")
    nu_step = param.Number(0.005, bounds=(0.001, 0.5), label="ν_x step", doc="Frequency step of the sweeps.")
    t_per = param.Number(2500.0, bounds=(10.0, 20000.0), label="t_per",
                         doc="Time integrated at each frequency (nondimensional); the tail 10 % gives the amplitude.")
    dt = param.Number(0.1, bounds=(0.001, 2.0), label="dt", doc="RK4 step of the sweeps; must divide t_per.")
    E_from = param.Number(0.002, bounds=(0.0005, 0.05), label="E_ex from", doc="Smallest E_ex of the set.")
    E_to = param.Number(0.015, bounds=(0.0005, 0.05), label="E_ex to", doc="Largest E_ex of the set.")
    E_count = param.Integer(30, bounds=(2, 60), label="E_ex values", doc="Number of E_ex values of the set.")
    auto = param.Boolean(True, label="Update automatically",
                         doc="Recompute the shown analyses when the parameters change (off: press Compute).")

    def apply_preset(self, name: str) -> None:
        """Set the sweep settings preset ``name`` brings (nothing for a custom system)."""
        if name in PRESET_SETTINGS:
            self.param.update(**PRESET_SETTINGS[name])

    def grid(self) -> np.ndarray:
        """Return the sweeps' frequency grid (raises ``ValueError`` with slosh_core's message)."""
        grid = frequency_grid(self.nu_from, self.nu_to, self.nu_step)
        if len(grid) > MAX_FREQUENCIES:
            raise ValueError(f"nu_step = {self.nu_step!r} gives {len(grid)} frequencies from {self.nu_from:g} to "
                             f"{self.nu_to:g}: the dashboard allows at most {MAX_FREQUENCIES} (use `slosh sweep` for more)")
        return grid

    def check_sweep(self) -> None:
        """Raise ``ValueError`` (slosh_core's message) if the sweep settings do not make a sweep."""
        self.grid()
        SweepSettings(t_per=float(self.t_per), dt=float(self.dt))


# ------------------------------------------------------------------------------------------------ sweeps
@dataclass(frozen=True)
class Case:
    """One overlaid curve set: a label and the parameters it sweeps."""

    label: str
    params: SystemParams


def _without_frequency(params: SystemParams, nu_x: float) -> SystemParams:
    """Return ``params`` at ``nu_x``: requests fix the (unused) excitation frequency so that ``ν_x`` changes
    do not change them."""
    return params.replace(nu_x=nu_x)


def _case_label(p: SystemParams, compare: str, default_ring: bool = False) -> str:
    """Return the legend label of case ``p``; ``default_ring``: its baffle is the default one (the current system
    has none)."""
    baffle = "default baffle" if default_ring else "baffle"
    if compare == "baffle":
        return f"{baffle} w {p.baffle_w:g}, D {p.baffle_D:g} cm" if p.baffle else "no baffle"
    if compare == "damper":
        return f"ζ_x = {p.zeta_x:g}"
    if compare == "fig11":
        return f"{baffle if p.baffle else 'no baffle'}, ζ_x = {p.zeta_x:g}"
    return "this system"


def comparison_cases(params: SystemParams, compare: str) -> tuple[Case, ...]:
    """Return the cases of comparison ``compare`` (:data:`COMPARISONS`): the current ``params`` first, then
    the variants that differ from it (baffle toggled; ζ_x = 0.098 and 0.15; or the four of Fig. 11). A system
    without a baffle (w = 0, as system A) is compared with :func:`~app.state.default_baffle`, labelled "default".

    Raises ``ValueError`` (slosh_core's message) if a variant is not a valid system.
    """
    if compare not in COMPARISONS:
        raise ValueError(f"compare = {compare!r} is not allowed: use one of {tuple(COMPARISONS)}")
    dampers = (SMALL_DAMPER, LARGE_DAMPER)
    ring = {} if params.baffle_w > 0 else default_baffle(params.d, params.h)  # a ring of width 0 damps nothing
    variants = {
        "none": [],
        "baffle": [{"baffle": not params.baffle, **ring}],
        "damper": [{"zeta_x": z, "zeta_y": z} for z in dampers],
        "fig11": [{"baffle": b, "zeta_x": z, "zeta_y": z, **(ring if b else {})} for b in (False, True) for z in dampers],
    }[compare]
    suffix = " (current)" if compare != "none" else ""
    cases = [Case(_case_label(params, compare) + suffix, params)]
    for change in variants:
        p = params.replace(**change)
        if all(p != c.params for c in cases):
            cases.append(Case(_case_label(p, compare, default_ring=bool(ring)), p))
    return tuple(cases)


@dataclass(frozen=True)
class SweepOutcome:
    """A finished :class:`SweepRequest`: one :class:`~slosh_core.SweepResults` per case, and ``cached``, the
    fraction of the frequency points slosh_core loaded from its cache (1.0: nothing was computed)."""

    request: SweepRequest
    results: tuple[SweepResults, ...]
    cached: float


@dataclass(frozen=True)
class SweepRequest:
    """Up and down sweeps of every case over ``frequency_grid(nu_from, nu_to, nu_step)`` with ``t_per``, ``dt``."""

    cases: tuple[Case, ...]
    nu_from: float
    nu_to: float
    nu_step: float
    t_per: float
    dt: float
    compare: str = "none"
    scheduler: str | None = None

    @classmethod
    def of(cls, params: SystemParams, settings: AnalysisSettings, compare: str = "none") -> SweepRequest:
        """Return the request for ``params`` (the current system) and ``settings`` (raises ``ValueError``)."""
        settings.check_sweep()
        params = _without_frequency(params, settings.nu_from)
        return cls(comparison_cases(params, compare), *(float(getattr(settings, f)) for f in SWEEP_FIELDS),
                   compare=compare, scheduler=scheduler_address())

    @property
    def params(self) -> SystemParams:
        """The current system (the first case)."""
        return self.cases[0].params

    @property
    def grid(self) -> np.ndarray:
        return frequency_grid(self.nu_from, self.nu_to, self.nu_step)

    def run(self, progress: Progress | None = None, cancel: CancelToken | None = None) -> SweepOutcome:
        """Return the :class:`SweepOutcome` (raises ``ValueError``, :class:`~slosh_core.Cancelled`, ``WorkerError``).

        Given a job's :class:`~app.jobs.LoopProgress`, the curves so far go to its page while the sweep runs
        (its ``preview``: frequencies not reached yet are NaN)."""
        meter = CacheLook(as_progress(progress))
        show = progress.preview if isinstance(progress, LoopProgress) else None
        partial = None if show is None else lambda results: show(SweepOutcome(self, tuple(results), 0.0))
        results = sweep_many([c.params for c in self.cases], self.grid, SweepSettings(t_per=self.t_per, dt=self.dt),
                             progress=meter, cancel=cancel, scheduler=self.scheduler, partial=partial,
                             max_lane_steps=server_setting("SLOSH_MAX_LANE_STEPS", MAX_LANE_STEPS))
        return SweepOutcome(self, tuple(results), meter.cached)


class CacheLook:
    """A progress meter that passes everything on to ``meter`` and keeps the sweep's first step: the look into
    the cache, whose count is the frequency points loaded from it."""

    def __init__(self, meter: Progress):
        self.meter = meter
        self.first: tuple[int, int] | None = None

    def init(self, total: int, message: str = "") -> None:
        self.meter.init(total, message)

    def step(self, done: int, total: int, message: str = "") -> None:
        if self.first is None:
            self.first = (done, total)
        self.meter.step(done, total, message)

    def close(self) -> None:
        self.meter.close()

    @property
    def cached(self) -> float:
        """The fraction of the points that came from the cache (1.0: nothing was computed)."""
        done, total = self.first or (0, 0)
        return done / total if total else 0.0


# ------------------------------------------------------------------------------------------ stability
@dataclass(frozen=True)
class StabilityOutcome:
    """A finished stability request: its ``value`` and whether another session had computed it (``shared``)."""

    request: object
    value: object
    shared: bool


def _shared(request, compute, progress: Progress, cancel: CancelToken | None) -> StabilityOutcome:
    def waiting():
        progress.step(0, 1, "another session is computing the same analysis: waiting for it")

    value, shared = STABILITY_RESULTS.get(request, compute, cancel, waiting)
    return StabilityOutcome(request, value, shared)


@dataclass(frozen=True)
class DiagramRequest:
    """Planar branch, Floquet multipliers, special points and swirl branches of ``params`` at its ``E_ex``."""

    params: SystemParams
    nu_from: float
    nu_to: float

    @classmethod
    def of(cls, params: SystemParams, settings: AnalysisSettings) -> DiagramRequest:
        return cls(_without_frequency(params, settings.nu_from), float(settings.nu_from), float(settings.nu_to))

    def run(self, progress: Progress | None = None, cancel: CancelToken | None = None) -> StabilityOutcome:
        """Return the outcome whose value is the :class:`~slosh_core.BifurcationDiagram`."""
        meter = as_progress(progress)

        def compute() -> BifurcationDiagram:
            return bifurcation_points(self.params, self.nu_from, self.nu_to, progress=meter, cancel=cancel)

        return _shared(self, compute, meter, cancel)


@dataclass(frozen=True)
class SetResult:
    """The bifurcation set and the system's linear frequencies (drawn as references in the same plane)."""

    set: BifurcationSet
    linear: LinearFrequencies


@dataclass(frozen=True)
class SetRequest:
    """Bifurcation set of ``params`` (its ``E_ex`` unused) for ``E_count`` values in ``[E_from, E_to]`` over
    ``[nu_from, nu_to]``."""

    params: SystemParams
    E_from: float
    E_to: float
    E_count: int
    nu_from: float
    nu_to: float

    @classmethod
    def of(cls, params: SystemParams, settings: AnalysisSettings):
        p = _without_frequency(params, settings.nu_from).replace(E_ex=float(settings.E_from))
        return cls(p, float(settings.E_from), float(settings.E_to), int(settings.E_count), float(settings.nu_from),
                   float(settings.nu_to))

    def run(self, progress: Progress | None = None, cancel: CancelToken | None = None) -> StabilityOutcome:
        """Return the outcome whose value is a :class:`SetResult`."""
        meter = as_progress(progress)

        def compute() -> SetResult:
            options = BifurcationSetOptions(self.E_from, self.E_to, self.E_count, nu_from=self.nu_from,
                                            nu_to=self.nu_to)
            return SetResult(bifurcation_set(self.params, options, progress=meter, cancel=cancel),
                             linear_frequencies(self.params))

        return _shared(self, compute, meter, cancel)


@dataclass(frozen=True)
class Shading:
    """The planar response's validity class over the set's plane (``validity`` None if it could not be
    computed, and ``problem`` says why)."""

    validity: ValidityMap | None
    problem: str = ""


@dataclass(frozen=True)
class ShadingRequest(SetRequest):
    """The validity shading of the plane of the :class:`SetRequest` with the same fields.

    Its own request, run after the set, so that the set is drawn as soon as it is found and the shading
    follows (on a 25 × 10 grid of planar orbits, :data:`VALIDITY_NU_POINTS` × :data:`VALIDITY_E_POINTS`).
    """

    def run(self, progress: Progress | None = None, cancel: CancelToken | None = None) -> StabilityOutcome:
        """Return the outcome whose value is a :class:`Shading`."""
        meter = as_progress(progress)

        def compute() -> Shading:
            meter.init(1, "model validity over the plane")
            try:
                plane = planar_validity_map(self.params, np.linspace(self.nu_from, self.nu_to, VALIDITY_NU_POINTS),
                                            np.linspace(self.E_from, self.E_to, min(self.E_count, VALIDITY_E_POINTS)),
                                            cancel=cancel)
            except (ValueError, RuntimeError) as exc:  # the set stands without its shading
                return Shading(None, f"no validity shading: {exc}")
            return Shading(plane)

        return _shared(self, compute, meter, cancel)


# --------------------------------------------------------------------------------- what changed since
def _values(request) -> dict:
    """Return the request's inputs as ``{name: value}`` (the current system's parameters flattened in)."""
    out = {}
    for f in fields(request):
        value = getattr(request, f.name)
        if f.name == "cases":
            out.update({k: v for k, v in value[0].params.to_dict().items() if k != "nu_x"})
        elif f.name == "compare":
            out["comparison"] = f"“{COMPARISONS[value]}”"
        elif isinstance(value, SystemParams):
            unused = ("nu_x", "E_ex") if isinstance(request, SetRequest) else ("nu_x",)
            out.update({k: v for k, v in value.to_dict().items() if k not in unused})
        elif f.name != "scheduler":
            out[f.name] = value
    return out


def _show(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(_show(v) for v in value) + ")"
    return str(value)


def describe_change(shown, current) -> str:
    """Return ``'E_ex 0.01 → 0.012, baffle False → True'``: the inputs in which two requests differ."""
    old, new = _values(shown), _values(current)
    changed = [f"{k} {_show(old.get(k))} → {_show(new.get(k))}" for k in new if old.get(k) != new.get(k)]
    return ", ".join(changed) or "other settings"

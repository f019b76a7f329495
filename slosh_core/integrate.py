"""``simulate()``: time histories of the coupled system by fixed-step RK4 (the paper's) or adaptive DOP853.

Time is nondimensional (``t √(k/M)``), coordinates in units of d. The state is ``y = (P, Ṗ)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import DOP853

from .engine import AMPLITUDE_BOUND, MAX_LANE_STEPS, check_budget, check_step, integrate_lanes
from .equations import Model, acceleration, build_model, check_state, mass_matrix, wall_height
from .errors import ModelError
from .kernels import STATUS
from .params import BOUNDS, TIME_MAX, SystemParams

ENGINES = ("numba", "numpy")

MAX_SAMPLES = 1_000_000
"""Default limit on the samples a history keeps (``t_end / (dt · record_every)``): about 250 MB while it is
built and post-processed (measured peak 1.3 GB for 1e7 samples). Raise it with ``max_samples`` (CLI
``--max-samples``) or keep every k-th step (``record_every``, CLI ``--record-every``)."""

NUMPY_STEP_COST = 1000
"""Cost of one reference-RHS (``engine='numpy'``) RK4 step in compiled lane-steps (measured: 0.5 ms vs 0.4 µs)."""

DOP853_COST_PER_TIME = 20_000
"""Cost of DOP853 (in Python, adaptive) per unit of nondimensional time, in compiled lane-steps (measured:
about 130 time units per second at rtol 1e-9)."""

INITIAL_BOUND = 100.0
"""Largest allowed initial |P_i| (units of d). A start beyond ``amplitude_bound`` is a diverged response
(:class:`IntegrationError` at the first step); a start far beyond it would overflow in the first step."""

VELOCITY_BOUND = 2000.0
"""Largest allowed initial |Ṗ_i| (d per unit time): :data:`INITIAL_BOUND` times the largest frequency, 20."""


class IntegrationError(ModelError):
    """Integration stopped: ``t`` is when, ``cause`` why, ``partial`` the history up to then."""

    def __init__(self, message: str, t: float, cause: str, partial: SimulationResult | None = None):
        super().__init__(message, t)
        self.cause = cause
        self.partial = partial


@dataclass(frozen=True)
class SimulationResult:
    """A time history: ``t`` (n,), ``P`` and ``V = Ṗ`` (n, ndof) in the order of ``dof_names``; ``eta`` the
    wave height at (a, 0); ``params`` and the solver settings that made it."""

    params: SystemParams
    dof_names: tuple[str, ...]
    t: np.ndarray
    P: np.ndarray
    V: np.ndarray
    eta: np.ndarray
    method: str
    dt: float
    info: dict = field(default_factory=dict)

    def coordinate(self, name: str) -> np.ndarray:
        """Return the history of coordinate ``name`` (``'X'``, ``'q2'`` …)."""
        return self.P[:, self.dof_names.index(name)]

    def velocity(self, name: str) -> np.ndarray:
        """Return the history of the velocity of coordinate ``name``."""
        return self.V[:, self.dof_names.index(name)]

    @property
    def final_state(self) -> np.ndarray:
        """Return ``y = (P, Ṗ)`` at the last time."""
        return np.concatenate([self.P[-1], self.V[-1]])

    def tail_max(self, fraction: float = 0.1) -> dict[str, float]:
        """Return max |·| of every coordinate and of ``eta`` over the last ``fraction`` of the time span."""
        if not 0 < fraction <= 1:
            raise ValueError(f"fraction = {fraction!r} is not allowed: it must be in (0, 1]")
        t0 = self.t[-1] - fraction * (self.t[-1] - self.t[0])
        sel = self.t >= t0
        out = {name: float(np.max(np.abs(self.P[sel, i]))) for i, name in enumerate(self.dof_names)}
        out["eta"] = float(np.max(np.abs(self.eta[sel])))
        return out


def initial_state(model: Model, initial=None) -> np.ndarray:
    """Return ``y0`` from ``initial``: None (rest), a dict ``{'q2': 0.01, 'dq2': …}`` or an array of 2·ndof."""
    n = model.ndof
    y0 = np.zeros(2 * n)
    if initial is None:
        return y0
    if isinstance(initial, dict):
        for key, value in initial.items():
            name, offset = (key[1:], n) if key.startswith("d") and key[1:] in model.dof_names else (key, 0)
            if name not in model.dof_names:
                raise ValueError(f"initial condition {key} = {value!r} is not allowed: unknown coordinate {name!r}; "
                                 f"this model's coordinates are "
                                 f"{', '.join(model.dof_names)} (and their velocities d{model.dof_names[0]} …)")
            if not np.isfinite(value):
                raise ValueError(f"initial condition {key} = {value!r} is not finite")
            y0[model.index(name) + offset] = float(value)
        return y0
    y0 = np.asarray(initial, dtype=float)
    if y0.shape != (2 * n,):
        raise ValueError(f"initial state has shape {y0.shape}; this model needs ({2 * n},) = (P, Ṗ) for {model.dof_names}")
    if not np.all(np.isfinite(y0)):
        raise ValueError("initial state is not finite")
    return y0.copy()


def _validate_times(t_end: float, dt: float, t_start: float) -> None:
    """Raise ``ValueError`` unless the times are in their :data:`~slosh_core.params.BOUNDS` and ``dt`` fits in the span."""
    if not (isinstance(t_start, (int, float)) and np.isfinite(t_start) and abs(t_start) <= TIME_MAX):
        raise ValueError(f"t_start = {t_start!r} is not allowed: it must be a finite number in "
                         f"[-{TIME_MAX:g}, {TIME_MAX:g}]")
    if not (isinstance(t_end, (int, float)) and np.isfinite(t_end) and 0 < t_end - t_start <= TIME_MAX):
        raise ValueError(f"t_end = {t_end!r} is not allowed: it must be a finite number in ({t_start:g}, "
                         f"{t_start + TIME_MAX:g}] ({BOUNDS['t_end'].reason}, from t_start = {t_start:g})")
    BOUNDS["dt"].check("dt", dt)
    if not dt <= (t_end - t_start):
        raise ValueError(f"dt = {dt!r} is not allowed: it must be in [{BOUNDS['dt'].lo:g}, t_end - t_start] = "
                         f"[{BOUNDS['dt'].lo:g}, {t_end - t_start:g}]")


def _check_initial(model: Model, y0: np.ndarray) -> None:
    """Raise ``ValueError`` unless every initial |P_i| is at most :data:`INITIAL_BOUND` and every |Ṗ_i| at most
    :data:`VELOCITY_BOUND`."""
    n = model.ndof
    for offset, limit, prefix in ((0, INITIAL_BOUND, ""), (n, VELOCITY_BOUND, "d")):
        part = np.abs(y0[offset:offset + n])
        if np.any(part > limit):
            i = int(np.argmax(part))
            raise ValueError(f"initial condition {prefix}{model.dof_names[i]} = {y0[offset + i]!r} is not allowed: it "
                             f"must be in [-{limit:g}, {limit:g}] (units of d{' per unit time' if prefix else ''})")


def _guard(model: Model, y: np.ndarray, t: float, bound: float) -> None:
    n = model.ndof
    check_state(model, y[:n], y[n:], t)
    big = np.max(np.abs(y[:n]))
    if big > bound:
        name = model.dof_names[int(np.argmax(np.abs(y[:n])))]
        raise ModelError(
            f"the response diverged at t = {t:.6g}: |{name}| = {big:.3g} d exceeds the bound {bound:g} d", t
        )


def _rhs(model: Model):
    n = model.ndof

    def f(t, y):
        return np.concatenate([y[n:], acceleration(model, y[:n], y[n:], t)])

    return f


@dataclass(frozen=True)
class _Run:
    """One integration for a method of :data:`METHODS`: ``model`` from ``y0`` at ``t_start`` to ``t_end``
    (nondimensional), step (fixed-step methods) or output interval ``dt``, a sample every ``record_every``
    steps, ``bound`` on every |coordinate| (units of d), tolerances ``rtol``, ``atol`` (adaptive methods)."""

    model: Model
    y0: np.ndarray
    t_start: float
    t_end: float
    dt: float
    record_every: int
    bound: float
    rtol: float
    atol: float


def _rk4(run: _Run):
    model, y0, t_start, t_end, dt, record_every, bound = (run.model, run.y0, run.t_start, run.t_end, run.dt,
                                                          run.record_every, run.bound)
    f = _rhs(model)
    n_steps = int(round((t_end - t_start) / dt))
    ts, ys = [t_start], [y0]
    y = y0.copy()
    t = t_start
    for step in range(1, n_steps + 1):
        k1 = f(t, y)
        k2 = f(t + dt / 2, y + dt / 2 * k1)
        k3 = f(t + dt / 2, y + dt / 2 * k2)
        k4 = f(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t = t_start + step * dt
        try:
            _guard(model, y, t, bound)
        except ModelError as exc:
            return np.array(ts), np.array(ys), (t, str(exc))
        if step % record_every == 0 or step == n_steps:
            ts.append(t)
            ys.append(y)
    return np.array(ts), np.array(ys), None


def _explain_step_failure(model: Model, t: float, y: np.ndarray, message: str) -> str:
    """Say why an adaptive step collapsed: usually a mass matrix on the verge of losing definiteness."""
    n = model.ndof
    smallest = np.linalg.eigvalsh(mass_matrix(model, y[:n]))[0]
    reference = np.linalg.eigvalsh(model.M0)[0]
    if smallest < 1e-2 * reference:
        return (
            f"the mass matrix M(P) stopped being positive definite near t = {t:.6g} (smallest eigenvalue "
            f"{smallest:.3g}, {reference:.3g} at rest): the amplitude is beyond the {model.params.truncation!r} "
            f"expansion's validity"
        )
    return f"DOP853 failed at t = {t:.6g}: {message}"


def _dop853(run: _Run):
    """Step scipy's DOP853 by hand, sampling its dense output at every ``dt`` (as ``solve_ivp(t_eval=…)``).

    Every evaluation of the right-hand side is guarded (:func:`_guard`, a function of that state alone):
    the first state outside the model's domain or beyond ``run.bound`` stops the run there, keeping the
    samples of the steps accepted before it. A collapsed step size stops it too (:func:`_explain_step_failure`).
    """
    model, t_start, t_end = run.model, run.t_start, run.t_end
    f = _rhs(model)

    def guarded(t, y):
        _guard(model, y, t, run.bound)
        return f(t, y)

    n_out = int(round((t_end - t_start) / (run.dt * run.record_every)))
    t_eval = np.linspace(t_start, t_end, n_out + 1)
    ts, ys = [], []
    filled = 0

    def samples():
        return (np.concatenate(ts), np.vstack(ys)) if ts else (t_eval[:0], np.empty((0, run.y0.size)))

    try:
        solver = DOP853(guarded, t_start, run.y0, t_end, rtol=run.rtol, atol=run.atol)
        while solver.status == "running":
            t_before, y_before = solver.t, solver.y
            message = solver.step()
            if solver.status == "failed":
                return (*samples(), (t_before, _explain_step_failure(model, t_before, y_before, message)))
            upto = np.searchsorted(t_eval, solver.t, side="right")
            if upto > filled:
                ts.append(t_eval[filled:upto])
                ys.append(solver.dense_output()(t_eval[filled:upto]).T)
                filled = upto
    except ModelError as exc:
        return (*samples(), (exc.t, str(exc)))
    return (*samples(), None)


def _rk4_compiled(run: _Run):
    model, y0, t_start, t_end, dt, record_every, bound = (run.model, run.y0, run.t_start, run.t_end, run.dt,
                                                          run.record_every, run.bound)
    n_steps = int(round((t_end - t_start) / dt))
    lanes = integrate_lanes(model.params, y0, t_start, n_steps, dt, record_every=record_every, amplitude_bound=bound)
    rows = lanes.record[0]
    ts = t_start + dt * record_every * np.arange(len(rows))
    code = int(lanes.status[0])
    if code == 0:
        if n_steps % record_every:
            rows = np.vstack([rows, lanes.y])
            ts = np.append(ts, t_end)
        return ts, rows, None
    t_fail = float(lanes.t_stop[0])
    good = (int(round((t_fail - t_start) / dt)) - 1) // record_every + 1
    reason = STATUS[code]
    if code == 2:
        reason += f": the amplitude is beyond the {model.params.truncation!r} expansion's validity"
    elif code == 3:
        reason = f"the response diverged: {reason} {bound:g} d"
    return ts[:good], rows[:good], (t_fail, f"{reason} (at t = {t_fail:.6g})")


@dataclass(frozen=True)
class IntegrationMethod:
    """An entry of :data:`METHODS`: how :func:`simulate` runs one method.

    Contract of a runner ``engines[name](run)``: integrate the ``_Run``, guard every step (or every
    evaluation) with the model's checks and ``run.bound``, and return ``(t, y, failure)``: the sample
    times, the states ``(P, Ṗ)`` there and None, or ``(t_fail, message)`` with the samples before the
    failure. ``fixed_step``: ``dt`` is the step and must divide the span into whole steps. An engine of
    :data:`ENGINES` that the method lacks runs its ``'numpy'`` runner.
    """

    description: str
    fixed_step: bool
    engines: dict[str, Callable[[_Run], tuple]]


METHODS: dict[str, IntegrationMethod] = {
    "rk4": IntegrationMethod("classical fixed-step Runge–Kutta, step dt (the paper's scheme)", True,
                             {"numba": _rk4_compiled, "numpy": _rk4}),
    "dop853": IntegrationMethod("scipy's adaptive 8th-order Dormand–Prince (rtol, atol), sampled every dt", False,
                                {"numpy": _dop853}),
}
"""Integration methods by name (the CLI's ``--method`` choices)."""


def simulate(
    params: SystemParams,
    t_end: float = 200.0,
    dt: float = 0.1,
    initial=None,
    method: str = "rk4",
    t_start: float = 0.0,
    record_every: int = 1,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    amplitude_bound: float = AMPLITUDE_BOUND,
    raise_on_error: bool = True,
    engine: str = "numba",
    max_samples: int = MAX_SAMPLES,
    max_lane_steps: float = MAX_LANE_STEPS,
) -> SimulationResult:
    """Return the :class:`SimulationResult` of ``params`` from ``t_start`` to ``t_end`` (nondimensional).

    ``method='rk4'``: classical fixed-step Runge–Kutta with step ``dt`` (the paper's scheme);
    ``'dop853'``: scipy's adaptive 8th-order scheme (``rtol``, ``atol``), sampled every ``dt``.
    ``engine``: ``'numba'`` (compiled kernels of :mod:`~slosh_core.kernels`, default) or ``'numpy'`` (the
    pure reference RHS of :mod:`~slosh_core.equations`); DOP853 always uses the reference RHS.
    ``initial``: None (rest), a dict of coordinates/velocities (``{'q2': 0.01, 'q5': 0.001, 'dX': 0}``)
    or a state array ``(P, Ṗ)``. The excitation phase is ``ν_x t``, so a run continued from ``t_start``
    keeps it continuous. A sample is kept every ``record_every`` steps. If the state stops being finite,
    ``M(P)`` stops being positive definite, or a coordinate exceeds ``amplitude_bound`` (units of d),
    :class:`IntegrationError` is raised naming the time and cause (its ``partial`` holds the history so
    far); with ``raise_on_error=False`` the partial result is returned with ``info['error']`` set.

    Bounds, checked before any step (``ValueError``): the times and ``dt`` in their
    :data:`~slosh_core.params.BOUNDS`; an RK4 ``dt`` within the stability limit of the stiffest linear mode
    (:func:`~slosh_core.engine.check_step`); at most ``max_samples`` samples; at most ``max_lane_steps`` of work
    (compiled RK4 steps, or their equivalent: :data:`NUMPY_STEP_COST`, :data:`DOP853_COST_PER_TIME`); initial
    coordinates within :data:`INITIAL_BOUND` and velocities within :data:`VELOCITY_BOUND`.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: use one of {tuple(METHODS)}")
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not allowed: use one of {ENGINES}")
    _validate_times(t_end, dt, t_start)
    if not (isinstance(record_every, (int, np.integer)) and 1 <= record_every <= max(1, round((t_end - t_start) / dt))):
        raise ValueError(f"record_every = {record_every!r} is not allowed: it must be an integer from 1 to the number "
                         f"of steps, {max(1, round((t_end - t_start) / dt))}")
    model = build_model(params)
    y0 = initial_state(model, initial)
    _check_initial(model, y0)
    entry = METHODS[method]
    span = t_end - t_start
    if entry.fixed_step:
        check_step(params, dt, model=model)
        if abs(span / dt - round(span / dt)) > 1e-9 * span / dt:
            raise ValueError(f"dt = {dt!r} does not divide t_end - t_start = {span!r} into whole steps")
    used = engine if engine in entry.engines else "numpy"
    samples = span / dt / record_every + 1
    if not samples <= max_samples:
        raise ValueError(f"t_end - t_start = {span:g} with dt = {dt:g} and record_every = {record_every} keeps "
                         f"{samples:.4g} samples: at most max_samples = {max_samples:g} are allowed (about "
                         f"{max_samples * 250 / 1e6:.3g} MB); raise it (slosh simulate --max-samples) or keep every "
                         "k-th step (--record-every)")
    work = span * DOP853_COST_PER_TIME if not entry.fixed_step else span / dt * (NUMPY_STEP_COST if used == "numpy" else 1)
    check_budget(work, max_lane_steps, f"this {method} run ({used} engine, t_end - t_start = {span:g}, dt = {dt:g})")
    run = _Run(model, y0, t_start, t_end, dt, int(record_every), amplitude_bound, rtol, atol)
    ts, ys, failure = entry.engines[used](run)
    n = model.ndof
    P, V = ys[:, :n], ys[:, n:]
    info = {"engine": used}
    if failure is not None:
        info |= {"error": failure[1], "t_error": failure[0]}
    result = SimulationResult(params, model.dof_names, ts, P, V, wall_height(model, P), method, dt, info)
    if failure is not None and raise_on_error:
        raise IntegrationError(failure[1], failure[0], failure[1], result)
    return result

"""The paper's experiment-simulating algorithm: slow frequency sweeps, up and down, continued state to state.

For a grid ``ν_x[0] < … < ν_x[m-1]`` and a direction (``'up'``: ascending, ``'down'``: descending), the
system is integrated for ``t_per`` at each frequency (fixed-step RK4, step ``dt``), starting from the
final state of the previous frequency. The excitation ``E_ex cos(φ)`` keeps running across the switch,
in one of two documented ways (``phase``):

- ``'continuous'`` (default): the phase angle ``φ`` is continuous, ``φ̇`` jumps from ``ν_old`` to
  ``ν_new`` — what a function generator does, and what the paper describes ("the steady state
  (displacements, velocities, and the amplitude and phase of the excitation) of the last sample" starts
  the next). The force has no jump. The system is autonomous apart from the forcing, so this is done
  by restarting the lane's clock at ``t' = (ν_old t mod 2π) / ν_new`` and forcing with ``cos(ν_new t')``.
- ``'time'``: the clock ``t`` keeps running and the force is ``cos(ν_new t)``: the phase angle jumps by
  ``(ν_new - ν_old) t`` at each switch (a force step of up to ``2 E_ex``), a kick that can move the
  state between coexisting attractors near the ends of a hysteresis loop.

``SweepResult.t_final`` is the clock at the end, so ``simulate(params.replace(nu_x=last), t_start=t_final,
initial=final_state)`` continues a sweep exactly. Each sweep starts from rest at ``t = 0`` at its first
frequency; ``'up'`` and ``'down'`` are independent sweeps (the down sweep does not continue from the
end of the up sweep, so both run at once).

Recorded per frequency, over the tail (the last ``tail_fraction`` of the ``t_per`` steps):

- ``amplitude[name]``: max ``|P_i|`` for every coordinate (``'X'``, ``'q1'`` … ``'q5'``, and ``'Y'`` with
  7 DOF) and ``amplitude['eta']`` = max ``|η(a, 0)|``, all in units of d;
- ``r2``, ``r5``: mean polar radius ``sqrt(q² + (q̇/ν_x)²)`` of the ``(q2, q̇2/ν_x)`` and
  ``(q5, q̇5/ν_x)`` attractors (paper Fig. 9);
- ``planar``: see below.

**Nonplanar re-seed.** The planar motions (``Y = q2 = q5 = 0``) form an invariant subspace: an exactly
planar state stays planar even where planar motion is unstable, and a stable planar response drives
``q2`` towards 0 exponentially (to 1e-100 and below over a sweep), which would make any later
instability take ages to show. So before integrating each frequency, ``q2`` is set to
``sign(q2) · max(|q2|, seed)`` (``+seed`` when ``q2 = 0``), velocities untouched; ``seed = 1e-4`` d by
default (``seed = 0`` disables it; a model without the mode q2 is not seeded). A nonplanar response
(``|q2| ≫ seed``) is not changed by it.

**Planar criterion.** A row is planar unless ``max|q2| > seed`` *and* ``max|q2| > planar_rtol · max|q1|``
over the tail (``planar_rtol = 0.01``): the nonplanar component has grown above its seed and is at least
1 % of the planar one. Near a bifurcation point the growth or decay of q2 is slow (critical slowing
down), so there the classification depends on ``t_per``; :mod:`slosh_core.periodic` locates such points
exactly (Floquet multipliers).

**Stopped lanes.** If the state stops being finite, ``M(P)`` stops being positive definite (the
``'full'`` truncation at large amplitude) or a coordinate exceeds ``amplitude_bound``, that frequency's
row gets NaN values, ``status`` = the engine's code and a ``messages`` entry (``row['stopped']``) with
the time and reason. ``on_stop='end'`` (default): that sweep ends there (later rows: status 4, NaN,
"not computed: …"), because continuing would need a state the model cannot give; other sweeps of the
batch go on. ``on_stop='restart'``: the sweep restarts from rest (+ seed) at the next frequency, which
breaks the continuation (the branch followed may change) and is said so in the message. Results never
carry NaN without a message.

Many sweeps at once (:func:`sweep_many`): every (parameter set, direction) is one lane of the batched
engine; lanes are split over the executor's workers (:mod:`slosh_core.jobs`), and each finished piece is
stored in the persistent cache (:mod:`slosh_core.cache`) per lane, and per chunk of frequencies while
running, so a cancelled or crashed sweep resumes at its last finished frequency.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .arrays import read_only
from .cache import Cache, make_key, resolve_cache
from .engine import AMPLITUDE_BOUND, coefficient_matrix, integrate_lanes, with_frequency
from .equations import build_model
from .jobs import Cancelled, CancelToken, as_progress, get_executor, run_round, split
from .kernels import KERNEL_VERSION, STATUS, structure_key
from .params import SystemParams

DIRECTIONS = ("up", "down", "both")
ON_STOP = ("end", "restart")
PHASES = ("continuous", "time")
SKIPPED = 4
"""Status of rows after a stop with ``on_stop='end'``: not computed."""

ROUND_SECONDS = 0.25
"""Target wall time of one round of tasks (chunk of frequencies): the cadence of progress, cancel
checks and partial cache writes."""
_LANE_STEPS_PER_S = 2.5e6  # one thread, measured (benchmarks/bench_engine.py); sizes the rounds only


@dataclass(frozen=True)
class SweepSettings:
    """Solver settings of a sweep (all part of the cache key); validated on construction."""

    t_per: float = 2500.0
    dt: float = 0.5
    seed: float = 1e-4
    tail_fraction: float = 0.1
    amplitude_bound: float = AMPLITUDE_BOUND
    on_stop: str = "end"
    phase: str = "continuous"

    def __post_init__(self) -> None:
        for name in ("t_per", "dt", "amplitude_bound"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} = {v!r} is not allowed: it must be a finite number > 0")
        if self.dt > self.t_per:
            raise ValueError(f"dt = {self.dt!r} is not allowed: it must be at most t_per = {self.t_per!r}")
        ratio = self.t_per / self.dt
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(f"dt = {self.dt!r} does not divide t_per = {self.t_per!r} into whole steps")
        if not (isinstance(self.seed, (int, float)) and math.isfinite(self.seed) and 0 <= self.seed <= 0.1):
            raise ValueError(f"seed = {self.seed!r} is not allowed: it must be in [0, 0.1] (units of d)")
        if not (isinstance(self.tail_fraction, (int, float)) and 0 < self.tail_fraction <= 1):
            raise ValueError(f"tail_fraction = {self.tail_fraction!r} is not allowed: it must be in (0, 1]")
        if self.on_stop not in ON_STOP:
            raise ValueError(f"on_stop = {self.on_stop!r} is not allowed: use one of {ON_STOP}")
        if self.phase not in PHASES:
            raise ValueError(f"phase = {self.phase!r} is not allowed: use one of {PHASES}")

    @property
    def n_steps(self) -> int:
        """RK4 steps per frequency."""
        return int(round(self.t_per / self.dt))

    @property
    def tail_steps(self) -> int:
        """Steps of the tail over which the steady amplitudes are taken."""
        return max(1, int(round(self.tail_fraction * self.n_steps)))


def frequency_grid(nu_from: float, nu_to: float, nu_step: float) -> np.ndarray:
    """Return the grid ``nu_from, nu_from + nu_step, …`` up to ``nu_to`` inclusive (values rounded to 1e-12)."""
    for name, v in (("nu_from", nu_from), ("nu_to", nu_to), ("nu_step", nu_step)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"{name} = {v!r} is not allowed: it must be a finite number")
    if not nu_step > 0:
        raise ValueError(f"nu_step = {nu_step!r} is not allowed: it must be > 0")
    if not nu_from > 0:
        raise ValueError(f"nu_from = {nu_from!r} is not allowed: the excitation frequency must be > 0")
    if not nu_to > nu_from:
        raise ValueError(f"nu_to = {nu_to!r} is not allowed: it must be greater than nu_from = {nu_from!r}")
    n = int(math.floor((nu_to - nu_from) / nu_step + 1e-9)) + 1
    if n > 100_000:
        raise ValueError(f"nu_step = {nu_step!r} gives {n} frequencies: at most 100000 are allowed")
    return np.round(nu_from + nu_step * np.arange(n), 12)


def _num(name: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r} is not allowed: it must be a number") from None


def _check_grid(nu_grid) -> np.ndarray:
    grid = np.array(nu_grid, dtype=float, ndmin=1)
    if grid.ndim != 1 or grid.size == 0:
        raise ValueError(f"nu_grid has shape {grid.shape}: give a nonempty 1-D sequence of frequencies")
    if not np.all(np.isfinite(grid)) or np.any(grid <= 0) or np.any(grid > 20):
        raise ValueError(f"nu_grid = {grid!r} is not allowed: every frequency must be finite and in (0, 20]")
    if np.any(np.diff(grid) <= 0):
        raise ValueError("nu_grid is not allowed: it must be strictly increasing (direction='down' reverses it)")
    grid.setflags(write=False)
    return grid


def _directions(direction: str) -> tuple[str, ...]:
    if direction not in DIRECTIONS:
        raise ValueError(f"direction = {direction!r} is not allowed: use one of {DIRECTIONS}")
    return ("up", "down") if direction == "both" else (direction,)


# ------------------------------------------------------------------------------------------------ results


@dataclass(frozen=True, eq=False)
class SweepResult:
    """One sweep in one direction; arrays are per frequency, in sweep order (``nu_x`` descending for down).

    ``amplitude``: name → tail max |·| (``'X'``, ``'q1'`` … ``'q5'``, ``'Y'`` with 7 DOF, ``'eta'`` the
    wall wave height at (a, 0)), units of d; ``r2``, ``r5`` mean polar radii of the nonplanar attractors;
    ``planar`` the module's criterion (False on stopped rows); ``status`` 0 ok, 1–3 the engine's stop
    codes (:data:`~slosh_core.kernels.STATUS`), 4 not computed after a stop; ``messages`` '' or why a row
    is NaN; ``final_state`` / ``t_final`` the state and time after the last computed frequency.
    """

    params: SystemParams
    direction: str
    nu_x: np.ndarray
    amplitude: dict[str, np.ndarray]
    r2: np.ndarray
    r5: np.ndarray
    planar: np.ndarray
    status: np.ndarray
    messages: tuple[str, ...]
    t_per: float
    dt: float
    seed: float
    tail_fraction: float
    final_state: np.ndarray = field(repr=False)
    t_final: float = 0.0

    @property
    def ok(self) -> np.ndarray:
        """Boolean array: the row was computed to the end of its ``t_per``."""
        return self.status == 0

    @property
    def stopped(self) -> str | None:
        """The first stop message of this sweep, or None if every frequency finished."""
        for code, msg in zip(self.status, self.messages):
            if code != 0:
                return msg
        return None

    def rows(self) -> list[dict]:
        """Return one dict per frequency: ``nu_x``, the amplitudes, ``eta``, ``r2``, ``r5``, ``planar``
        (None on a stopped row) and ``stopped`` (None, or the message of a NaN row)."""
        out = []
        names = list(self.amplitude)
        for k in range(len(self.nu_x)):
            ok = bool(self.status[k] == 0)
            row = {"nu_x": float(self.nu_x[k])}
            row.update({name: float(self.amplitude[name][k]) for name in names})
            row["r2"] = float(self.r2[k])
            row["r5"] = float(self.r5[k])
            row["planar"] = bool(self.planar[k]) if ok else None
            row["stopped"] = None if ok else self.messages[k]
            out.append(row)
        return out


class SweepResults(Mapping):
    """The sweeps of one parameter set by direction (``'up'``, ``'down'``): a read-only mapping."""

    def __init__(self, params: SystemParams, by_direction: dict[str, SweepResult]) -> None:
        self._params = params
        self._by = dict(by_direction)

    @property
    def params(self) -> SystemParams:
        return self._params

    def __getitem__(self, direction: str) -> SweepResult:
        return self._by[direction]

    def __iter__(self) -> Iterator[str]:
        return iter(self._by)

    def __len__(self) -> int:
        return len(self._by)

    def __repr__(self) -> str:
        return f"SweepResults({list(self._by)}, {len(next(iter(self._by.values())).nu_x)} frequencies)"

    def rows(self) -> dict[str, list[dict]]:
        """Return ``{direction: SweepResult.rows()}``."""
        return {d: r.rows() for d, r in self._by.items()}

    @property
    def stopped(self) -> str | None:
        """The first stop message over the directions, or None."""
        for d, r in self._by.items():
            if r.stopped:
                return f"{d}: {r.stopped}"
        return None


# ------------------------------------------------------------------------------------------ lane plumbing


@dataclass
class _Lane:
    """One (parameter set, direction): its grid in sweep order, cache key, and running state."""

    index: int
    params: SystemParams
    direction: str
    grid: np.ndarray
    key: str
    dof_names: tuple[str, ...]
    seed_index: int
    y: np.ndarray = None
    t: float = 0.0
    k: int = 0
    amp: np.ndarray = None
    rad: np.ndarray = None
    status: np.ndarray = None
    t_stop: np.ndarray = None

    def reset(self) -> None:
        n, m = len(self.dof_names), len(self.grid)
        self.y = np.zeros(2 * n)
        self.t = 0.0
        self.k = 0
        self.amp = np.full((m, n + 1), np.nan)
        self.rad = np.full((m, n), np.nan)
        self.status = np.full(m, -1, dtype=np.int64)
        self.t_stop = np.full(m, np.nan)

    @property
    def complete(self) -> bool:
        return self.k >= len(self.grid)

    def payload(self) -> tuple[dict, dict]:
        arrays = {"nu": self.grid, "amp": self.amp, "rad": self.rad, "status": self.status, "t_stop": self.t_stop,
                  "y": self.y, "t": np.array(self.t), "k": np.array(self.k)}
        return arrays, {"dof_names": list(self.dof_names)}

    def load(self, arrays: dict, header: dict, final: bool) -> bool:
        """Take a stored payload; return False (and keep a fresh state) if it does not fit this lane."""
        n, m = len(self.dof_names), len(self.grid)
        try:
            k = int(arrays["k"])
            good = (
                header.get("dof_names") == list(self.dof_names)
                and np.array_equal(arrays["nu"], self.grid)
                and arrays["amp"].shape == (m, n + 1) and arrays["rad"].shape == (m, n)
                and arrays["status"].shape == (m,) and arrays["t_stop"].shape == (m,)
                and arrays["y"].shape == (2 * n,) and np.all(np.isfinite(arrays["y"]))
                and 0 <= k <= m and (k == m or not final)
                and np.all(arrays["status"][:k] >= 0) and np.all(arrays["status"][k:] == -1)
                and math.isfinite(float(arrays["t"]))
            )
        except (KeyError, TypeError, ValueError):
            good = False
        if not good:
            self.reset()
            return False
        self.y = arrays["y"].astype(float).copy()
        self.t = float(arrays["t"])
        self.k = k
        self.amp = arrays["amp"].astype(float).copy()
        self.rad = arrays["rad"].astype(float).copy()
        self.status = arrays["status"].astype(np.int64).copy()
        self.t_stop = arrays["t_stop"].astype(float).copy()
        return True


def _lane_key(params: SystemParams, grid: np.ndarray, direction: str, s: SweepSettings) -> str:
    from . import MODEL_VERSION

    p = params.to_dict()
    p.pop("nu_x")  # the grid sets the excitation frequency
    description = {
        "params": p,
        "grid": [float(x) for x in grid],
        "direction": direction,
        "settings": {"t_per": s.t_per, "dt": s.dt, "seed": s.seed, "tail_fraction": s.tail_fraction,
                     "amplitude_bound": s.amplitude_bound, "on_stop": s.on_stop, "phase": s.phase},
        "model_version": MODEL_VERSION,
        "kernel_version": KERNEL_VERSION,
    }
    return make_key("sweep", description)


def _partial_key(key: str) -> str:
    return "partial/" + key


@dataclass(frozen=True)
class LaneTask:
    """A chunk of work for :func:`advance_lanes`: L lanes of one kernel structure, up to m frequencies each.

    ``nu`` (L, m) the frequencies to run (NaN-padded after ``counts[lane]``); ``rows`` the packed
    coefficients; ``y`` (L, 2n), ``t`` (L,) the start states and clocks; ``nu_prev`` (L,) the frequency
    the clock ``t`` belongs to (NaN at a sweep's start).
    """

    params: tuple[SystemParams, ...]
    rows: np.ndarray
    y: np.ndarray
    t: np.ndarray
    nu_prev: np.ndarray
    nu: np.ndarray
    counts: np.ndarray
    seed_index: int
    settings: SweepSettings
    threads: int = 1


@dataclass(frozen=True)
class LaneChunk:
    """What :func:`advance_lanes` returns: final ``y``, ``t`` and per-(lane, frequency) statistics."""

    y: np.ndarray
    t: np.ndarray
    amp: np.ndarray
    rad: np.ndarray
    status: np.ndarray
    t_stop: np.ndarray


def reseed(y: np.ndarray, index: int, seed: float) -> None:
    """Set ``y[:, index]`` to ``sign · max(|·|, seed)`` in place (``+seed`` for 0); nothing if ``index < 0``."""
    if index < 0 or seed <= 0:
        return
    q = y[:, index]
    y[:, index] = np.copysign(np.maximum(np.abs(q), seed), q)


def switch_clock(t: np.ndarray, nu_old: np.ndarray, nu_new: np.ndarray, phase: str = "continuous") -> np.ndarray:
    """Return the clock at which forcing ``cos(nu_new t')`` continues after ``cos(nu_old t)`` stopped at ``t``.

    ``'continuous'``: ``t' = (nu_old t mod 2π) / nu_new`` (same phase angle); ``'time'``: ``t' = t``.
    Where ``nu_old`` is NaN (a sweep's start), ``t`` is kept.
    """
    t = np.asarray(t, dtype=float)
    if phase == "time":
        return t.copy()
    nu_old = np.asarray(nu_old, dtype=float)
    fresh = np.isnan(nu_old)
    angle = np.mod(np.where(fresh, 0.0, nu_old) * t, 2 * np.pi)
    return np.where(fresh, t, angle / np.asarray(nu_new, dtype=float))


def advance_lanes(task: LaneTask) -> LaneChunk:
    """Run ``task``: for every lane, ``counts[lane]`` consecutive frequencies of ``t_per`` each, continued
    state to state with the re-seed; a lane stops at a bad state (``on_stop='end'``) or restarts from rest
    at the next frequency (``'restart'``). Runs in any process (it is what executors ship)."""
    s = task.settings
    L, m = task.nu.shape
    n = task.y.shape[1] // 2
    y = np.array(task.y, dtype=float)
    t = np.array(task.t, dtype=float)
    amp = np.full((L, m, n + 1), np.nan)
    rad = np.full((L, m, n), np.nan)
    status = np.full((L, m), -1, dtype=np.int64)
    t_stop = np.full((L, m), np.nan)
    alive = np.ones(L, dtype=bool)
    p0 = task.params[0]
    for j in range(m):
        idx = np.flatnonzero(alive & (j < task.counts))
        if idx.size == 0:
            break
        nu = task.nu[idx, j]
        rows = with_frequency(p0, task.rows[idx], nu)
        ys = y[idx]
        reseed(ys, task.seed_index, s.seed)
        nu_old = task.nu_prev[idx] if j == 0 else task.nu[idx, j - 1]
        t_start = switch_clock(t[idx], nu_old, nu, s.phase)
        res = integrate_lanes([task.params[i] for i in idx], ys, t_start, s.n_steps, s.dt, tail_steps=s.tail_steps,
                              amplitude_bound=s.amplitude_bound, coefficients=rows, threads=task.threads)
        good = res.status == 0
        amp[idx, j] = np.where(good[:, None], res.amp_max, np.nan)
        rad[idx, j] = np.where(good[:, None], res.radius_mean, np.nan)
        status[idx, j] = res.status
        t_stop[idx, j] = res.t_stop
        y[idx] = res.y
        t[idx] = np.where(good, res.t, t_start + s.n_steps * s.dt)
        for i, lane in enumerate(idx):
            if not good[i]:
                if s.on_stop == "end":
                    alive[lane] = False
                    t[lane] = res.t[i]
                else:
                    y[lane] = 0.0
    return LaneChunk(y, t, amp, rad, status, t_stop)


def _stop_message(lane: _Lane, k: int, s: SweepSettings) -> str:
    code = int(lane.status[k])
    nu = lane.grid[k]
    if code == SKIPPED:
        stop = int(np.flatnonzero((lane.status > 0) & (lane.status != SKIPPED))[0])
        return f"not computed: the sweep stopped at nu_x = {lane.grid[stop]:.6g}"
    reason = STATUS.get(code, f"status {code}")
    if code == 2:
        reason += f" (the amplitude is beyond the {lane.params.truncation!r} expansion's validity)"
    elif code == 3:
        reason += f" {s.amplitude_bound:g} d (the response diverged)"
    tail = "; the sweep ends here" if s.on_stop == "end" else "; the sweep restarts from rest at the next frequency"
    return f"stopped at nu_x = {nu:.6g}: {reason} at t = {lane.t_stop[k]:.6g}{tail}"


def _apply(lane: _Lane, chunk: LaneChunk, row: int, count: int, s: SweepSettings) -> None:
    """Take lane ``row`` of ``chunk`` (``count`` frequencies were asked) into ``lane``."""
    k0 = lane.k
    for j in range(count):
        code = int(chunk.status[row, j])
        if code < 0:
            break
        lane.amp[k0 + j] = chunk.amp[row, j]
        lane.rad[k0 + j] = chunk.rad[row, j]
        lane.status[k0 + j] = code
        lane.t_stop[k0 + j] = chunk.t_stop[row, j]
        lane.k = k0 + j + 1
        if code != 0 and s.on_stop == "end":
            lane.status[lane.k:] = SKIPPED
            lane.k = len(lane.grid)
            break
    lane.y = chunk.y[row].copy()
    lane.t = float(chunk.t[row])


def _cost(lane: _Lane) -> float:
    return 1.3 if lane.params.baffle else 1.0  # measured: the Miles envelope (three square roots per RHS)


def _deal(lanes: Sequence[_Lane], parts: int) -> list[list[_Lane]]:
    """Deal lanes (costly first) round-robin into ``parts`` groups of near-equal work."""
    ordered = sorted(lanes, key=_cost, reverse=True)
    parts = max(1, min(parts, len(ordered)))
    return [ordered[i::parts] for i in range(parts)]


class _Runner:
    """Advance owned lanes round by round on an executor, storing each finished piece."""

    def __init__(self, s: SweepSettings, store: Cache | None, executor, meter, cancel, chunk, timeout, counter):
        self.s, self.store, self.executor, self.meter, self.cancel = s, store, executor, meter, cancel
        self.chunk, self.timeout, self.counter = chunk, timeout, counter
        self.workers = executor.workers  # a Dask executor asks its scheduler: once per job
        self._warned = False
        self._rows: dict[SystemParams, np.ndarray] = {}

    def rows(self, p: SystemParams) -> np.ndarray:
        if p not in self._rows:
            self._rows[p] = coefficient_matrix([p])[0]
        return self._rows[p]

    def _tasks(self, active: list[_Lane], m: int) -> tuple[list[LaneTask], list[list[_Lane]]]:
        groups: dict[tuple, list[_Lane]] = {}
        for lane in active:
            groups.setdefault(structure_key(lane.params), []).append(lane)
        tasks, members = [], []
        threads = self.executor.threads_per_task
        for group in groups.values():
            for part in split(group, 1) if threads > 1 else _deal(group, self.workers):
                # with threads > 1 the engine splits a task's lanes contiguously: order them dealt
                part = [x for g in _deal(part, threads) for x in g] if threads > 1 else part
                counts = np.array([min(m, len(x.grid) - x.k) for x in part])
                nu = np.full((len(part), m), np.nan)
                for i, x in enumerate(part):
                    nu[i, :counts[i]] = x.grid[x.k:x.k + counts[i]]
                tasks.append(LaneTask(
                    params=tuple(x.params for x in part),
                    rows=np.array([self.rows(x.params) for x in part]),
                    y=np.array([x.y for x in part]),
                    t=np.array([x.t for x in part]),
                    nu_prev=np.array([x.grid[x.k - 1] if x.k > 0 else np.nan for x in part]),
                    nu=nu, counts=counts, seed_index=part[0].seed_index, settings=self.s, threads=threads))
                members.append(part)
        return tasks, members

    def _chunk_size(self, active: list[_Lane]) -> int:
        if self.chunk is not None:
            return int(self.chunk)
        slots = max(1, self.workers * self.executor.threads_per_task)
        per_slot = math.ceil(len(active) / slots)
        target = ROUND_SECONDS * _LANE_STEPS_PER_S / (per_slot * self.s.n_steps)
        return max(1, int(target))

    def run(self, owned: dict[int, tuple[_Lane, object]]) -> dict[int, _Lane]:
        """Compute every owned lane (``index: (lane, future or None)``); return ``index: lane``."""
        done: dict[int, _Lane] = {}
        pending = dict(owned)
        try:
            while True:
                active = [lane for lane, _ in pending.values() if not lane.complete]
                finished = [i for i, (lane, _) in pending.items() if lane.complete]
                self._store(pending, finished, active)
                for i in finished:
                    done[i] = pending.pop(i)[0]
                if not active:
                    return done
                if self.cancel is not None and self.cancel.cancelled:
                    raise Cancelled(f"sweep cancelled with {len(active)} lane(s) unfinished; finished frequencies "
                                    "are kept in the cache" if self.store else "sweep cancelled")
                m = self._chunk_size(active)
                tasks, members = self._tasks(active, m)
                chunks = run_round(self.executor, advance_lanes, [(t,) for t in tasks], self.timeout)
                for chunk, part, task in zip(chunks, members, tasks):
                    for row, lane in enumerate(part):
                        before = lane.k
                        _apply(lane, chunk, row, int(task.counts[row]), self.s)
                        self.counter.add(lane.k - before)
                lead = active[0]
                self.meter.step(self.counter.done, self.counter.total,
                                f"nu_x = {lead.grid[min(lead.k, len(lead.grid)) - 1]:.4g} ({len(active)} lanes)")
        except BaseException as exc:
            if self.store is not None:
                for lane, future in pending.values():
                    if future is not None:
                        self.store.fail(lane.key, future, exc)
            raise

    def _store(self, pending, finished, active) -> None:
        if self.store is None:
            return
        try:
            self._write(pending, finished, active)
        except Exception as exc:  # noqa: BLE001 - a full disk or broken cache must not lose the computed results
            if not self._warned:
                warnings.warn(f"could not store sweep results in {self.store}: {type(exc).__name__}: {exc}; "
                              "continuing without storing", RuntimeWarning, stacklevel=2)
                self._warned = True
        for i in finished:
            lane, future = pending[i]
            if future is not None:
                self.store.finish(lane.key, future, lane.payload())

    def _write(self, pending, finished, active) -> None:
        items, deletes = {}, []
        for i in finished:
            lane = pending[i][0]
            items[lane.key] = lane.payload()
            deletes.append(_partial_key(lane.key))
        for lane in active:
            if lane.k > 0:
                items[_partial_key(lane.key)] = lane.payload()
        if items:
            self.store.put_many(items, delete=tuple(deletes))
        self.store.renew([lane.key for lane in active])


class _Counter:
    def __init__(self, total: int) -> None:
        self.total, self.done = total, 0

    def add(self, n: int) -> None:
        self.done += n


def _result(lane: _Lane, s: SweepSettings, planar_rtol: float) -> SweepResult:
    names = lane.dof_names
    ok = lane.status == 0
    amplitude = {name: read_only(lane.amp[:, i]) for i, name in enumerate(names)}
    amplitude["eta"] = read_only(lane.amp[:, len(names)])

    def radius(name):
        return read_only(lane.rad[:, names.index(name)] if name in names else np.full(len(lane.grid), np.nan))

    if "q2" in names and "q1" in names:
        q1, q2 = lane.amp[:, names.index("q1")], lane.amp[:, names.index("q2")]
        with np.errstate(invalid="ignore"):
            nonplanar = (q2 > s.seed) & (q2 > planar_rtol * q1)
    else:
        nonplanar = np.zeros(len(lane.grid), dtype=bool)
    messages = tuple("" if code == 0 else _stop_message(lane, k, s) for k, code in enumerate(lane.status))
    return SweepResult(
        params=lane.params, direction=lane.direction, nu_x=read_only(lane.grid), amplitude=amplitude,
        r2=radius("q2"), r5=radius("q5"), planar=read_only(ok & ~nonplanar), status=read_only(lane.status),
        messages=messages, t_per=s.t_per, dt=s.dt, seed=s.seed, tail_fraction=s.tail_fraction,
        final_state=read_only(lane.y), t_final=float(lane.t))


def _load(store: Cache, lane: _Lane, final: bool) -> bool:
    entry = store.get(lane.key if final else _partial_key(lane.key))
    if entry is None:
        return False
    if lane.load(*entry, final=final):
        return True
    store.delete(lane.key if final else _partial_key(lane.key))  # stored but not this lane's shape: stale
    return False


def sweep_many(
    params_list: Sequence[SystemParams],
    nu_grid,
    direction: str = "both",
    t_per: float = 2500.0,
    dt: float = 0.5,
    seed: float = 1e-4,
    tail_fraction: float = 0.1,
    planar_rtol: float = 0.01,
    on_stop: str = "end",
    phase: str = "continuous",
    amplitude_bound: float = AMPLITUDE_BOUND,
    progress=None,
    cancel: CancelToken | None = None,
    cache: Cache | bool | None = None,
    cache_dir=None,
    executor=None,
    scheduler: str | None = None,
    chunk: int | None = None,
    timeout: float | None = None,
) -> list[SweepResults]:
    """Return one :class:`SweepResults` per parameter set: independent sweeps run as batched lanes.

    ``nu_grid``: strictly increasing frequencies (``'down'`` runs them in reverse); ``direction``
    ``'up'``, ``'down'`` or ``'both'``; ``t_per`` time per frequency, ``dt`` RK4 step, ``seed`` the
    nonplanar re-seed, ``tail_fraction`` the tail of each ``t_per`` for the statistics, ``planar_rtol``
    the planar criterion, ``on_stop`` ``'end'``/``'restart'``, ``phase`` ``'continuous'``/``'time'``
    (module docstring). ``progress``: callable ``(done, total, message)`` or a
    :class:`~slosh_core.jobs.Progress` (counting frequency points over all lanes); ``cancel``: a
    :class:`~slosh_core.jobs.CancelToken`, checked between chunks (then :class:`~slosh_core.jobs.Cancelled`).
    ``cache``: None (the persistent cache at ``cache_dir`` / ``$SLOSH_CACHE_DIR`` / ``~/.cache/slosh/results``),
    a :class:`~slosh_core.cache.Cache`, or False (no cache). ``executor``: ``'threads'`` (default: this
    process, lanes over 2 threads), ``'processes'`` (local pool) or an executor object;
    ``scheduler='tcp://HOST:PORT'``: a Dask cluster. ``chunk``: frequencies per round (None: about
    :data:`ROUND_SECONDS` of work); ``timeout``: seconds to wait for
    one round before :class:`~slosh_core.jobs.WorkerError`.
    """
    params_list = list(params_list)
    if not params_list or not all(isinstance(p, SystemParams) for p in params_list):
        raise ValueError("params_list must be a nonempty sequence of SystemParams")
    s = SweepSettings(_num("t_per", t_per), _num("dt", dt), _num("seed", seed), _num("tail_fraction", tail_fraction),
                      _num("amplitude_bound", amplitude_bound), on_stop, phase)
    if not (isinstance(planar_rtol, (int, float)) and planar_rtol > 0):
        raise ValueError(f"planar_rtol = {planar_rtol!r} is not allowed: it must be > 0")
    if chunk is not None and not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk = {chunk!r} is not allowed: it must be a positive integer or None")
    grid = _check_grid(nu_grid)
    dirs = _directions(direction)
    store = resolve_cache(cache, cache_dir)
    lanes: list[_Lane] = []
    names: dict[SystemParams, tuple] = {}
    for p in params_list:
        if p not in names:
            names[p] = build_model(p).dof_names
        dof = names[p]
        for d in dirs:
            g = grid if d == "up" else grid[::-1]
            lane = _Lane(len(lanes), p, d, g, _lane_key(p, g, d, s), dof, dof.index("q2") if "q2" in dof else -1)
            lane.reset()
            lanes.append(lane)
    counter = _Counter(len(lanes) * len(grid))
    meter = as_progress(progress)
    meter.init(counter.total, f"{len(lanes)} sweep lane(s) x {len(grid)} frequencies")
    try:
        finished = _run_lanes(lanes, s, store, executor, scheduler, meter, cancel, chunk, timeout, counter)
    finally:
        meter.close()
    out = []
    for p_index, p in enumerate(params_list):
        by = {lane.direction: _result(finished[lane.index], s, planar_rtol)
              for lane in lanes[p_index * len(dirs):(p_index + 1) * len(dirs)]}
        out.append(SweepResults(p, by))
    return out


def _run_lanes(lanes, s, store, executor, scheduler, meter, cancel, chunk, timeout, counter) -> dict[int, _Lane]:
    finished: dict[int, _Lane] = {}
    todo = {lane.index: lane for lane in lanes}
    runner = None
    while todo:
        if cancel is not None and cancel.cancelled:
            raise Cancelled("sweep cancelled before it finished; finished pieces are kept in the cache"
                            if store else "sweep cancelled")
        owned, in_thread, elsewhere = {}, {}, []
        try:
            for i, lane in list(todo.items()):
                if store is None:
                    owned[i] = (lane, None)
                    continue
                if _load(store, lane, final=True):
                    finished[i] = todo.pop(i)
                    counter.add(len(lane.grid))
                    continue
                role, future = store.claim(lane.key)
                if role == "owner":
                    owned[i] = (lane, future)
                    if _load(store, lane, final=True):  # finished by someone between the look and the claim
                        del owned[i]
                        store.finish(lane.key, future, None)
                        finished[i] = todo.pop(i)
                        counter.add(len(lane.grid))
                        continue
                    _load(store, lane, final=False)  # resume from the last stored chunk, if any
                    counter.add(lane.k)
                elif role == "thread":
                    in_thread[i] = future
                else:
                    elsewhere.append(i)
            meter.step(counter.done, counter.total, "from the cache" if not owned else "")
            if owned:
                if runner is None:
                    runner = _Runner(s, store, get_executor(executor, scheduler), meter, cancel, chunk, timeout,
                                     counter)
                for i in runner.run(owned):
                    finished[i] = todo.pop(i)
        except BaseException as exc:
            # never leave a claim behind: waiters would wait on it forever
            for lane, future in owned.values():
                if future is not None and not future.done():
                    store.fail(lane.key, future, exc)
            raise
        for i, future in in_thread.items():
            payload = _wait(future, cancel)
            lane = todo[i]
            if (payload is not None and lane.load(*payload, final=True)) or _load(store, lane, final=True):
                finished[i] = todo.pop(i)
                counter.add(len(lane.grid))
        if elsewhere and not owned and not in_thread:
            meter.step(counter.done, counter.total, "waiting for another process computing the same sweep")
            if cancel is not None:
                cancel.wait(0.1)
            else:
                import time

                time.sleep(0.1)
    return finished


def _wait(future, cancel):
    """Wait for another thread's computation; return its payload, or None if it failed (compute it here)."""
    from concurrent.futures import TimeoutError as FutureTimeout

    while True:
        if cancel is not None and cancel.cancelled:
            raise Cancelled("sweep cancelled while waiting for another thread computing the same sweep")
        try:
            return future.result(timeout=0.1)
        except FutureTimeout:
            continue
        except BaseException:  # noqa: BLE001 - the other computation failed; this caller takes it over
            return None


def sweep(
    params: SystemParams,
    nu_grid,
    direction: str = "both",
    t_per: float = 2500.0,
    dt: float = 0.5,
    seed: float = 1e-4,
    tail_fraction: float = 0.1,
    progress=None,
    cancel: CancelToken | None = None,
    cache: Cache | bool | None = None,
    **options,
) -> SweepResults:
    """Return the :class:`SweepResults` (``'up'`` and/or ``'down'``) of the experiment-simulating sweep of
    ``params`` over ``nu_grid``; the module docstring defines the algorithm, the re-seed, the planar
    criterion and stop handling. ``options`` are those of :func:`sweep_many` (``planar_rtol``,
    ``on_stop``, ``phase``, ``cache_dir``, ``executor``, ``scheduler``, ``chunk``, ``timeout``, ``amplitude_bound``)."""
    return sweep_many([params], nu_grid, direction, t_per=t_per, dt=dt, seed=seed, tail_fraction=tail_fraction,
                      progress=progress, cancel=cancel, cache=cache, **options)[0]


def fig11_params() -> list[SystemParams]:
    """Return the paper's Fig. 11 set: System B, baffle off/on × ``zeta_x`` 0.098 / 0.15."""
    from .params import preset

    return [preset("B", baffle=b, zeta_x=z, zeta_y=z) for b in (False, True) for z in (0.098, 0.15)]


FIG11_GRID = frequency_grid(0.50, 1.30, 0.01)
"""The Fig. 11 frequency grid: ν_x = 0.50 … 1.30, step 0.01 (81 points); t_per 2500, dt 0.5, up and down."""

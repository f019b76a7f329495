"""Running sweeps: :func:`sweep` and :func:`sweep_many`, lanes scheduled over executors, stored as they go.

Every (parameter set, direction) is one lane of the batched engine (:func:`~slosh_core.sweeps.algorithm.
advance_lanes`); lanes of one kernel structure are split over the executor's workers
(:mod:`slosh_core.jobs`) and advanced round by round, a chunk of frequencies per round. Between rounds the
runner stores what finished (:mod:`~slosh_core.sweeps.lanes`), reports progress and checks the cancel
token (:mod:`slosh_core.progress`). Requests for a lane that another thread or process is computing wait
for it (the cache's claims) instead of computing it twice; the progress message names what they wait
for, and a wait longer than :data:`WAIT_REPORT_S` logs it once (logger ``slosh_core.sweeps.runner``).
"""

from __future__ import annotations

import logging
import math
import time
import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import TimeoutError as FutureTimeout

import numpy as np

from ..cache import Cache, resolve_cache
from ..engine import LANE_STEPS_PER_S, MAX_LANE_STEPS, check_budget, check_step, coefficient_matrix
from ..equations import build_model
from ..jobs import check_scheduler_address, get_executor, run_round, split
from ..kernels import structure_key
from ..params import SystemParams
from ..progress import CancelToken, as_progress, check_cancel
from .algorithm import LaneTask, SweepSettings, advance_lanes, check_grid
from .lanes import Lane, lane_key, load_stored, partial_key
from .results import SweepResults

ROUND_SECONDS = 0.25
"""Target wall time of one round of tasks (chunk of frequencies): the cadence of progress, cancel
checks and partial cache writes."""
WAIT_REPORT_S = 1.0
"""Seconds of waiting for another thread's or process's computation after which the wait is logged."""
log = logging.getLogger(__name__)


def _cost(lane: Lane) -> float:
    return 1.3 if lane.params.baffle else 1.0  # measured: the Miles envelope (three square roots per RHS)


def _deal(lanes: Sequence[Lane], parts: int) -> list[list[Lane]]:
    """Deal lanes (costly first) round-robin into ``parts`` groups of near-equal work."""
    ordered = sorted(lanes, key=_cost, reverse=True)
    parts = max(1, min(parts, len(ordered)))
    return [ordered[i::parts] for i in range(parts)]


class _Counter:
    def __init__(self, total: int) -> None:
        self.total, self.done = total, 0

    def add(self, n: int) -> None:
        self.done += n


class _Runner:
    """Advance owned lanes round by round on an executor, storing each finished piece."""

    def __init__(self, s: SweepSettings, store: Cache | None, executor, meter, cancel, chunk, timeout, counter,
                 on_round: Callable[[], None] | None = None):
        self.s, self.store, self.executor, self.meter, self.cancel = s, store, executor, meter, cancel
        self.chunk, self.timeout, self.counter, self.on_round = chunk, timeout, counter, on_round
        self.workers = executor.workers  # a Dask executor asks its scheduler: once per job
        self._warned = False
        self._rows: dict[SystemParams, np.ndarray] = {}

    def rows(self, p: SystemParams) -> np.ndarray:
        if p not in self._rows:
            self._rows[p] = coefficient_matrix([p])[0]
        return self._rows[p]

    def _tasks(self, active: list[Lane], m: int) -> tuple[list[LaneTask], list[list[Lane]]]:
        groups: dict[tuple, list[Lane]] = {}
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

    def _chunk_size(self, active: list[Lane]) -> int:
        if self.chunk is not None:
            return int(self.chunk)
        slots = max(1, self.workers * self.executor.threads_per_task)
        per_slot = math.ceil(len(active) / slots)
        target = ROUND_SECONDS * LANE_STEPS_PER_S / (per_slot * self.s.n_steps)
        return max(1, int(target))

    def run(self, owned: dict[int, tuple[Lane, object]]) -> dict[int, Lane]:
        """Compute every owned lane (``index: (lane, future or None)``); return ``index: lane``."""
        done: dict[int, Lane] = {}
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
                check_cancel(self.cancel, f"sweep cancelled with {len(active)} lane(s) unfinished; finished "
                             "frequencies are kept in the cache" if self.store else "sweep cancelled")
                m = self._chunk_size(active)
                tasks, members = self._tasks(active, m)
                chunks = run_round(self.executor, advance_lanes, [(t,) for t in tasks], self.timeout)
                for chunk, part, task in zip(chunks, members, tasks):
                    for row, lane in enumerate(part):
                        before = lane.k
                        lane.apply(chunk, row, int(task.counts[row]), self.s)
                        self.counter.add(lane.k - before)
                lead = active[0]
                self.meter.step(self.counter.done, self.counter.total,
                                f"nu_x = {lead.grid[min(lead.k, len(lead.grid)) - 1]:.4g} ({len(active)} lanes)")
                if self.on_round is not None:
                    self.on_round()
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
            deletes.append(partial_key(lane.key))
        for lane in active:
            if lane.k > 0:
                items[partial_key(lane.key)] = lane.payload()
        if items:
            self.store.put_many(items, delete=tuple(deletes))
        self.store.renew([lane.key for lane in active])


def _make_lanes(params_list: list[SystemParams], grid: np.ndarray, s: SweepSettings) -> list[Lane]:
    """Return the lanes of every parameter set and direction, in that order, each reset to rest."""
    lanes: list[Lane] = []
    names: dict[SystemParams, tuple] = {}
    for p in params_list:
        if p not in names:
            names[p] = build_model(p).dof_names
        dof = names[p]
        for d in s.directions:
            g = grid if d == "up" else grid[::-1]
            lane = Lane(len(lanes), p, d, g, lane_key(p, g, d, s), dof, dof.index("q2") if "q2" in dof else -1)
            lane.reset()
            lanes.append(lane)
    return lanes


def sweep_many(
    params_list: Sequence[SystemParams],
    nu_grid,
    settings: SweepSettings | None = None,
    *,
    progress=None,
    cancel: CancelToken | None = None,
    cache: Cache | bool | None = None,
    cache_dir=None,
    executor=None,
    scheduler: str | None = None,
    chunk: int | None = None,
    timeout: float | None = None,
    partial: Callable[[list[SweepResults]], None] | None = None,
    max_lane_steps: float = MAX_LANE_STEPS,
) -> list[SweepResults]:
    """Return one :class:`~slosh_core.sweeps.results.SweepResults` per parameter set: independent sweeps run
    as batched lanes.

    ``nu_grid``: strictly increasing frequencies (``'down'`` runs them in reverse); ``settings``: a
    :class:`~slosh_core.sweeps.algorithm.SweepSettings` (None: the defaults, up and down, ``t_per`` 2500,
    ``dt`` 0.5). ``progress``: callable ``(done, total, message)`` or a :class:`~slosh_core.progress.Progress`
    (counting frequency points over all lanes); ``cancel``: a :class:`~slosh_core.progress.CancelToken`,
    checked between chunks (then :class:`~slosh_core.progress.Cancelled`).
    ``cache``: None (the persistent cache at ``cache_dir`` / ``$SLOSH_CACHE_DIR`` / ``~/.cache/slosh/results``),
    a :class:`~slosh_core.cache.Cache`, or False (no cache). ``executor``: ``'threads'`` (default: this
    process, lanes over 2 threads), ``'processes'`` (local pool) or an executor object;
    ``scheduler='tcp://HOST:PORT'``: a Dask cluster. ``chunk``: frequencies per round (None: about
    :data:`ROUND_SECONDS` of work); ``timeout``: seconds to wait for one round before
    :class:`~slosh_core.jobs.WorkerError`. ``partial``: called after every round computed here with the
    results so far (the same list as the return value; frequencies not reached yet are NaN with status -1;
    arrays of their own), from the computing thread.

    Before any work (``ValueError``): ``settings.dt`` must be a stable RK4 step for every parameter set
    (:func:`~slosh_core.engine.check_step`), and the request must fit the work budget ``max_lane_steps``
    (lanes × frequencies × steps per frequency, cached lanes included; a server passes its own setting).
    """
    params_list = list(params_list)
    if not params_list or not all(isinstance(p, SystemParams) for p in params_list):
        raise ValueError("params_list must be a nonempty sequence of SystemParams")
    s = SweepSettings() if settings is None else settings
    if not isinstance(s, SweepSettings):
        raise ValueError(f"settings = {settings!r} is not allowed: give a SweepSettings (or None for the defaults)")
    if partial is not None and not callable(partial):
        raise ValueError(f"partial = {partial!r} is not allowed: give a callable or None")
    if chunk is not None and not (isinstance(chunk, int) and chunk >= 1):
        raise ValueError(f"chunk = {chunk!r} is not allowed: it must be a positive integer or None")
    grid = check_grid(nu_grid)
    if scheduler:
        check_scheduler_address(scheduler)
    for p in dict.fromkeys(params_list):
        check_step(p, s.dt)
    n_lanes = len(params_list) * len(s.directions)
    check_budget(n_lanes * len(grid) * s.n_steps, max_lane_steps,
                 f"this sweep ({n_lanes} lane(s) × {len(grid)} frequencies × {s.n_steps} steps of dt = {s.dt:g})")
    store = resolve_cache(cache, cache_dir)
    lanes = _make_lanes(params_list, grid, s)
    counter = _Counter(len(lanes) * len(grid))
    meter = as_progress(progress)
    meter.init(counter.total, f"{len(lanes)} sweep lane(s) x {len(grid)} frequencies")
    try:
        report = None if partial is None else lambda: partial(_results(params_list, lanes, s, copy=True))
        _run_lanes(lanes, s, store, executor, scheduler, meter, cancel, chunk, timeout, counter, report)
    finally:
        meter.close()
    return _results(params_list, lanes, s)


def _results(params_list: list[SystemParams], lanes: list[Lane], s: SweepSettings, copy: bool = False):
    """Return one :class:`SweepResults` per parameter set from its lanes (in :func:`_make_lanes`'s order)."""
    per = len(s.directions)
    return [SweepResults(p, {lane.direction: lane.result(s, copy) for lane in lanes[i * per:(i + 1) * per]})
            for i, p in enumerate(params_list)]


def sweep(params: SystemParams, nu_grid, settings: SweepSettings | None = None, **options) -> SweepResults:
    """Return the :class:`~slosh_core.sweeps.results.SweepResults` (``'up'`` and/or ``'down'``) of the
    experiment-simulating sweep of ``params`` over ``nu_grid`` with ``settings``;
    :mod:`~slosh_core.sweeps.algorithm` defines the algorithm, the re-seed, the planar criterion and stop
    handling. ``options`` are the keyword-only arguments of :func:`sweep_many` (``progress``, ``cancel``,
    ``cache``, ``cache_dir``, ``executor``, ``scheduler``, ``chunk``, ``timeout``, ``max_lane_steps``)."""
    return sweep_many([params], nu_grid, settings, **options)[0]


def _run_lanes(lanes, s, store, executor, scheduler, meter, cancel, chunk, timeout, counter,
               on_round=None) -> dict[int, Lane]:
    """Return ``index: lane`` of every lane complete: loaded from ``store``, computed here, or waited for
    (another thread or process computing it)."""
    finished: dict[int, Lane] = {}
    todo = {lane.index: lane for lane in lanes}
    runner = None
    waiting = _WaitReport()
    while todo:
        check_cancel(cancel, "sweep cancelled before it finished; finished pieces are kept in the cache"
                     if store else "sweep cancelled")
        owned, in_thread, elsewhere = {}, {}, []
        try:
            for i, lane in list(todo.items()):
                if store is None:
                    owned[i] = (lane, None)
                    continue
                if load_stored(store, lane, final=True):
                    finished[i] = todo.pop(i)
                    counter.add(len(lane.grid))
                    continue
                role, future = store.claim(lane.key)
                if role == "owner":
                    owned[i] = (lane, future)
                    if load_stored(store, lane, final=True):  # finished by someone between the look and the claim
                        del owned[i]
                        store.finish(lane.key, future, None)
                        finished[i] = todo.pop(i)
                        counter.add(len(lane.grid))
                        continue
                    load_stored(store, lane, final=False)  # resume from the last stored chunk, if any
                    counter.add(lane.k)
                elif role == "thread":
                    in_thread[i] = future
                else:
                    elsewhere.append(i)
            meter.step(counter.done, counter.total, "from the cache" if not owned else "")
            if owned:
                if runner is None:
                    runner = _Runner(s, store, get_executor(executor, scheduler), meter, cancel, chunk, timeout,
                                     counter, on_round)
                for i in runner.run(owned):
                    finished[i] = todo.pop(i)
        except BaseException as exc:
            # never leave a claim behind: waiters would wait on it forever
            for lane, future in owned.values():
                if future is not None and not future.done():
                    store.fail(lane.key, future, exc)
            raise
        for i, future in in_thread.items():
            payload = _wait(future, cancel, waiting)
            lane = todo[i]
            if (payload is not None and lane.load(*payload, final=True)) or load_stored(store, lane, final=True):
                finished[i] = todo.pop(i)
                counter.add(len(lane.grid))
        if elsewhere and not owned and not in_thread:
            message = _waiting_for(store, todo[elsewhere[0]].key)
            meter.step(counter.done, counter.total, message)
            waiting.tick(message)
            if cancel is not None:
                cancel.wait(0.1)
            else:
                time.sleep(0.1)
    return finished


class _WaitReport:
    """Log once per call what a sweep waits for, when its waiting adds up to more than :data:`WAIT_REPORT_S`."""

    def __init__(self) -> None:
        self.since: float | None = None
        self.told = False

    def tick(self, message: str) -> None:
        now = time.monotonic()
        self.since = now if self.since is None else self.since
        if not self.told and now - self.since > WAIT_REPORT_S:
            log.warning("sweep %s (for %.1f s so far)", message, now - self.since)
            self.told = True


def _waiting_for(store: Cache, key: str) -> str:
    """Return the progress message of a wait for the lease holder of ``key``."""
    held = store.holder(key)
    if held is None:
        return "waiting for another process computing the same sweep"
    owner, left = held
    return (f"waiting for process {owner} computing the same sweep (its lease runs out in {left:.0f} s "
            "unless it renews it)")


def _wait(future, cancel, waiting: _WaitReport):
    """Wait for another thread's computation; return its payload, or None if it failed (compute it here)."""
    while True:
        check_cancel(cancel, "sweep cancelled while waiting for another thread computing the same sweep")
        try:
            return future.result(timeout=0.1)
        except FutureTimeout:
            waiting.tick("waiting for another thread of this process computing the same sweep")
            continue
        except BaseException:  # noqa: BLE001 - the other computation failed; this caller takes it over
            return None

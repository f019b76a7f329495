"""Fair sharing of the analysis workers between the sessions of a server.

A :class:`FairPool` runs the long analyses (sweeps, stability analyses) of every session on ``workers`` threads.
Each session submits through its own :class:`SessionShare` (an ``Executor``). Work waits in one queue per
session; a free worker takes the first waiting job of the session that runs the fewest jobs (among equals, the
job that has waited longest), skipping sessions that already run ``per_session`` jobs. So one session that
queues many jobs cannot keep the others waiting: another session's job starts on the next free worker, and with
``per_session < workers`` a worker is always free for a second session. A lone session still uses
``per_session`` workers at once.

The worker threads lower their own CPU priority (``nice`` +10 on Linux, see :func:`lower_priority`), so the
quick recompute runs of the Simulation tab, which run in another pool at normal priority, keep their speed
while analyses use whatever CPU is left.

A queued job's place in line (1 = next to start) is :meth:`FairPool.position`; :meth:`SessionShare.watch`
calls back whenever it changes. No Panel import.
"""

from __future__ import annotations

import logging
import os
import threading
from collections import OrderedDict, deque
from collections.abc import Callable, Hashable
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from itertools import count

log = logging.getLogger(__name__)

ANALYSIS_NICE = 10
"""How much the analysis threads lower their priority (Linux ``nice`` increment; CFS weight 110 against 1024)."""


def lower_priority(increment: int = ANALYSIS_NICE) -> None:
    """Lower the calling thread's CPU priority by ``increment`` (Linux: a thread is a task with its own nice
    value); a no-op where the platform cannot."""
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, min(19, os.getpriority(os.PRIO_PROCESS, tid) + increment))
    except (AttributeError, OSError):  # not Linux, or not permitted
        log.debug("could not lower the analysis thread's priority", exc_info=True)


class _Job:
    __slots__ = ("owner", "seq", "future", "fn", "args", "kwargs", "watchers", "told")

    def __init__(self, owner, seq: int, future: Future, fn: Callable, args: tuple, kwargs: dict):
        self.owner, self.seq, self.future, self.fn, self.args, self.kwargs = owner, seq, future, fn, args, kwargs
        self.watchers: list[Callable[[int], None]] = []
        self.told = 0
        """The place in line the watchers were last told (0: not yet)."""


class FairPool:
    """``workers`` threads shared between owners, fewest running first, at most ``per_session`` running per
    owner; see the module docstring."""

    def __init__(self, workers: int, per_session: int, name: str = "slosh-fair", nice: int = ANALYSIS_NICE):
        if not (isinstance(workers, int) and workers >= 1):
            raise ValueError(f"workers = {workers!r} is not allowed: give an integer >= 1")
        if not (isinstance(per_session, int) and 1 <= per_session <= workers):
            raise ValueError(f"per_session = {per_session!r} is not allowed: give an integer in [1, workers = {workers}]")
        self.workers, self.per_session = workers, per_session
        self._threads = ThreadPoolExecutor(workers, thread_name_prefix=name,
                                           initializer=lower_priority if nice else None,
                                           initargs=(nice,) if nice else ())
        self._lock = threading.Lock()
        self._queues: OrderedDict[Hashable, deque[_Job]] = OrderedDict()
        self._running: dict[Hashable, int] = {}
        self._busy = 0
        self._owners = count()
        self._jobs = count()

    def share(self) -> SessionShare:
        """Return a new owner's executor (one per session)."""
        return SessionShare(self, next(self._owners))

    def submit(self, owner: Hashable, fn: Callable, /, *args, **kwargs) -> Future:
        """Queue ``fn(*args, **kwargs)`` for ``owner``; return its future (cancellable while it waits)."""
        job = _Job(owner, next(self._jobs), Future(), fn, args, kwargs)
        with self._lock:
            self._queues.setdefault(owner, deque()).append(job)
        job.future.add_done_callback(lambda _f: self._forget(job))
        self._dispatch()
        return job.future

    def position(self, future: Future) -> int | None:
        """Return the place in line of the queued ``future`` (1: the next to start), None if it is not queued."""
        with self._lock:
            order = self._order()
        return next((i for i, job in enumerate(order, 1) if job.future is future), None)

    def watch(self, future: Future, callback: Callable[[int], None]) -> None:
        """Call ``callback(position)`` now and whenever the queued ``future``'s place in line changes (from the
        thread that changed the queue)."""
        with self._lock:
            job = next((j for q in self._queues.values() for j in q if j.future is future), None)
            if job is not None:
                job.watchers.append(callback)
                job.told = 0  # the new watcher is told at once
        self._notify()

    def queued(self) -> int:
        """Return how many jobs wait."""
        with self._lock:
            return sum(len(q) for q in self._queues.values())

    def shutdown(self, wait: bool = True) -> None:
        """Stop the threads (queued jobs are cancelled)."""
        with self._lock:
            jobs = [j for q in self._queues.values() for j in q]
            self._queues.clear()
        for job in jobs:
            job.future.cancel()
        self._threads.shutdown(wait=wait)

    # internals ------------------------------------------------------------------------------------------
    def _pick(self, running: dict, heads: dict, limit: int | None) -> Hashable | None:
        """The owner whose head job starts next: fewest running jobs first, then the longest waiting head job;
        owners at ``limit`` running are skipped (lock held)."""
        best, best_rank = None, None
        for owner, queue in self._queues.items():
            at = heads.get(owner, 0)
            if at < len(queue) and (limit is None or running.get(owner, 0) < limit):
                rank = (running.get(owner, 0), queue[at].seq)
                if best_rank is None or rank < best_rank:
                    best, best_rank = owner, rank
        return best

    def _order(self) -> list[_Job]:
        """The queued jobs in the order they would start if workers freed one at a time and nothing finished
        (lock held)."""
        running, heads, out = dict(self._running), {}, []
        while (owner := self._pick(running, heads, None)) is not None:
            out.append(self._queues[owner][heads.get(owner, 0)])
            heads[owner] = heads.get(owner, 0) + 1
            running[owner] = running.get(owner, 0) + 1
        return out

    def _next(self) -> _Job | None:
        """Take the job that starts next, if its owner is below ``per_session`` (lock held)."""
        owner = self._pick(self._running, {}, self.per_session)
        if owner is None:
            return None
        job = self._queues[owner].popleft()
        if not self._queues[owner]:
            del self._queues[owner]
        return job

    def _dispatch(self) -> None:
        while True:
            with self._lock:
                if self._busy >= self.workers:
                    break
                job = self._next()
                if job is None:
                    break
                if not job.future.set_running_or_notify_cancel():
                    continue  # cancelled while it waited
                self._busy += 1
                self._running[job.owner] = self._running.get(job.owner, 0) + 1
            self._threads.submit(self._run, job)
        self._notify()

    def _run(self, job: _Job) -> None:
        try:
            result = job.fn(*job.args, **job.kwargs)
        except BaseException as exc:  # noqa: BLE001 - handed to the future, like ThreadPoolExecutor does
            job.future.set_exception(exc)
        else:
            job.future.set_result(result)
        finally:
            with self._lock:
                self._busy -= 1
                self._running[job.owner] -= 1
                if not self._running[job.owner]:
                    del self._running[job.owner]
            self._dispatch()

    def _forget(self, job: _Job) -> None:
        """A queued job was cancelled: take it out of its queue."""
        with self._lock:
            queue = self._queues.get(job.owner)
            if queue is not None and job in queue:
                queue.remove(job)
                if not queue:
                    del self._queues[job.owner]
        self._notify()

    def _notify(self) -> None:
        with self._lock:
            calls = []
            for i, job in enumerate(self._order(), 1):
                if job.watchers and job.told != i:
                    job.told = i
                    calls += [(cb, i) for cb in job.watchers]
        for callback, position in calls:
            try:
                callback(position)
            except Exception:  # a watcher's failure must not stop the pool
                log.exception("a queue watcher failed")


class SessionShare(Executor):
    """One owner's view of a :class:`FairPool`: an ``Executor`` whose jobs wait their turn with the others'."""

    def __init__(self, pool: FairPool, owner: Hashable):
        self.pool, self.owner = pool, owner

    def submit(self, fn, /, *args, **kwargs) -> Future:
        return self.pool.submit(self.owner, fn, *args, **kwargs)

    def watch(self, future: Future, callback: Callable[[int], None]) -> None:
        """See :meth:`FairPool.watch`."""
        self.pool.watch(future, callback)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """The pool is the server's: a session's share does not stop it."""

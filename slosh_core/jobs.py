"""Running long work: executors (in-process threads, a local process pool, a Dask cluster), progress, cancel.

The sweep engine (:mod:`slosh_core.sweeps`) cuts its work into *tasks* (a batch of lanes advanced over a
few frequencies) and hands them to an executor; between rounds of tasks it stores what finished, reports
progress and checks the cancel token. This module knows nothing about the physics.

Executors (all have ``workers``, ``threads_per_task``, ``submit(fn, *args) -> future`` and ``close()``):

- :class:`ThreadExecutor` (``'threads'``, the default): runs each task in the calling process; the
  compiled kernels release the GIL, so a batch of lanes is split over the engine's 2 threads — the
  probe's best layout (one process, 2 chunks of lanes: 2.895 s, the same as 2 processes × 20 lanes:
  2.910 s) with no start-up, no pickling and no extra 120 MB of LLVM per worker.
- :class:`ProcessExecutor` (``'processes'``): a local pool of worker processes (``spawn``, so no
  inherited threads or locks; the workers load the compiled kernels from numba's on-disk cache, ~1 s
  each on first use, then the pool is reused). Use it to isolate the caller (a server) from the work:
  a crashing worker raises :class:`WorkerError` instead of taking the caller down, and the pool is
  rebuilt for the next call. Like every ``spawn`` pool it re-imports the caller's ``__main__``: a script
  must guard its entry point with ``if __name__ == "__main__":``.
- :class:`DaskExecutor` (``scheduler='tcp://HOST:PORT'``): a ``dask.distributed`` cluster.

Tasks are batches of lanes: a round gives each worker (or each engine thread) one batch, never one
task per lane (probe: 2 tasks × 20 lanes run 1.9× faster than 40 one-lane tasks on 2 cores).

Progress and cancellation follow the one protocol of :mod:`slosh_core.progress` (re-exported here).
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from .errors import ModelError
from .progress import (  # noqa: F401  (re-exported: the names jobs has always offered)
    CallbackProgress,
    Cancelled,
    CancelToken,
    NullProgress,
    Progress,
    TqdmProgress,
    as_progress,
)

EXECUTORS = ("processes", "threads")
DEFAULT_EXECUTOR = "threads"


class WorkerError(RuntimeError):
    """A task failed in a worker (a Python error there, or the worker process died)."""


# --------------------------------------------------------------------------------------------- executors


class ThreadExecutor:
    """Run tasks in this process, one after the other; each task splits its lanes over ``threads`` threads."""

    name = "threads"

    def __init__(self, threads: int = 2) -> None:
        self.workers = 1
        self.threads_per_task = max(1, int(threads))

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future like the other executors
            future.set_exception(exc)
        return future

    def close(self) -> None:
        pass


def _worker_init() -> None:
    # a worker must not oversubscribe the cores the pool already uses
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")


class ProcessExecutor:
    """A pool of ``workers`` local processes (``spawn``: no inherited threads or locks).

    The pool is started lazily and reused; if a worker dies, the failed round raises :class:`WorkerError`
    and the next submission starts a fresh pool.
    """

    name = "processes"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, int(workers or min(2, os.cpu_count() or 1)))
        self.threads_per_task = 1
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()

    def _get_pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is None:
                ctx = multiprocessing.get_context("spawn")
                self._pool = ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_worker_init)
            return self._pool

    def submit(self, fn, *args):
        try:
            return self._get_pool().submit(fn, *args)
        except BrokenProcessPool:
            self.reset()
            return self._get_pool().submit(fn, *args)

    def warm(self, fn=None, *args) -> None:
        """Start every worker now (optionally running ``fn(*args)`` in each), so the first job pays no start-up."""
        pool = self._get_pool()
        futures = [pool.submit(fn or os.getpid, *args) for _ in range(self.workers)]
        for f in futures:
            f.result()

    def reset(self) -> None:
        """Drop the pool (after a worker died); the next submission starts a new one."""
        with self._lock:
            if self._pool is not None:
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None

    def close(self) -> None:
        self.reset()


class DaskExecutor:
    """Tasks on a ``dask.distributed`` cluster at ``address`` (``'tcp://HOST:PORT'``), or through ``client``."""

    name = "dask"

    def __init__(self, address: str | None = None, client=None, connect_timeout: float = 10.0) -> None:
        from distributed import Client

        if client is None and not address:
            raise ValueError("scheduler = '' is not allowed: give a Dask scheduler address such as tcp://HOST:PORT")
        self.address = address
        try:
            self.client = client or Client(address, set_as_default=False, timeout=f"{connect_timeout}s")
        except OSError as exc:
            raise WorkerError(f"cannot reach the Dask scheduler at {address}: {exc}") from exc
        self._own = client is None
        self.threads_per_task = 1

    @property
    def workers(self) -> int:
        n = sum(w.get("nthreads", 1) for w in self.client.scheduler_info().get("workers", {}).values())
        return max(1, n)

    def submit(self, fn, *args):
        # pure=False: every round is new work even if the arguments repeat
        return self.client.submit(fn, *args, pure=False)

    def close(self) -> None:
        if self._own:
            self.client.close()


_SHARED: dict[str, object] = {}
_SHARED_LOCK = threading.Lock()


SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "inproc", "ucx")
"""The address schemes of ``dask.distributed``'s comms."""


def check_scheduler_address(scheduler) -> None:
    """Raise ``ValueError`` unless ``scheduler`` looks like a Dask address ``SCHEME://HOST:PORT`` (port 1–65535)."""
    from urllib.parse import urlsplit

    problem = None
    if not isinstance(scheduler, str) or "://" not in scheduler:
        problem = "no SCHEME://"
    else:
        parts = urlsplit(scheduler)
        try:
            port = parts.port
        except ValueError:
            port = -1
        if parts.scheme not in SCHEDULER_SCHEMES:
            problem = f"the scheme must be one of {', '.join(SCHEDULER_SCHEMES)}"
        elif parts.scheme != "inproc" and (not parts.hostname or port is None or not 1 <= port <= 65535):
            problem = "it needs a host and a port from 1 to 65535"
    if problem:
        raise ValueError(f"scheduler = {scheduler!r} is not allowed: give an address such as tcp://HOST:8786 ({problem})")


def get_executor(executor=None, scheduler: str | None = None):
    """Return an executor: a Dask one when ``scheduler`` is given, else ``executor`` (a name of
    :data:`EXECUTORS`, an executor object, or None for :data:`DEFAULT_EXECUTOR`).

    Named executors are shared per process (one process pool, one Dask client per address).
    """
    if scheduler:
        check_scheduler_address(scheduler)
        key = "dask:" + scheduler
    elif executor is None or isinstance(executor, str):
        name = DEFAULT_EXECUTOR if executor is None else executor
        if name not in EXECUTORS:
            raise ValueError(f"executor = {executor!r} is not allowed: use one of {EXECUTORS} or an executor object")
        key = name
    elif all(hasattr(executor, a) for a in ("submit", "workers", "threads_per_task")):
        return executor
    else:
        raise TypeError(f"executor = {executor!r} is not an executor: it needs submit(), workers, threads_per_task")
    with _SHARED_LOCK:
        found = _SHARED.get(key)
        if found is None:
            if key.startswith("dask:"):
                found = DaskExecutor(scheduler)
            elif key == "threads":
                found = ThreadExecutor()
            else:
                found = ProcessExecutor()
            _SHARED[key] = found
        return found


def forget_executor(executor) -> None:
    """Close ``executor`` and drop it from the shared ones (e.g. after its Dask cluster went away)."""
    with _SHARED_LOCK:
        for key, value in list(_SHARED.items()):
            if value is executor:
                del _SHARED[key]
    executor.close()


@atexit.register
def close_shared_executors() -> None:
    """Close every shared executor (process pool, Dask clients); later calls create new ones."""
    with _SHARED_LOCK:
        values = list(_SHARED.values())
        _SHARED.clear()
    for value in values:
        try:
            value.close()
        except Exception:  # noqa: BLE001 - best effort (also runs at interpreter exit)
            pass


def _describe(executor) -> str:
    if isinstance(executor, DaskExecutor):
        return f"a Dask worker of {executor.address or 'the cluster'}"
    if isinstance(executor, ProcessExecutor):
        return "a local worker process"
    return "this process"


def run_round(executor, fn: Callable, tasks: Sequence[tuple], timeout: float | None = None) -> list:
    """Run ``fn(*args)`` for every ``args`` of ``tasks`` on ``executor``; return the results in order.

    A Python error in a task re-raises as :class:`WorkerError` (chained to the original, whose type and
    message it names) unless it is a ``ValueError`` of the caller's input or a :class:`~slosh_core.errors.ModelError` (a
    diverged response), which pass through; a dead
    worker (process pool broken, Dask ``KilledWorker``) raises :class:`WorkerError`; after ``timeout``
    seconds without a result, ``WorkerError`` too.
    """
    futures = [executor.submit(fn, *args) for args in tasks]
    out = []
    try:
        for f in futures:
            out.append(f.result(timeout=timeout))
    except BrokenProcessPool as exc:
        if isinstance(executor, ProcessExecutor):
            executor.reset()
        raise WorkerError(f"a worker process died while running {fn.__name__} (killed or crashed; "
                          "the pool is restarted for the next job)") from exc
    except (Cancelled, ValueError, ModelError):
        raise
    except Exception as exc:
        for f in futures:
            f.cancel()
        name = type(exc).__name__
        if name == "KilledWorker":
            raise WorkerError(f"a Dask worker died while running {fn.__name__}: {exc}") from exc
        if name in ("TimeoutError", "CancelledError") and timeout is not None:
            raise WorkerError(f"{fn.__name__} gave no result within {timeout:g} s on {_describe(executor)}") from exc
        raise WorkerError(f"{fn.__name__} failed in {_describe(executor)}: {name}: {exc}") from exc
    return out


def split(items: Sequence, parts: int) -> list[list]:
    """Split ``items`` into at most ``parts`` contiguous, nonempty lists of near-equal length."""
    n = len(items)
    parts = max(1, min(int(parts), n))
    bounds = [round(i * n / parts) for i in range(parts + 1)]
    return [list(items[bounds[i]:bounds[i + 1]]) for i in range(parts) if bounds[i + 1] > bounds[i]]

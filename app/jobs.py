"""Long background work for a session (sweeps, stability analyses): progress, cancel, latest wins.

A :class:`BackgroundJob` runs one request at a time in the *analysis pool* (:func:`analysis_executor`), a
pool of its own so that a long sweep never queues in front of the quick recompute runs of the Simulation
tab. The computation gets slosh_core's progress protocol, a :class:`LoopProgress` meter, and a
:class:`~slosh_core.CancelToken`; progress comes back to the event loop at most :data:`PROGRESS_HZ` times a
second, the outcome once, both through the session's dispatch (as in :mod:`app.runner`). A new
:meth:`BackgroundJob.submit` or :meth:`cancel` supersedes the running request: its token is cancelled and
whatever it still reports is dropped. Updates
sent from the pool may reach the loop out of order (Bokeh defers callbacks added while the document is
held until the hold ends), so a late "running" or progress update never undoes an outcome.

:class:`SharedResults` keeps finished results of the stability analyses for every session of the process
(slosh_core caches sweeps on disk, not these), and computes a request once when several sessions ask at
the same time.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from concurrent.futures import Executor, Future
from concurrent.futures import TimeoutError as FutureTimeout

import param

from slosh_core import Cancelled, CancelToken
from slosh_core.blas import limit_blas_threads
from slosh_core.jobs import WorkerError
from slosh_core.periodic import ConvergenceError
from slosh_core.progress import Progress

from .fair import FairPool, SessionShare
from .runner import Dispatch, LatestWins, describe_failure, loop_dispatcher

log = logging.getLogger(__name__)

ANALYSIS_WORKERS = 3
"""Threads of the analysis pool (``$SLOSH_ANALYSIS_WORKERS``): one more than a session may use, so that another
session's job always finds a free worker; they run at low priority (:mod:`app.fair`), so three threads on two
cores do not slow the Simulation tab."""

JOBS_PER_SESSION = 2
"""Analyses one session runs at once (``$SLOSH_JOBS_PER_SESSION``); its further jobs wait their turn."""

PROGRESS_HZ = 10.0
"""Most progress updates a job sends to its page per second."""

PREVIEW_HZ = 2.0
"""Most partial results a job sends to its page per second (each redraws the curves)."""

STATUSES = ("idle", "queued", "running", "done", "cancelled", "failed")

Work = Callable[[Progress, CancelToken], object]
"""A computation: ``work(progress, cancel) -> result``; ``progress`` is a :class:`slosh_core.progress.Progress`
meter (``init``/``step``/``close``, steps as often as it likes), ``cancel`` the request's token."""


_analysis_pool: FairPool | None = None
_analysis_lock = threading.Lock()


def server_setting(name: str, default: int) -> int:
    """Return the positive integer ``$name`` (``default`` if unset); a bad value is refused at start-up."""
    raw = os.environ.get(name, "").strip()
    if not raw:
        return default
    if not raw.isdigit() or int(raw) < 1:
        raise ValueError(f"{name} = {raw!r} is not allowed: give a positive integer")
    return int(raw)


def analysis_pool() -> FairPool:
    """Return the process-wide fair pool for long analyses (created on first use, sized by the server's
    settings :data:`ANALYSIS_WORKERS` and :data:`JOBS_PER_SESSION`)."""
    global _analysis_pool
    with _analysis_lock:
        if _analysis_pool is None:
            limit_blas_threads()  # see app.runner.named_pool
            workers = server_setting("SLOSH_ANALYSIS_WORKERS", ANALYSIS_WORKERS)
            per_session = min(workers, server_setting("SLOSH_JOBS_PER_SESSION", min(JOBS_PER_SESSION, workers)))
            _analysis_pool = FairPool(workers, per_session, name="slosh-analysis")
        return _analysis_pool


def analysis_executor() -> Executor:
    """Return a new session's share of the analysis pool (each call is a new owner: call it once per session)."""
    return analysis_pool().share()


def is_cancellation(exc: BaseException) -> bool:
    """Return whether ``exc`` says the computation stopped because its token was cancelled."""
    return isinstance(exc, Cancelled)


def failure_message(exc: BaseException) -> str:
    """Return the page's message for a failed analysis (no traceback; unexpected errors are logged)."""
    if isinstance(exc, ConvergenceError):
        return f"No periodic response was found: {exc}. Try a narrower ν range or other parameters."
    if isinstance(exc, WorkerError):
        log.error("an analysis worker failed", exc_info=exc)
        return f"A worker failed: {exc}. The server keeps running; press Compute to try again."
    return describe_failure(exc)[1]


class LoopProgress:
    """A :class:`slosh_core.progress.Progress` meter (``init``/``step``/``close``) for work in a pool thread
    whose progress a page shows.

    It keeps the newest ``(done, total, message)`` and hands it to ``send`` (which runs a callback on the
    session's event loop) at most :data:`PROGRESS_HZ` times a second, the last step (``done == total``) and
    :meth:`close` at once; there ``show(done, total, message)`` sets the job's parameters, and with them the
    Panel progress widget bound to them. One meter per run: a new run gets a new one.
    """

    def __init__(self, send: Callable[[Callable[[], None]], None], show: Callable[[int, int, str], None],
                 show_preview: Callable[[object], None] | None = None):
        self._send = send
        self._show = show
        self._show_preview = show_preview
        self._lock = threading.Lock()
        self._latest: tuple[int, int, str] | None = None
        self._due = False
        self._last = 0.0
        self._preview_last = 0.0

    def preview(self, value) -> None:
        """Hand a partial result of the work to the page (at most :data:`PREVIEW_HZ` times a second; the newest
        wins, and the finished result replaces it)."""
        now = time.perf_counter()
        with self._lock:
            if self._show_preview is None or now - self._preview_last < 1.0 / PREVIEW_HZ:
                return
            self._preview_last = now
        self._send(lambda: self._show_preview(value))

    def init(self, total: int, message: str = "") -> None:
        self.step(0, total, message)

    def step(self, done: int, total: int, message: str = "") -> None:
        now = time.perf_counter()
        with self._lock:
            self._latest = (done, total, message)
            if self._due or (now - self._last < 1.0 / PROGRESS_HZ and done < total):
                return
            self._due, self._last = True, now
        self._send(self._flush)

    def close(self) -> None:
        """Send the newest count if one is held back (the work reports nothing more)."""
        with self._lock:
            if self._latest is None or self._due:
                return
            self._due = True
        self._send(self._flush)

    def _flush(self) -> None:
        """Runs on the event loop."""
        with self._lock:
            latest, self._latest, self._due = self._latest, None, False
        if latest is not None:
            self._show(*latest)


class BackgroundJob(LatestWins):
    """One long computation at a time for one session; see the module docstring and :class:`LatestWins`.

    ``key`` is the request the shown ``result`` belongs to (compare it with the current request to tell a
    stale result); ``running_key`` the one in the pool. The parameters change on the event loop only.
    """

    status = param.Selector(objects=list(STATUSES), default="idle", doc="Where the newest request stands.")
    progress = param.Number(0.0, bounds=(0.0, 100.0), doc="Percent done of the running request.")
    detail = param.String("", doc="The computation's latest progress message, or why it stopped.")
    result = param.Parameter(None, doc="Value of the newest finished request (None after a failure).")
    preview = param.Parameter(None, doc="A partial result of the running request (None when there is none).")
    key = param.Parameter(None, doc="The request ``result`` belongs to.")
    running_key = param.Parameter(None, doc="The request queued or running, None when idle.")
    error = param.String("", doc="Readable message of the newest request's failure, '' otherwise.")
    elapsed = param.Number(None, allow_None=True, doc="Seconds the newest finished request took in the worker.")

    def __init__(self, executor: Executor | None = None, dispatch: Dispatch | None = None, **params):
        super().__init__(executor or analysis_executor(), dispatch or loop_dispatcher(), **params)
        self._token: CancelToken | None = None

    @property
    def busy(self) -> bool:
        """True while a request is queued or running."""
        return self.status in ("queued", "running")

    def submit(self, key: Hashable, work: Work) -> Future:
        """Run ``work`` for request ``key`` in the pool, superseding the running request.

        Returns a future resolved once the outcome is handled: True if applied, False if dropped.
        """
        generation = self._next_generation()
        token = self._token = CancelToken()
        self.param.update(status="queued", preview=None, progress=0.0, detail="waiting for a free worker", running_key=key)
        handled = self._launch(generation, key, self._run, generation, work, token)
        if isinstance(self._executor, SessionShare) and self._pending is not None:
            self._executor.watch(self._pending, lambda place: self._send(generation, lambda: self._show_place(place)))
        return handled

    def cancel(self, detail: str = "Cancelled.") -> None:
        """Stop the running request (it stops at its next check) and say so; the shown result stays."""
        if not self.busy:
            return
        self._supersede()
        self.param.update(status="cancelled", preview=None, detail=detail, running_key=None)

    def fail(self, message: str, key: Hashable = None) -> None:
        """Drop the running request and show ``message`` instead of a result (e.g. invalid input)."""
        self._supersede()
        self.param.update(status="failed", preview=None, error=message, detail="", result=None, key=key, running_key=None,
                          elapsed=None, progress=0.0)

    # worker side --------------------------------------------------------------------------------------
    def _supersede(self) -> None:
        super()._supersede()
        if self._token is not None:
            self._token.cancel()

    def _run(self, generation: int, work: Work, token: CancelToken):
        """Runs in the pool."""
        if not self._current(generation):
            raise Cancelled("superseded before it started")
        self._send(generation, self._mark_running)
        meter = LoopProgress(lambda callback: self._send(generation, callback), self._show_progress,
                             self._show_preview)
        start = time.perf_counter()
        value = work(meter, token)
        return value, time.perf_counter() - start

    def _show_place(self, place: int) -> None:
        if self.status == "queued":
            ahead = f"{place - 1} job{'s' if place > 2 else ''} ahead" if place > 1 else "next in line"
            self.detail = f"waiting for a free worker ({ahead}; the server is busy)"

    def _show_preview(self, value) -> None:
        if self.busy:
            self.preview = value

    def _mark_running(self) -> None:
        if self.status == "queued":  # not after the outcome: a document hold can deliver callbacks out of order
            self.param.update(status="running", detail="started")

    def _show_progress(self, done: int, total: int, message: str) -> None:
        if not self.busy:
            return
        percent = 100.0 * min(max(done / total, 0.0), 1.0) if total else 0.0
        self.param.update(status="running", progress=max(percent, self.progress), detail=message)

    def _send(self, generation: int, callback: Callable[[], None]) -> None:
        if not self._current(generation):
            return
        try:
            self._dispatch(lambda: callback() if self._current(generation) else None)
        except Exception:  # the session's document is gone
            log.debug("could not dispatch to the session", exc_info=True)

    # event-loop side ----------------------------------------------------------------------------------
    def _succeeded(self, key, value, elapsed: float) -> None:
        self.param.update(status="done", preview=None, progress=100.0, detail="", result=value, key=key, error="",
                          elapsed=elapsed, running_key=None)

    def _failed(self, key, exc: BaseException) -> None:
        if is_cancellation(exc):
            self.param.update(status="cancelled", preview=None, detail=str(exc), running_key=None)
        else:
            self.param.update(status="failed", preview=None, error=failure_message(exc), detail="", result=None, key=key,
                              elapsed=None, running_key=None, progress=0.0)


class SharedResults:
    """Finished results by request key, for every session of this process (least recently used dropped first).

    :meth:`get` computes a missing key once: a caller asking for a key another thread is computing waits for
    it (and computes it itself if that one fails or is cancelled).
    """

    def __init__(self, max_items: int = 32):
        self.max_items = max_items
        self._done: OrderedDict[Hashable, object] = OrderedDict()
        self._inflight: dict[Hashable, Future] = {}
        self._lock = threading.Lock()
        self.computed = 0
        """How many times :meth:`get` ran a computation (for tests and diagnostics)."""

    def get(self, key: Hashable, compute: Callable[[], object], cancel: CancelToken | None = None,
            waiting: Callable[[], None] | None = None) -> tuple[object, bool]:
        """Return ``(value, shared)``: the stored value of ``key`` (``shared`` True) or ``compute()``'s.

        ``waiting()`` is called when another thread is computing the key; ``cancel`` stops the wait with
        :class:`~slosh_core.Cancelled`.
        """
        while True:
            with self._lock:
                if key in self._done:
                    self._done.move_to_end(key)
                    return self._done[key], True
                future = self._inflight.get(key)
                owner = future is None
                if owner:
                    future = self._inflight[key] = Future()
            if owner:
                return self._compute(key, compute, future), False
            if waiting is not None:
                waiting()
            value = self._wait(future, cancel)
            if value is not _FAILED:
                return value, True

    def _compute(self, key, compute, future: Future):
        try:
            value = compute()
        except BaseException as exc:
            with self._lock:
                self._inflight.pop(key, None)
            future.set_exception(exc)
            raise
        with self._lock:
            self.computed += 1
            self._done[key] = value
            while len(self._done) > self.max_items:
                self._done.popitem(last=False)
            self._inflight.pop(key, None)
        future.set_result(value)
        return value

    @staticmethod
    def _wait(future: Future, cancel: CancelToken | None):
        while True:
            if cancel is not None and cancel.cancelled:
                raise Cancelled("cancelled while another session computed the same analysis")
            try:
                return future.result(timeout=0.1)
            except FutureTimeout:
                continue
            except BaseException:  # noqa: BLE001 - the other computation failed or was cancelled: compute it here
                return _FAILED

    def clear(self) -> None:
        """Forget every stored result."""
        with self._lock:
            self._done.clear()


_FAILED = object()

"""Long background work for a session (sweeps, stability analyses): progress, cancel, latest wins.

A :class:`BackgroundJob` runs one request at a time in the *analysis pool* (:func:`analysis_executor`), a
pool of its own so that a long sweep never queues in front of the quick recompute runs of the Simulation
tab. The computation gets a progress callback and a :class:`~slosh_core.CancelToken`; progress comes back
to the event loop at most :data:`PROGRESS_HZ` times a second, the outcome once, both through the
session's dispatch (as in :mod:`app.runner`). A new :meth:`BackgroundJob.submit` or :meth:`cancel`
supersedes the running request: its token is cancelled and whatever it still reports is dropped. Updates
sent from the pool may reach the loop out of order (Bokeh defers callbacks added while the document is
held until the hold ends), so a late "running" or progress update never undoes an outcome.

:class:`SharedResults` keeps finished results of the stability analyses for every session of the process
(slosh_core caches sweeps on disk, not these), and computes a request once when several sessions ask at
the same time.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from concurrent.futures import Executor, Future
from concurrent.futures import TimeoutError as FutureTimeout

import param

from slosh_core import Cancelled, CancelToken
from slosh_core.jobs import WorkerError
from slosh_core.periodic import ConvergenceError

from .runner import Dispatch, describe_failure, loop_dispatcher, named_pool

log = logging.getLogger(__name__)

ANALYSIS_WORKERS = 2
"""Threads of the analysis pool: one long job does not hold up another session's cached sweep."""

PROGRESS_HZ = 10.0
"""Most progress updates a job sends to its page per second."""

STATUSES = ("idle", "queued", "running", "done", "cancelled", "failed")

Report = Callable[[int, int, str], None]
Work = Callable[[Report, CancelToken], object]
"""A computation: ``work(progress, cancel) -> result``; ``progress(done, total, message)`` may be called often."""


def analysis_executor() -> Executor:
    """Return the process-wide pool for long analyses (created on first use)."""
    return named_pool("slosh-analysis", ANALYSIS_WORKERS)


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


class BackgroundJob(param.Parameterized):
    """One long computation at a time for one session; see the module docstring.

    ``key`` is the request the shown ``result`` belongs to (compare it with the current request to tell a
    stale result); ``running_key`` the one in the pool. The parameters change on the event loop only.
    """

    status = param.Selector(objects=list(STATUSES), default="idle", doc="Where the newest request stands.")
    progress = param.Number(0.0, bounds=(0.0, 100.0), doc="Percent done of the running request.")
    detail = param.String("", doc="The computation's latest progress message, or why it stopped.")
    result = param.Parameter(None, doc="Value of the newest finished request (None after a failure).")
    key = param.Parameter(None, doc="The request ``result`` belongs to.")
    running_key = param.Parameter(None, doc="The request queued or running, None when idle.")
    error = param.String("", doc="Readable message of the newest request's failure, '' otherwise.")
    elapsed = param.Number(None, allow_None=True, doc="Seconds the newest finished request took in the worker.")

    def __init__(self, executor: Executor | None = None, dispatch: Dispatch | None = None, **params):
        super().__init__(**params)
        self._executor = executor or analysis_executor()
        self._dispatch = dispatch or loop_dispatcher()
        self._generation = 0
        self._token: CancelToken | None = None
        self._pending: Future | None = None
        self._closed = False
        self._report_lock = threading.Lock()
        self._latest: tuple[int, int, str] | None = None
        self._report_due = False
        self._last_report = 0.0

    @property
    def busy(self) -> bool:
        """True while a request is queued or running."""
        return self.status in ("queued", "running")

    def submit(self, key: Hashable, work: Work) -> Future:
        """Run ``work`` for request ``key`` in the pool, superseding the running request.

        Returns a future resolved once the outcome is handled: True if applied, False if dropped.
        """
        if self._closed:
            raise RuntimeError("this job's session is closed")
        self._supersede()
        generation = self._generation
        token = self._token = CancelToken()
        with self._report_lock:
            self._latest, self._report_due, self._last_report = None, False, 0.0
        handled: Future = Future()
        self.param.update(status="queued", progress=0.0, detail="waiting for a free worker", running_key=key)
        future = self._executor.submit(self._run, generation, work, token)
        self._pending = future
        future.add_done_callback(lambda done: self._hand_over(generation, key, done, handled))
        return handled

    def cancel(self, detail: str = "Cancelled.") -> None:
        """Stop the running request (it stops at its next check) and say so; the shown result stays."""
        if not self.busy:
            return
        self._supersede()
        self.param.update(status="cancelled", detail=detail, running_key=None)

    def fail(self, message: str, key: Hashable = None) -> None:
        """Drop the running request and show ``message`` instead of a result (e.g. invalid input)."""
        self._supersede()
        self.param.update(status="failed", error=message, detail="", result=None, key=key, running_key=None,
                          elapsed=None, progress=0.0)

    def close(self) -> None:
        """Stop for good: the session is gone."""
        self._closed = True
        self._supersede()

    # worker side --------------------------------------------------------------------------------------
    def _supersede(self) -> None:
        self._generation += 1
        if self._token is not None:
            self._token.cancel()
        pending, self._pending = self._pending, None
        if pending is not None:
            pending.cancel()

    def _current(self, generation: int) -> bool:
        return not self._closed and generation == self._generation

    def _run(self, generation: int, work: Work, token: CancelToken):
        """Runs in the pool."""
        if not self._current(generation):
            raise Cancelled("superseded before it started")
        self._send(generation, self._mark_running)
        start = time.perf_counter()

        def report(done: int, total: int, message: str = "") -> None:
            self._report(generation, done, total, message)

        value = work(report, token)
        return value, time.perf_counter() - start

    def _report(self, generation: int, done: int, total: int, message: str) -> None:
        """Runs in the pool: keep the newest progress, send it if none is on its way and it is time."""
        if not self._current(generation):
            return
        now = time.perf_counter()
        with self._report_lock:
            self._latest = (done, total, message)
            if self._report_due or (now - self._last_report < 1.0 / PROGRESS_HZ and done < total):
                return
            self._report_due = True
            self._last_report = now
        self._send(generation, lambda: self._show_progress(generation))

    def _mark_running(self) -> None:
        if self.status == "queued":  # not after the outcome: a document hold can deliver callbacks out of order
            self.param.update(status="running", detail="started")

    def _show_progress(self, generation: int) -> None:
        with self._report_lock:
            latest, self._latest, self._report_due = self._latest, None, False
        if latest is None or not self._current(generation) or not self.busy:
            return
        done, total, message = latest
        percent = 100.0 * min(max(done / total, 0.0), 1.0) if total else 0.0
        self.param.update(status="running", progress=max(percent, self.progress), detail=message)

    def _send(self, generation: int, callback: Callable[[], None]) -> None:
        if not self._current(generation):
            return
        try:
            self._dispatch(lambda: callback() if self._current(generation) else None)
        except Exception:  # the session's document is gone
            log.debug("could not dispatch to the session", exc_info=True)

    def _hand_over(self, generation: int, key, work: Future, handled: Future) -> None:
        if work.cancelled() or not self._current(generation):
            handled.set_result(False)
            return
        try:
            self._dispatch(lambda: self._deliver(generation, key, work, handled))
        except Exception:
            log.debug("could not dispatch a finished analysis", exc_info=True)
            handled.set_result(False)

    def _deliver(self, generation: int, key, work: Future, handled: Future) -> None:
        """Runs on the event loop: show the outcome unless it was superseded meanwhile."""
        try:
            if not self._current(generation):
                return
            self._pending = None
            exc = work.exception()
            if exc is None:
                value, elapsed = work.result()
                self.param.update(status="done", progress=100.0, detail="", result=value, key=key, error="",
                                  elapsed=elapsed, running_key=None)
            elif is_cancellation(exc):
                self.param.update(status="cancelled", detail=str(exc), running_key=None)
            else:
                self.param.update(status="failed", error=failure_message(exc), detail="", result=None, key=key,
                                  elapsed=None, running_key=None, progress=0.0)
            handled.set_result(True)
        finally:
            if not handled.done():
                handled.set_result(False)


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

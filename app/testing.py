"""Deterministic stand-ins for the session's executor and clock, for tests and scripts.

``ImmediateExecutor`` runs work at submit time; ``ManualExecutor`` queues it until the caller runs it, in any
order (to test that superseded results are dropped); ``ManualClock`` fires the live callback on demand.
Use them with ``dispatch=run_inline`` from :mod:`app.runner`.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, Future

import panel as pn


def _run_into(future: Future, fn: Callable, args, kwargs) -> None:
    if not future.set_running_or_notify_cancel():
        return
    try:
        future.set_result(fn(*args, **kwargs))
    except BaseException as exc:  # noqa: B036 - a future carries any exception to its owner
        future.set_exception(exc)


class ImmediateExecutor(Executor):
    """Runs each submitted call at once, in the caller's thread."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        _run_into(future, fn, args, kwargs)
        return future


class ManualExecutor(Executor):
    """Queues submitted calls; :meth:`run` executes one of them when the test says so."""

    def __init__(self):
        self.queue: list[tuple[Future, Callable, tuple, dict]] = []

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        self.queue.append((future, fn, args, kwargs))
        return future

    def start(self, index: int = 0) -> Future:
        """Mark call ``index`` as running (it can no longer be cancelled) and return its future."""
        future = self.queue[index][0]
        future.set_running_or_notify_cancel()
        return future

    def run(self, index: int = 0) -> Future:
        """Execute and remove call ``index`` of the queue; return its future."""
        future, fn, args, kwargs = self.queue.pop(index)
        if future.running():
            try:
                future.set_result(fn(*args, **kwargs))
            except BaseException as exc:  # noqa: B036
                future.set_exception(exc)
        else:
            _run_into(future, fn, args, kwargs)
        return future


class ManualClock:
    """A periodic-callback factory whose callbacks run only when :meth:`fire` is called."""

    def __init__(self):
        self.callback: Callable[[], object] | None = None
        self.period: int | None = None

    def __call__(self, callback: Callable[[], object], period: int) -> ManualClock:
        self.callback, self.period = callback, period
        return self

    @property
    def running(self) -> bool:
        """Return whether a callback is registered and not stopped."""
        return self.callback is not None

    def stop(self) -> None:
        """Unregister the callback (what Panel's ``PeriodicCallback.stop`` does)."""
        self.callback = None

    def fire(self):
        """Run the registered callback once and return what it returns."""
        if self.callback is None:
            raise RuntimeError("the clock is stopped")
        return self.callback()


def reset_panel_state() -> None:
    """Forget Panel's global state and caches between tests (Panel's own test fixtures do the same)."""
    pn.state.reset()
    pn.state.clear_caches()

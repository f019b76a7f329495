"""One protocol for long work: progress meters and cancellation, used by every long verb of slosh_core.

Sweeps, shooting, continuation and bifurcation sets all take ``progress=`` and ``cancel=``:

- ``progress``: None, a callable ``progress(done, total, message)`` or an object with ``init(total, message)``,
  ``step(done, total, message)`` and ``close()`` (like diffrax's progress meters); :func:`as_progress`
  adapts all three. ``done`` counts finished work units and only grows; ``total`` may grow when the work
  discovers more of itself (continuation steps). :class:`TqdmProgress` draws a terminal bar on stderr, the
  app adapts the same protocol to its progress widgets.
- ``cancel``: a :class:`CancelToken`. Long work checks it between rounds and raises :class:`Cancelled`
  after keeping what it finished; :func:`check_cancel` is that check. ``None`` means "not cancellable".

This module is a leaf: it imports nothing of slosh_core.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import Protocol, runtime_checkable


class Cancelled(Exception):
    """The job was cancelled through its :class:`CancelToken`; finished pieces were kept (in the cache)."""


class CancelToken:
    """A thread-safe cancellation flag: ``cancel()`` sets it, ``cancelled`` reads it.

    Long jobs check it between rounds of work (for sweeps: between frequency chunks) and raise
    :class:`Cancelled`. A token stays cancelled; use a new one for the next job.
    """

    def __init__(self) -> None:
        self._event = threading.Event()

    def cancel(self) -> None:
        """Ask the job holding this token to stop at its next check."""
        self._event.set()

    @property
    def cancelled(self) -> bool:
        """True once :meth:`cancel` was called."""
        return self._event.is_set()

    def raise_if_cancelled(self, message: str = "cancelled") -> None:
        """Raise :class:`Cancelled` with ``message`` if the token is cancelled."""
        if self._event.is_set():
            raise Cancelled(message)

    def wait(self, timeout: float) -> bool:
        """Sleep up to ``timeout`` seconds or until cancelled; return ``cancelled``."""
        return self._event.wait(timeout)


@runtime_checkable
class Progress(Protocol):
    """Progress meter protocol: ``init`` once, ``step`` with the cumulative count, ``close`` at the end."""

    def init(self, total: int, message: str = "") -> None: ...

    def step(self, done: int, total: int, message: str = "") -> None: ...

    def close(self) -> None: ...


class NullProgress:
    """A progress meter that shows nothing."""

    def init(self, total: int, message: str = "") -> None:
        pass

    def step(self, done: int, total: int, message: str = "") -> None:
        pass

    def close(self) -> None:
        pass


class CallbackProgress:
    """Adapt a callable ``fn(done, total, message)`` to :class:`Progress` (called on init and every step)."""

    def __init__(self, fn: Callable[[int, int, str], object]) -> None:
        self.fn = fn

    def init(self, total: int, message: str = "") -> None:
        self.fn(0, total, message)

    def step(self, done: int, total: int, message: str = "") -> None:
        self.fn(done, total, message)

    def close(self) -> None:
        pass


class TqdmProgress:
    """A tqdm bar on stderr (disabled when ``disable`` is True, or None and stderr is not a terminal)."""

    def __init__(self, desc: str = "", disable: bool | None = None, unit: str = "point") -> None:
        self.desc, self.disable, self.unit = desc, disable, unit
        self._bar = None

    def init(self, total: int, message: str = "") -> None:
        from tqdm import tqdm

        disable = (not sys.stderr.isatty()) if self.disable is None else self.disable
        self._bar = tqdm(total=total, desc=self.desc, unit=self.unit, file=sys.stderr, disable=disable, leave=False)
        if message:
            self._bar.set_postfix_str(message, refresh=False)

    def step(self, done: int, total: int, message: str = "") -> None:
        if self._bar is None:
            self.init(total)
        if message:
            self._bar.set_postfix_str(message, refresh=False)
        self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def as_progress(progress) -> Progress:
    """Return a :class:`Progress` for ``progress``: None, a :class:`Progress` object, or a callable."""
    if progress is None:
        return NullProgress()
    if all(callable(getattr(progress, name, None)) for name in ("init", "step", "close")):
        return progress
    if callable(progress):
        return CallbackProgress(progress)
    raise TypeError(f"progress = {progress!r} is not allowed: give a callable (done, total, message) or an "
                    "object with init/step/close")


def part_of(meter: Progress, start: float, end: float, total: int,
            prefix: str = "") -> Callable[[int, int, str], None]:
    """Return a callback that reports a part of a longer job on ``meter``.

    The part's ``(done, part_total, message)`` becomes ``meter.step(start + (end - start) · done / part_total,
    total, prefix + message)`` (rounded down), so a sub-task with its own count (a continuation, one of several
    branches) fills ``[start, end]`` of the job's ``total``; it grows while the part's ``done`` grows.
    """

    def report(done: int, part_total: int, message: str = "") -> None:
        fraction = min(max(done / part_total, 0.0), 1.0) if part_total else 0.0
        meter.step(int(start + (end - start) * fraction), total, prefix + message)

    return report


def check_cancel(cancel: CancelToken | None, message: str = "cancelled by the caller (cancel token set)") -> None:
    """Raise :class:`Cancelled` with ``message`` if ``cancel`` is a token that was cancelled (None: never)."""
    if cancel is not None and cancel.cancelled:
        raise Cancelled(message)

"""``LiveRunner``: a simulation that keeps running, advanced chunk by chunk off the event loop.

Like an oscilloscope on the rig: every tick of a periodic callback asks the worker pool for the next
piece of the trajectory, ``simulate(params, t_end=t + n dt, dt, initial=state, t_start=t)``, with the
parameters the knobs hold *now*. The running state carries over, and the excitation phase ``ν_x t`` stays
continuous, so turning ``ν_x`` sweeps the frequency by hand as in the paper's experiment. Another mode set
has other coordinates: the run starts again from the initial conditions.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor, Future
from dataclasses import dataclass

import numpy as np
import panel as pn
import param

from slosh_core import SimulationResult, simulate

from .runner import Dispatch, describe_failure, loop_dispatcher, shared_executor
from .state import AppState

TICK_MS = 100
"""Period of the live callback: ten pieces a second look continuous and keep each push small."""

Clock = Callable[[Callable[[], None], int], object]
"""Starts calling ``callback`` every ``period`` ms and returns a handle with ``stop()``."""


def panel_clock(callback: Callable[[], None], period: int):
    """Return a running Panel periodic callback (it runs on the session's event loop)."""
    return pn.state.add_periodic_callback(callback, period=period)


@dataclass(frozen=True)
class LiveChunk:
    """One computed piece of the live trajectory. Its first row repeats the previous piece's last row,
    except when ``first`` (the piece starts the run at its initial conditions)."""

    result: SimulationResult
    first: bool

    @property
    def new_rows(self) -> slice:
        """Return the rows of :attr:`result` that are new to the trajectory."""
        return slice(0 if self.first else 1, None)


class LiveRunner(param.Parameterized):
    """Advances a running simulation of ``state`` while ``playing``; see the module docstring.

    ``state_vector`` holds ``(P, Ṗ)`` at time ``t`` of a model with ``modes``; :meth:`reset` returns to the
    initial conditions at ``t = 0``. A stopped integration or invalid input pauses the run and sets ``error``.
    """

    playing = param.Boolean(False, doc="Whether the periodic callback advances the simulation.")
    t = param.Number(0.0, doc="Time reached by the running simulation (nondimensional).")
    error = param.String("", doc="Why the run paused on its own, '' otherwise.")
    chunk = param.ClassSelector(class_=LiveChunk, default=None, allow_None=True, doc="The newest piece computed.")

    def __init__(self, state: AppState, executor: Executor | None = None, dispatch: Dispatch | None = None,
                 clock: Clock | None = None, period_ms: int = TICK_MS, **params):
        super().__init__(**params)
        self._state = state
        self._executor = executor or shared_executor()
        self._dispatch = dispatch or loop_dispatcher()
        self._clock = clock or panel_clock
        self._period_ms = period_ms
        self._timer = None
        self._inflight: Future | None = None
        self._generation = 0
        self._y: np.ndarray | None = None
        self._modes: tuple | None = None
        self._closed = False

    @property
    def state_vector(self) -> np.ndarray | None:
        """Return the running state ``(P, Ṗ)`` at :attr:`t`, or None before the first piece."""
        return None if self._y is None else self._y.copy()

    def play(self) -> None:
        """Start (or resume) advancing."""
        self.playing = True

    def pause(self) -> None:
        """Stop advancing; the state is kept."""
        self.playing = False

    def reset(self) -> None:
        """Return to the initial conditions at ``t = 0`` (a piece in flight is dropped)."""
        self._generation += 1
        self._inflight = None
        self._y = None
        self.param.update(t=0.0, error="", chunk=None)

    def close(self) -> None:
        """Stop for good: the session is gone."""
        self._closed = True
        self._generation += 1
        self.pause()

    def steps_per_tick(self, dt: float) -> int:
        """Return how many RK4 steps one tick advances at the state's speed (at least one)."""
        return max(1, round(self._state.speed * self._period_ms / 1000.0 / dt))

    @param.depends("playing", watch=True)
    def _run_clock(self) -> None:
        if self.playing and not self._closed:
            self.error = ""
            if self._timer is None:
                self._timer = self._clock(self.tick, self._period_ms)
        elif self._timer is not None:
            self._timer.stop()
            self._timer = None

    def tick(self) -> Future | None:
        """Submit the next piece unless one is still computing; return its future (None if nothing was sent).

        Runs on the event loop: it only reads the knobs and hands the work to the executor.
        """
        if not self.playing or self._closed or self._inflight is not None:
            return None
        try:
            request = self._state.run_request()
        except ValueError as exc:
            self.param.update(playing=False, error=str(exc))
            return None
        if self._y is not None and request.params.modes != self._modes:
            self.reset()
        first = self._y is None
        self._modes = request.params.modes
        initial = dict(request.initial) if first else self._y
        t0, dt = self.t, request.dt
        t1 = t0 + self.steps_per_tick(dt) * dt
        generation = self._generation
        work = self._executor.submit(simulate, request.params, t_end=t1, dt=dt, initial=initial, t_start=t0)
        self._inflight = work
        work.add_done_callback(lambda done: self._hand_over(generation, done, first))
        return work

    def _hand_over(self, generation: int, work: Future, first: bool) -> None:
        if generation != self._generation or self._closed:
            return
        self._dispatch(lambda: self._deliver(generation, work, first))

    def _deliver(self, generation: int, work: Future, first: bool) -> None:
        """Runs on the event loop: append the piece and move the running state on."""
        if generation != self._generation or self._closed:
            return
        self._inflight = None
        exc = work.exception()
        if exc is None:
            result, message = work.result(), ""
        else:
            result, message = describe_failure(exc)
        updates = {}
        if isinstance(result, SimulationResult) and len(result.t) > (0 if first else 1):
            self._y = result.final_state
            updates.update(t=float(result.t[-1]), chunk=LiveChunk(result, first))
        if message:
            updates.update(playing=False, error=message)
        self.param.update(**updates)

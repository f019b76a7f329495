"""``TankFeed``: the tank view's data of one session, kept up with the history the plots show.

- A finished recompute run gives the scrubber its samples and, in the worker pool, a :class:`~app.surface_data.
  TankReport` (validity over the whole history, the crest's motion over its tail, the colour limit).
- A live piece adds its maxima to those of the live window (pieces older than the window drop out), and the
  crest's motion is judged again over the window's tail.
- The mode shapes (:class:`~app.surface_data.ModalBasis`) follow the shown history's model and the chosen grid,
  the drawn tank (:class:`~app.surface_data.TankShape`) its parameters.
- A grid or time the view cannot take sets ``problem`` (the page's message) and changes nothing else.

Nothing is computed while the view is closed (``shown`` False) or before a view is attached. No Bokeh here.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Executor

import numpy as np
import param

from slosh_core import SimulationResult, build_model

from .live import LiveRunner
from .runner import Dispatch, LatestTask
from .state import AppState
from .surface_data import (
    ModalBasis,
    TankReport,
    TankShape,
    chunk_measures,
    crest_of,
    modal_basis,
    run_report,
    sample_index,
    tank_grid,
    tank_shape,
    window_report,
)


class TankFeed(param.Parameterized):
    """See the module docstring. ``window`` is the span of the live plots (nondimensional time)."""

    shown = param.Boolean(True, label="Tank view", doc="Whether the tank view is open (it is fed and drawn only then).")
    n_r = param.Integer(24, allow_None=True, label="Grid n_r", doc="Radii of the plotting grid (checked with a message).")
    n_theta = param.Integer(96, allow_None=True, label="Grid n_θ", doc="Angles of the plotting grid (checked likewise).")
    goto = param.Number(None, allow_None=True, label="Go to t", doc="Show the recompute sample nearest this time.")
    index = param.Integer(0, doc="The shown sample of the recompute history (the scrubber's value).")
    samples = param.Integer(0, doc="Number of samples of the recompute history (0 in run-live mode).")
    dt = param.Number(0.1, doc="Time between the recompute history's samples.")
    live = param.Boolean(False, doc="Whether the view follows the live run (True) or the recompute history.")
    basis = param.ClassSelector(class_=ModalBasis, default=None, allow_None=True, doc="Mode shapes on the grid.")
    shape = param.ClassSelector(class_=TankShape, default=None, allow_None=True, doc="The tank as drawn.")
    report = param.ClassSelector(class_=TankReport, default=None, allow_None=True, doc="What the view says of the history.")
    problem = param.String("", doc="Why a grid or time input was refused, or the report failed ('' if nothing).")

    def __init__(self, state: AppState, recompute: LatestTask, live: LiveRunner, executor: Executor,
                 dispatch: Dispatch, window: float, **params):
        super().__init__(**params)
        self._state, self._recompute, self._live, self._window = state, recompute, live, window
        self.dispatch = dispatch
        self._report_task = LatestTask(executor, dispatch)
        self._grid = tank_grid(self.n_r, self.n_theta)
        self._problems = {"grid": "", "goto": ""}
        self._basis_key = None
        self._pieces: deque[tuple[np.ndarray, np.ndarray, tuple[float, float, float]]] = deque()
        self._attached = False
        self.live = state.mode == "run live"
        recompute.param.watch(self._on_run, "result")
        live.param.watch(self._on_chunk, "chunk")
        state.param.watch(self._on_mode, "mode")
        self._report_task.param.watch(self._on_report, ["result", "error"])

    def attach(self) -> None:
        """Start feeding (a view of the tank was built): show what the plots show now."""
        self._attached = True
        self._refresh()

    def close(self) -> None:
        """Stop for good: the session is gone."""
        self._report_task.close()

    @property
    def grid(self):
        """Return the plotting grid in use (:class:`~slosh_core.surface.PolarGrid`; the last one accepted)."""
        return self._grid

    @property
    def _active(self) -> bool:
        return self._attached and self.shown

    # inputs -------------------------------------------------------------------------------------------------
    @param.depends("n_r", "n_theta", watch=True)
    def _on_grid(self) -> None:
        try:
            grid = tank_grid(self.n_r, self.n_theta)
        except ValueError as exc:
            self._set_problem("grid", str(exc))
            return
        self._set_problem("grid", "")
        if (grid.r.size, grid.theta.size) != (self._grid.r.size, self._grid.theta.size):
            self._grid = grid
            self._refresh()

    @param.depends("goto", watch=True)
    def _on_goto(self) -> None:
        if self.goto is None:
            self._set_problem("goto", "")
            return
        result = self._recompute.result
        try:
            if self.live:
                raise ValueError("Tank view: 'Go to t' picks a sample of the recompute history; the live run has none")
            index = sample_index(result.t if isinstance(result, SimulationResult) else [], self.goto)
        except ValueError as exc:
            self._set_problem("goto", str(exc))
            return
        self._set_problem("goto", "")
        self.index = index

    @param.depends("shown", watch=True)
    def _on_shown(self) -> None:
        self._refresh()

    def _set_problem(self, source: str, message: str) -> None:
        self._problems[source] = message
        self._update_problem()

    def _update_problem(self) -> None:
        self.problem = self._problems["grid"] or self._problems["goto"] or self._report_task.error

    # what the plots show ------------------------------------------------------------------------------------
    def _refresh(self) -> None:
        """Follow the current mode's history anew (the view was opened, or the grid changed)."""
        self._pieces.clear()
        if self.live:
            self.param.update(samples=0, report=None)
            chunk = self._live.chunk
            if self._active and chunk is not None:
                self._follow(chunk.result.params)
        else:
            self._on_run()

    def _on_mode(self, *_events) -> None:
        self.live = self._state.mode == "run live"
        self._refresh()

    def _follow(self, params) -> None:
        """Take the mode shapes and the tank of the shown history's parameters (if they changed)."""
        model = build_model(params)
        key = (model.dof_names, model.slosh.modes, self._grid.r.size, self._grid.theta.size)
        if key != self._basis_key:
            self._basis_key = key
            self.basis = modal_basis(model, self._grid)
        shape = tank_shape(params)
        if shape != self.shape:
            self.shape = shape

    def _on_run(self, *_events) -> None:
        if self.live or not self._active:
            return
        result = self._recompute.result
        if not isinstance(result, SimulationResult) or len(result.t) == 0:
            self._report_task.cancel()
            self.param.update(samples=0, index=0, report=None)
            return
        self._follow(result.params)
        n = len(result.t)
        index = self.index if n == self.samples and 0 <= self.index < n else n - 1
        self.param.update(samples=n, index=index, dt=float(result.t[1] - result.t[0]) if n > 1 else result.dt)
        self._report_task.submit(run_report, result, self._grid)

    def _on_report(self, *_events) -> None:
        if not self.live and self._active:
            self.report = self._report_task.result
        self._update_problem()

    def _on_chunk(self, *_events) -> None:
        chunk = self._live.chunk
        if chunk is None or chunk.first:
            self._pieces.clear()
        if chunk is None or not self.live or not self._active:
            return
        result = chunk.result
        self._follow(result.params)
        model = build_model(result.params)
        t, P = result.t[chunk.new_rows], result.P[chunk.new_rows]
        if len(t) == 0:
            return
        self._pieces.append((t, P, chunk_measures(model, P, self._grid)))
        while self._pieces[0][0][-1] < t[-1] - self._window:
            self._pieces.popleft()
        times = np.concatenate([piece[0] for piece in self._pieces])
        states = np.concatenate([piece[1] for piece in self._pieces])
        crest = crest_of(model, times, states, result.params.nu_x, self._grid.theta.size)
        self.report = window_report([piece[2] for piece in self._pieces], crest, result.params.nu_x)

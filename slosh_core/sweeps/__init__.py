"""Experiment-simulating frequency sweeps (the paper's algorithm), run as batched, resumable lanes.

- :mod:`~slosh_core.sweeps.algorithm`: the algorithm (its docstring), :class:`SweepSettings`,
  :func:`frequency_grid` and the lane step that executors run;
- :mod:`~slosh_core.sweeps.results`: :class:`SweepResult`, :class:`SweepResults`;
- :mod:`~slosh_core.sweeps.lanes`: a lane's running state, cache key and stored form;
- :mod:`~slosh_core.sweeps.runner`: :func:`sweep`, :func:`sweep_many` (scheduling, executors, cache).
"""

from .algorithm import DIRECTIONS, ON_STOP, PHASES, SKIPPED, SweepSettings, frequency_grid
from .results import SweepResult, SweepResults, radius_key, track_coordinates
from .runner import sweep, sweep_many

__all__ = [
    "DIRECTIONS",
    "ON_STOP",
    "PHASES",
    "SKIPPED",
    "SweepResult",
    "SweepResults",
    "SweepSettings",
    "frequency_grid",
    "radius_key",
    "sweep",
    "sweep_many",
    "track_coordinates",
]

"""slosh_core: nonlinear dynamics of a liquid-filled tank on a spring–damper mass (liquid–spacecraft system).

Pipeline: parameters → modes → coefficients → equations → integrators → analyses. Nothing here imports
Panel, HoloViews or Bokeh. Sweeps: ``from slosh_core.sweep import sweep`` (the name ``slosh_core.sweep`` is
the module, so the function is not re-exported here).
"""

from .equations import Model, ModelError, build_model, energy, mass_matrix
from .integrate import IntegrationError, SimulationResult, simulate
from .jobs import Cancelled, CancelToken
from .linear import LinearFrequencies, linear_frequencies
from .params import DEFAULT_MODES, PRESETS, SystemParams, preset
from .sweep import SweepResult, SweepResults, sweep_many

MODEL_VERSION = "1"
"""Changes whenever the numerics change, so that cached results of an older model are not reused."""

__all__ = [
    "DEFAULT_MODES",
    "MODEL_VERSION",
    "PRESETS",
    "IntegrationError",
    "LinearFrequencies",
    "Model",
    "ModelError",
    "SimulationResult",
    "SystemParams",
    "build_model",
    "energy",
    "linear_frequencies",
    "mass_matrix",
    "preset",
    "simulate",
    "sweep_many",
    "SweepResult",
    "SweepResults",
    "CancelToken",
    "Cancelled",
]

"""``RunRequest``: one validated simulation request (system, time span, step, initial conditions).

The state builds requests, the runners execute them off the event loop. A request is immutable, so a
worker never sees the user's later changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from slosh_core import SimulationResult, SystemParams, simulate

MAX_SAMPLES = 6000
"""Most samples a recompute run keeps (``record_every`` thins longer runs): enough to draw every period of
the slowest oscillation, few enough that the nine plots stay fast in the browser."""


@dataclass(frozen=True)
class RunRequest:
    """What to integrate: ``params`` from ``t = 0`` to ``t_end`` with RK4 step ``dt`` (nondimensional time)
    from ``initial`` (coordinate name → value in units of d, velocities zero)."""

    params: SystemParams
    t_end: float
    dt: float
    initial: dict[str, float] = field(default_factory=dict)

    @property
    def record_every(self) -> int:
        """Return the sampling stride that keeps at most :data:`MAX_SAMPLES` samples."""
        return max(1, math.ceil(round(self.t_end / self.dt) / MAX_SAMPLES))

    def simulate(self) -> SimulationResult:
        """Return the time history from the initial conditions (raises ``IntegrationError``/``ValueError``)."""
        return simulate(self.params, t_end=self.t_end, dt=self.dt, initial=dict(self.initial),
                        record_every=self.record_every)

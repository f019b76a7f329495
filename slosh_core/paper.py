"""The paper's data: every number slosh quotes from it, and the settings of its figures.

The reference paper studies a liquid-filled cylindrical tank on a spring–damper mass (its Systems A and B,
whose parameters are :data:`slosh_core.params.PRESETS`). What it reports, and how it ran its figures, is
collected here so that the CLI, the dashboard and the reproduction report (:mod:`slosh_core.reproduce`)
compare against, and default to, one copy. Nondimensional as in :mod:`slosh_core.params`: frequencies over
``sqrt(k/M)``, ``E_ex = F/(k d)`` in the paper's convention.
"""

from __future__ import annotations

from typing import NamedTuple

from .params import SystemParams, preset
from .sweeps.algorithm import SweepSettings, frequency_grid

TITLE = "Synchronous Hopf-Bifurcation and Damping Osmosis Phenomena of Liquid-Spacecraft Coupled System"
"""The reference paper's title."""

PUBLISHED = "American Institute of Aeronautics and Astronautics, 2000"
"""Where and when, as our copy's copyright line gives it ("Copyright © 2000 by the authors. Published by the
American Institute of Aeronautics and Astronautics"); the authors' names are not legible in it."""


class PrintedFrequencies(NamedTuple):
    """Undamped linear frequencies the paper prints: ``nu1`` the first sloshing mode's (an input of the
    model), ``nu_a``, ``nu_b`` the coupled system's below and above it."""

    nu1: float
    nu_a: float
    nu_b: float


LINEAR_FREQUENCIES: dict[str, PrintedFrequencies] = {
    "A": PrintedFrequencies(0.9024, 0.8428, 1.0101),
    "A-h/a=2": PrintedFrequencies(0.9024, 0.8428, 1.0101),
    "B": PrintedFrequencies(0.8495, 0.6617, 1.0384),
}
"""The printed frequencies per preset (``A-h/a=2`` is System A at the depth that reproduces them)."""

E_EX = 0.010
"""The excitation amplitude of the paper's examples 1–3 and of Figs. 2–9 and 11."""

BIFURCATION_POINTS = (0.8875, 0.9505)
"""System A at ``E_ex`` = :data:`E_EX`: the synchronous Hopf bifurcations of the nonplanar modes, the lower
supercritical, the upper subcritical; the planar response is unstable between them (Figs. 9, 10)."""

BIFURCATION_CRITICALITY = ("supercritical", "subcritical")
"""The criticality the paper gives :data:`BIFURCATION_POINTS`, in the same order."""

E_MIN = 0.0087
"""System A: the smallest ``E_ex`` at which nonplanar motion may appear (the tip of the Fig. 10 set)."""

FIG10_E_RANGE = (0.002, 0.015)
"""The ``E_ex`` range of our Fig. 10 set: the paper states the phenomenon up to ``E_ex = 0.015``; the lower
end lies well below :data:`E_MIN`."""

EXAMPLE_SEEDS = {"q2": 0.01, "q5": 0.001}
"""Initial nonplanar displacements (units of d) of the paper's examples 1 and 2; the rest starts at rest."""

SMALL_DAMPER, LARGE_DAMPER = 0.098, 0.15
"""System B's structural damping ratios ``ζ_xs``, ``ζ_xb`` in Fig. 11."""

FIG11_NU = (0.50, 1.30, 0.01)
"""The Fig. 11 frequencies ``(nu_from, nu_to, nu_step)``: ν_x = 0.50 … 1.30, step 0.01."""

FIG11_GRID = frequency_grid(*FIG11_NU)
"""The Fig. 11 frequency grid (81 points)."""

FIG11_SETTINGS = SweepSettings(t_per=2500.0, dt=0.5, direction="both")
"""The Fig. 11 sweeps: ``t`` = 0 … 2500 at each frequency, step 0.5, up and down."""


def fig11_params() -> list[SystemParams]:
    """Return the paper's Fig. 11 set: System B, baffle off/on × ``zeta_x`` :data:`SMALL_DAMPER` /
    :data:`LARGE_DAMPER` (``zeta_y`` alike)."""
    return [preset("B", baffle=b, zeta_x=z, zeta_y=z) for b in (False, True) for z in (SMALL_DAMPER, LARGE_DAMPER)]


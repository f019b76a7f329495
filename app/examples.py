"""Guided examples: the paper's examples 1–3 (system A) and the Fig. 11 study (system B), one click each.

Each example is a preset plus the state fields it sets, the view where its effect shows (the Simulation tab for
single runs, the Response tab for the damping-osmosis sweeps), and one or two sentences on what to watch and
why. The examples are the paper's, so they choose its mode set and truncation. Applying one switches to
recompute mode, so the run starts from the example's initial conditions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from slosh_core.paper import E_EX, LARGE_DAMPER, SMALL_DAMPER

from .coordinates import DEFAULT_MODE_SET
from .session import AppSession
from .state import ALL_INITIAL_FIELDS, AppState, seed_values

SEED_FIELDS = {field: value for field, value in seed_values(DEFAULT_MODE_SET).items() if value}
"""The paper's small nonplanar seeds (:data:`app.state.SEEDS`) as the state fields they set."""

_REST = dict.fromkeys(ALL_INITIAL_FIELDS, 0.0)


@dataclass(frozen=True)
class GuidedExample:
    """A named set of choices: ``preset`` first, then ``settings`` (AppState fields), what to look for, the tab
    ``view`` that shows it and, for a Response study, its comparison ``compare`` (a key of
    :data:`app.analyses.COMPARISONS`)."""

    title: str
    preset: str
    settings: dict = field(default_factory=dict)
    look_for: str = ""
    view: str = "Simulation"
    compare: str | None = None


def _system_a(nu_x: float, initial: dict) -> dict:
    return {"nu_x": nu_x, "E_ex": E_EX, "baffle": False, "mode_set": DEFAULT_MODE_SET, "truncation": "nm",
            "dt": 0.1, "t_end": 600, **_REST, **initial}


def _system_b(nu_x: float, baffle: bool, zeta_x: float) -> dict:
    return {"nu_x": nu_x, "E_ex": E_EX, "baffle": baffle, "zeta_x": zeta_x, "mode_set": DEFAULT_MODE_SET,
            "truncation": "nm", "dt": 0.5, "t_end": 2500, **_REST, **SEED_FIELDS}


EXAMPLES: tuple[GuidedExample, ...] = (
    GuidedExample(
        "Example 1: A, ν_x = 0.80", "A", _system_a(0.80, SEED_FIELDS),
        "The nonplanar seeds q2 and q5 die out: the planar response is stable and the (q2, dq2/dt) portrait "
        "spirals into a focus at the origin."),
    GuidedExample(
        "Example 2: A, ν_x = 0.90", "A", _system_a(0.90, SEED_FIELDS),
        "The same seeds now grow, q2 and q5 together, and settle on a nonplanar (swirling) limit cycle: "
        "the synchronous Hopf bifurcation has happened between 0.80 and 0.90."),
    GuidedExample(
        "Example 3: A, ν_x = 0.90, at rest", "A", _system_a(0.90, {}),
        "Without a seed q2 and q5 stay exactly zero: the planar solution still exists at 0.90, but it is "
        "unstable, as example 2 shows."),
    GuidedExample(
        "Fig. 11: B at ν_x = 0.85 ≈ ν1, no baffle", "B", _system_b(0.85, False, SMALL_DAMPER),
        "X nearly stands still, the liquid acting as a tuned absorber, while the sloshing is large and "
        "turns nonplanar (q2 grows). Compare the tail maxima with the next example."),
    GuidedExample(
        "Fig. 11: B at ν_x = 0.85, with baffle", "B", _system_b(0.85, True, SMALL_DAMPER),
        "The baffle suppresses the nonplanar sloshing, yet X grows: near the sloshing frequency the baffle's "
        "damping acts on the structure like negative damping. This is the paper's damping osmosis."),
    GuidedExample(
        "Fig. 11: B at ν_x = 0.66 ≈ ν_a, no baffle", "B", _system_b(0.66, False, SMALL_DAMPER),
        "Near the lower coupled frequency the structure and the liquid move together with large amplitude."),
    GuidedExample(
        "Fig. 11: B at ν_x = 0.66, with baffle", "B", _system_b(0.66, True, SMALL_DAMPER),
        "Here the baffle lowers X as well: away from the sloshing frequency its damping passes through the "
        "liquid to the structure."),
    GuidedExample(
        "Fig. 11: B at ν_x = 0.66, large damper ζ_x = 0.15", "B", _system_b(0.66, False, LARGE_DAMPER),
        "Compared with the small damper, both X and the sloshing are lower: the structure's damping "
        "permeates through the liquid."),
    GuidedExample(
        "Damping osmosis: B's sweeps, baffle and damper (Fig. 11)", "B", _system_b(0.85, False, SMALL_DAMPER),
        "Four up and down sweeps of max |X| over ν_x: with the baffle the peak near ν1 ≈ 0.85 rises while the "
        "side peaks fall, and the large damper lowers every curve. Damping reaches the structure through the "
        "liquid, and near the sloshing frequency the baffle's acts against it.",
        view="Response", compare="fig11"),
)


def apply_example(state: AppState, example: GuidedExample) -> None:
    """Set ``state`` to ``example`` in recompute mode (the preset first, so the settings override it)."""
    state.mode = "recompute"
    state.preset = example.preset
    state.param.update(**example.settings)


def run_example(session: AppSession, example: GuidedExample) -> None:
    """Apply ``example`` to the session's state (and its comparison to the Response tab), say what to watch
    (``session.lesson``) and open the tab that shows it."""
    apply_example(session.state, example)
    if example.compare is not None:
        session.response.compare = example.compare
    session.lesson = f"**{example.title}.** {example.look_for}"
    session.open_view(example.view)

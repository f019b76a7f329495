"""``AppState``: the one ``param.Parameterized`` holding the user's choices, with bounds and docs.

Units as in :class:`slosh_core.SystemParams`: tank diameter ``d``, depth ``h`` and the baffle's ``w``, ``D``
in cm; everything else nondimensional (mass ``M``, length ``d``, time ``sqrt(M/k)``). The declared bounds
are the first validation; :class:`~slosh_core.SystemParams` validates the combinations (``w < a``,
``D ≤ h`` …) and its message is what the page shows. No Panel import: the state works in scripts and tests.
"""

from __future__ import annotations

import math
from decimal import Decimal

import param

from slosh_core import PRESETS, SystemParams
from slosh_core.params import BAFFLE_FORMULA_NAMES, MODE_SETS, TRUNCATION_NAMES, Mode

from .coordinates import DEFAULT_MODE_SET, STRUCTURE_DOF, dof_names_of, mode_coordinates, nonplanar_coordinates
from .labels import mode_role
from .request import RunRequest

CUSTOM = "custom"
PRESET_NAMES = (*PRESETS, CUSTOM)

def extended_zeta(zeta: tuple[float, ...], n: int) -> tuple[float, ...]:
    """Return ``n`` modal damping ratios: ``zeta``'s, the modes beyond them damped like its last (as the CLI's
    ``--modes``)."""
    return tuple(zeta[:n]) + (zeta[-1],) * max(0, n - len(zeta))


_LARGEST = max(MODE_SETS, key=lambda name: len(MODE_SETS[name]))
ALL_DOF_NAMES = dof_names_of(_LARGEST)
"""Coordinates of the largest mode set's model: the state holds an initial condition for each."""
MAX_MODES = len(MODE_SETS[_LARGEST])

ALL_ZETA_FIELDS = tuple(f"zeta{i}" for i in range(1, MAX_MODES + 1))
ALL_INITIAL_FIELDS = tuple(f"init_{name}" for name in ALL_DOF_NAMES)
MODAL_FIELDS = (*ALL_ZETA_FIELDS, *ALL_INITIAL_FIELDS)
"""Fields one per mode or coordinate: a run uses (and the URL carries) those of the chosen mode set only."""


def zeta_fields(mode_set: str) -> tuple[str, ...]:
    """Return the modal damping fields of ``mode_set``'s modes, in their order."""
    return ALL_ZETA_FIELDS[:len(MODE_SETS[mode_set])]


def initial_fields(mode_set: str) -> tuple[str, ...]:
    """Return the initial-condition fields of ``mode_set``'s coordinates, in their order."""
    return tuple(f"init_{name}" for name in dof_names_of(mode_set))


def modal_fields(mode_set: str) -> tuple[str, ...]:
    """Return the :data:`MODAL_FIELDS` that ``mode_set`` uses."""
    return (*zeta_fields(mode_set), *initial_fields(mode_set))


SEEDS = {(1, 1, "sin"): 0.01, (2, 1, "sin"): 0.001}
"""The paper's small nonplanar seeds by mode (q2 = 0.01, q5 = 0.001 in its examples); other coordinates start at rest."""


def seed_values(mode_set: str) -> dict[str, float]:
    """Return the initial-condition fields of ``mode_set`` set to the paper's :data:`SEEDS`, the others 0."""
    names = dof_names_of(mode_set)
    modes = mode_coordinates(names, MODE_SETS[mode_set])
    return {f"init_{name}": SEEDS.get(modes.get(name), 0.0) for name in names}


NON_MODAL_PRESET_FIELDS = ("d", "h", "B0", "mu", "nu1", "zeta_x", "baffle_w", "baffle_D")
PRESET_FIELDS = (*NON_MODAL_PRESET_FIELDS, *ALL_ZETA_FIELDS)
"""What a preset fixes: the tank, the liquid and the structure (the paper's systems A and B; the damping of modes
beyond its five as its last). The excitation, baffle on/off, model options and run settings stay the user's."""

SYSTEM_FIELDS = (*PRESET_FIELDS, "nu_x", "E_ex", "baffle", "baffle_formula", "truncation", "mode_set")
"""Every field that enters :class:`~slosh_core.SystemParams`."""

RUN_FIELDS = ("t_end", "dt", *ALL_INITIAL_FIELDS)
INPUT_FIELDS = (*SYSTEM_FIELDS, *RUN_FIELDS)
"""Every field a simulation depends on; these (of :data:`MODAL_FIELDS` the mode set's only) travel in the URL."""

STEP_SIZES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0)
"""Offered RK4 steps: each divides every whole ``t_end``, so a run always has whole steps."""


def preset_fields(mode_set: str) -> tuple[str, ...]:
    """Return the :data:`PRESET_FIELDS` a system of ``mode_set`` uses."""
    return (*NON_MODAL_PRESET_FIELDS, *zeta_fields(mode_set))


def preset_values(name: str) -> dict:
    """Return the state's :data:`PRESET_FIELDS` values of preset ``name``."""
    p = PRESETS[name]
    values = {f: getattr(p, f) for f in NON_MODAL_PRESET_FIELDS}
    values.update(zip(ALL_ZETA_FIELDS, extended_zeta(p.zeta, MAX_MODES)))
    return values


def matching_preset(values: dict, mode_set: str = DEFAULT_MODE_SET) -> str:
    """Return the name of the preset whose fields (those of ``mode_set``) equal ``values``, else ``'custom'``."""
    used = preset_fields(mode_set)
    for name in PRESETS:
        preset = preset_values(name)
        if all(_same(values[f], preset[f]) for f in used):
            return name
    return CUSTOM


def _same(a: float, b: float) -> bool:
    """Equal up to the rounding noise a browser slider adds (0.098 arriving as 0.09800000000000001)."""
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def system_params_from(values: dict) -> SystemParams:
    """Return the validated ``SystemParams`` of the state's field ``values`` (raises ``ValueError``).

    The dashboard keeps Y ≡ 0; ζ_y follows ζ_x, as in the paper's symmetric systems.
    """
    mode_set = values["mode_set"]
    fields = {f: values[f] for f in SYSTEM_FIELDS if f not in ALL_ZETA_FIELDS and f != "mode_set"}
    return SystemParams(zeta=tuple(values[f] for f in zeta_fields(mode_set)), zeta_y=values["zeta_x"],
                        modes=MODE_SETS[mode_set], **fields)


_A = preset_values("A")
_DEFAULTS = SystemParams()


class NameSelector(param.Selector):
    """A selector of names that reads a name back from the URL: Panel parses a link's ``mode_set=8`` as the
    number 8, which names the mode set ``'8'``."""

    @classmethod
    def deserialize(cls, value):
        return value if value is None else str(value)


def step_decimals(step: float) -> int:
    """Return the number of decimals of ``step`` as written (0.0025: 4, 0.05: 2, 1.0: 0)."""
    return max(0, -Decimal(repr(step)).normalize().as_tuple().exponent)


class Stepped(param.Number):
    """A number kept to the decimals of its ``step`` (a slider's): a browser slider sends 0.8 + 2 × 0.0025 back as
    0.8050000000000002, and that noise would otherwise reach the model, the summaries and the page's URL."""

    def __set__(self, obj, val):
        if isinstance(val, float) and self.step:
            val = round(val, step_decimals(self.step))
        super().__set__(obj, val)


def _ratio(default, label, doc, bounds=(0.0, 1.0), **kw):
    return param.Number(default, bounds=bounds, label=label, doc=doc, **kw)


DEFAULT_BAFFLE = (PRESETS["B"].baffle_w / (PRESETS["B"].d / 2), PRESETS["B"].baffle_D / (PRESETS["B"].d / 2))
"""The paper's ring (system B's w = 1.35 cm, D = 1.50 cm) as fractions w/a and D/a of the tank radius."""


def default_baffle(d: float, h: float, step: float = 0.05) -> dict[str, float]:
    """Return ``baffle_w``, ``baffle_D`` (cm) of the paper's ring scaled to a tank of diameter ``d`` and depth ``h``
    (cm), rounded to ``step`` but at least one step wide (and at most ``h`` deep): what ticking the baffle on a
    system without one (w = 0, as systems A) installs."""
    a = d / 2
    digits = step_decimals(step)
    w = max(step, round(round(DEFAULT_BAFFLE[0] * a / step) * step, digits))
    depth = min(h, max(step, round(round(DEFAULT_BAFFLE[1] * a / step) * step, digits)))
    return {"baffle_w": min(w, largest_below(a, step)), "baffle_D": depth}


def largest_below(limit: float, step: float) -> float:
    """Return the largest multiple of ``step`` strictly below ``limit`` (the widest baffle the model admits,
    ``w < a``, on a slider of that step)."""
    return round((math.ceil(round(limit / step, 9)) - 1) * step, step_decimals(step))


def _shared_role(name: str) -> str:
    """Return `` (role)`` of coordinate ``name`` if it is the same mode in every mode set that has it, else ''."""
    modes = {mode_coordinates(dof_names_of(s), m).get(name) for s, m in MODE_SETS.items()} - {None}
    return f" ({mode_role(modes.pop())})" if len(modes) == 1 else ""


def _modal_parameters() -> dict[str, param.Parameter]:
    """Return a damping ratio per mode and an initial condition per coordinate of the largest mode set."""
    seeds = seed_values(DEFAULT_MODE_SET)
    modes = mode_coordinates(ALL_DOF_NAMES, MODE_SETS[_LARGEST])
    out: dict[str, param.Parameter] = {}
    for i, (field, name) in enumerate(zip(ALL_ZETA_FIELDS, modes), 1):
        out[field] = _ratio(_A[field], f"ζ{i}", f"Modal damping ratio of {name}{_shared_role(name)}.", bounds=(0.0, 0.5))
    for field, name in zip(ALL_INITIAL_FIELDS, ALL_DOF_NAMES):
        what = "structure displacement" if name in STRUCTURE_DOF else f"value of {name}{_shared_role(name)}"
        out[field] = param.Number(seeds.get(field, 0.0), bounds=(-0.5, 0.5), label=f"{name}(0)",
                                  doc=f"Initial {what}, in units of d.")
    return out


ModalInputs = type("ModalInputs", (param.Parameterized,), {
    "__module__": __name__, **_modal_parameters(),
    "__doc__": "The damping ratio of every mode and the initial condition of every coordinate a mode set can "
               "have (generated from the mode sets: declaring them one by one would repeat the registry)."})


class AppState(ModalInputs):
    """The user's choices: preset, excitation, baffle, damping, advanced model inputs and run settings.

    Choosing a preset sets :data:`PRESET_FIELDS`; changing one of them afterwards switches ``preset`` to
    the preset the values now match, or to ``'custom'`` (an edit that keeps them equal to the preset keeps
    its name). The modal damping ratios and initial conditions a run uses are those of ``mode_set``'s modes
    and coordinates (:meth:`dof_names`); the others keep their values for when a larger set is chosen.
    """

    preset = param.Selector(objects=list(PRESET_NAMES), default="A", label="Preset",
                            doc="The paper's system A (h = 3.0 cm as printed), A with h/a = 2, system B, or custom.")

    # excitation and the main knobs
    nu_x = Stepped(0.9, bounds=(0.2, 2.0), step=0.0025, label="ν_x", doc="Excitation frequency over sqrt(k/M).")
    E_ex = Stepped(0.010, bounds=(0.0, 0.05), step=0.0005, label="E_ex", doc="Excitation amplitude F_ex/(k d).")
    baffle = param.Boolean(False, label="Ring baffle", doc="Install the Miles ring baffle (damps every sloshing mode).")
    baffle_w = Stepped(_A["baffle_w"], bounds=(0.0, 50.0), step=0.05, label="Baffle width w (cm)",
                            doc="Ring width; must be below the tank radius a = d/2.")
    baffle_D = Stepped(_A["baffle_D"], bounds=(0.0, 100.0), step=0.05, label="Baffle depth D (cm)",
                            doc="Ring depth below the mean free surface; at most the liquid depth h.")
    zeta_x = Stepped(_A["zeta_x"], bounds=(0.0, 1.0), step=0.002, label="ζ_x",
                     doc="Damping ratio of the spring–damper structure.")

    # advanced: tank, liquid, model
    mu = param.Number(_A["mu"], bounds=(0.001, 10.0), label="μ", doc="Liquid mass over the dry mass, m_L/M.")
    nu1 = param.Number(_A["nu1"], bounds=(0.05, 5.0), label="ν1", doc="First sloshing frequency over sqrt(k/M).")
    B0 = param.Number(_A["B0"], bounds=(1.0, 1e6), label="B0", doc="Bond number ρ g a²/σ (large: no surface tension).")
    h = param.Number(_A["h"], bounds=(0.01, 1000.0), label="h (cm)", doc="Mean liquid depth.")
    d = param.Number(_A["d"], bounds=(0.01, 1000.0), label="d (cm)", doc="Tank diameter.")
    mode_set = NameSelector(objects=list(MODE_SETS), default=DEFAULT_MODE_SET, label="Modes",
                              doc="Which sloshing modes the model has: the paper's five, or a larger set (more "
                                  "coordinates, slower runs).")
    truncation = param.Selector(objects=list(TRUNCATION_NAMES), default=_DEFAULTS.truncation, label="Truncation",
                                doc="'nm': the paper's Narimanov–Moiseev ordering; 'full': all second-order terms.")
    baffle_formula = param.Selector(objects=list(BAFFLE_FORMULA_NAMES), default=_DEFAULTS.baffle_formula,
                                    label="Miles formula",
                                    doc="'paper': log decrement of Eq. 18; 'handbook': Miles' damping-ratio form.")

    # run settings
    t_end = param.Integer(600, bounds=(10, 20000), label="t_end", doc="End of a recompute run (nondimensional time).")
    dt = param.Selector(objects=list(STEP_SIZES), default=0.1, label="RK4 step dt", doc="Fixed integration step.")

    # how the page runs
    mode = param.Selector(objects=["recompute", "run live"], default="recompute", label="Mode",
                          doc="'recompute': integrate from the initial conditions after each change; "
                              "'run live': a running simulation that follows the knobs.")
    speed = param.Number(20.0, bounds=(1.0, 200.0), label="Speed (time units / s)",
                         doc="How much nondimensional time the live simulation advances per second.")

    def values(self) -> dict:
        """Return the current values of :data:`INPUT_FIELDS`."""
        return {f: getattr(self, f) for f in INPUT_FIELDS}

    def system_params(self) -> SystemParams:
        """Return the validated :class:`~slosh_core.SystemParams` (raises ``ValueError`` with a readable message)."""
        return system_params_from(self.values())

    def dof_names(self) -> tuple[str, ...]:
        """Return the coordinates of the chosen mode set's model (:func:`dof_names_of`)."""
        return dof_names_of(self.mode_set)

    def modes(self) -> tuple[Mode, ...]:
        """Return the chosen mode set's modes."""
        return MODE_SETS[self.mode_set]

    def nonplanar(self) -> tuple[str, ...]:
        """Return the coordinates of the chosen mode set's nonplanar (sin) modes."""
        return nonplanar_coordinates(self.dof_names(), self.modes())

    def initial(self) -> dict[str, float]:
        """Return the initial conditions as ``{coordinate: value}`` (velocities zero)."""
        return {name: float(getattr(self, f"init_{name}")) for name in self.dof_names()}

    def run_request(self) -> RunRequest:
        """Return the :class:`RunRequest` of the current choices (raises ``ValueError`` if they are invalid)."""
        return RunRequest(self.system_params(), float(self.t_end), float(self.dt), self.initial())

    @param.depends(*INPUT_FIELDS)
    def problem(self) -> str:
        """Return why the current choices cannot be simulated, or ``''``."""
        try:
            self.system_params()
        except ValueError as exc:
            return str(exc)
        return ""

    def __init__(self, **params):
        super().__init__(**params)
        self.follow_tank(self.d, self.h)

    def follow_tank(self, d: float, h: float) -> None:
        """Bound the baffle to the tank ``d``, ``h`` (cm) as the model does: ``w < a = d/2`` (the largest
        multiple of the slider's step below ``a``) and ``D ≤ h``. The state itself refuses a wider ring, so a
        crafted message cannot set what the slider does not offer; the current values are not checked (an edit
        of ``d`` below the ring's width gives the model's message)."""
        self.param.baffle_w.bounds = (0.0, largest_below(d / 2, self.param.baffle_w.step))
        self.param.baffle_D.bounds = (0.0, float(h))

    @param.depends("d", "h", watch=True)
    def _follow_tank(self) -> None:
        self.follow_tank(self.d, self.h)

    @param.depends("preset", watch=True)
    def _apply_preset(self) -> None:
        if self.preset != CUSTOM:
            values = preset_values(self.preset)
            self.follow_tank(values["d"], values["h"])  # the preset's ring is checked against its own tank
            self.param.update(**values)

    @param.depends("baffle", watch=True)
    def _install_default_baffle(self) -> None:
        """Ticking the baffle on a system without one (w = 0) installs :func:`default_baffle`: a ring of width 0
        would damp nothing, and every comparison with it would repeat the baffle-less curves."""
        if self.baffle and self.baffle_w == 0:
            self.param.update(**default_baffle(self.d, self.h, self.param.baffle_w.step))

    @param.depends(*PRESET_FIELDS, "mode_set", watch=True)
    def _follow_preset(self) -> None:
        match = matching_preset(self.values(), self.mode_set)
        if match != self.preset:
            self.preset = match

"""``AppState``: the one ``param.Parameterized`` holding the user's choices, with bounds and docs.

Units as in :class:`slosh_core.SystemParams`: tank diameter ``d``, depth ``h`` and the baffle's ``w``, ``D``
in cm; everything else nondimensional (mass ``M``, length ``d``, time ``sqrt(M/k)``). The declared bounds
are the first validation; :class:`~slosh_core.SystemParams` validates the combinations (``w < a``,
``D ≤ h`` …) and its message is what the page shows. No Panel import: the state works in scripts and tests.
"""

from __future__ import annotations

import math

import param

from slosh_core import PRESETS, SystemParams

from .request import RunRequest

CUSTOM = "custom"
PRESET_NAMES = (*PRESETS, CUSTOM)

DOF_NAMES = ("X", "q1", "q2", "q3", "q4", "q5")
"""Coordinates of the paper's 6-DOF model (Y ≡ 0), the only variant the dashboard offers."""

ZETA_FIELDS = tuple(f"zeta{i}" for i in range(1, 6))
INITIAL_FIELDS = tuple(f"init_{name}" for name in DOF_NAMES)

PRESET_FIELDS = ("d", "h", "B0", "mu", "nu1", *ZETA_FIELDS, "zeta_x", "baffle_w", "baffle_D")
"""What a preset fixes: the tank, the liquid and the structure (the paper's systems A and B). The
excitation, baffle on/off, model options and run settings stay the user's when a preset is chosen."""

SYSTEM_FIELDS = (*PRESET_FIELDS, "nu_x", "E_ex", "baffle", "baffle_formula", "truncation")
"""Every field that enters :class:`~slosh_core.SystemParams`."""

RUN_FIELDS = ("t_end", "dt", *INITIAL_FIELDS)
INPUT_FIELDS = (*SYSTEM_FIELDS, *RUN_FIELDS)
"""Every field a simulation depends on; these also travel in the page's URL."""

STEP_SIZES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0)
"""Offered RK4 steps: each divides every whole ``t_end``, so a run always has whole steps."""


def preset_values(name: str) -> dict:
    """Return the state's :data:`PRESET_FIELDS` values of preset ``name``."""
    p = PRESETS[name]
    values = {f: getattr(p, f) for f in PRESET_FIELDS if f not in ZETA_FIELDS}
    values.update(zip(ZETA_FIELDS, p.zeta))
    return values


def matching_preset(values: dict) -> str:
    """Return the name of the preset whose :data:`PRESET_FIELDS` equal ``values``, else ``'custom'``."""
    for name in PRESETS:
        if all(_same(values[f], v) for f, v in preset_values(name).items()):
            return name
    return CUSTOM


def _same(a: float, b: float) -> bool:
    """Equal up to the rounding noise a browser slider adds (0.098 arriving as 0.09800000000000001)."""
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def system_params_from(values: dict) -> SystemParams:
    """Return the validated ``SystemParams`` of the state's field ``values`` (raises ``ValueError``).

    The dashboard keeps Y ≡ 0; ζ_y follows ζ_x, as in the paper's symmetric systems.
    """
    fields = {f: values[f] for f in SYSTEM_FIELDS if f not in ZETA_FIELDS}
    return SystemParams(zeta=tuple(values[f] for f in ZETA_FIELDS), zeta_y=values["zeta_x"], **fields)


_A = preset_values("A")


def _ratio(default, label, doc, bounds=(0.0, 1.0), **kw):
    return param.Number(default, bounds=bounds, label=label, doc=doc, **kw)


class AppState(param.Parameterized):
    """The user's choices: preset, excitation, baffle, damping, advanced model inputs and run settings.

    Choosing a preset sets :data:`PRESET_FIELDS`; changing one of them afterwards switches ``preset`` to
    the preset the values now match, or to ``'custom'`` (an edit that keeps them equal to the preset keeps
    its name).
    """

    preset = param.Selector(objects=list(PRESET_NAMES), default="A", label="Preset",
                            doc="The paper's system A (h = 3.0 cm as printed), A with h/a = 2, system B, or custom.")

    # excitation and the main knobs
    nu_x = param.Number(0.9, bounds=(0.2, 2.0), label="ν_x", doc="Excitation frequency over sqrt(k/M).")
    E_ex = param.Number(0.010, bounds=(0.0, 0.05), label="E_ex", doc="Excitation amplitude F_ex/(k d).")
    baffle = param.Boolean(False, label="Ring baffle", doc="Install the Miles ring baffle (damps every sloshing mode).")
    baffle_w = param.Number(_A["baffle_w"], bounds=(0.0, 50.0), label="Baffle width w (cm)",
                            doc="Ring width; must be below the tank radius a = d/2.")
    baffle_D = param.Number(_A["baffle_D"], bounds=(0.0, 100.0), label="Baffle depth D (cm)",
                            doc="Ring depth below the mean free surface; at most the liquid depth h.")
    zeta_x = _ratio(_A["zeta_x"], "ζ_x", "Damping ratio of the spring–damper structure.")

    # advanced: tank, liquid, model
    mu = param.Number(_A["mu"], bounds=(0.001, 10.0), label="μ", doc="Liquid mass over the dry mass, m_L/M.")
    nu1 = param.Number(_A["nu1"], bounds=(0.05, 5.0), label="ν1", doc="First sloshing frequency over sqrt(k/M).")
    zeta1 = _ratio(_A["zeta1"], "ζ1", "Modal damping ratio of q1 (planar primary).", bounds=(0.0, 0.5))
    zeta2 = _ratio(_A["zeta2"], "ζ2", "Modal damping ratio of q2 (nonplanar primary).", bounds=(0.0, 0.5))
    zeta3 = _ratio(_A["zeta3"], "ζ3", "Modal damping ratio of q3 (axisymmetric).", bounds=(0.0, 0.5))
    zeta4 = _ratio(_A["zeta4"], "ζ4", "Modal damping ratio of q4 (planar secondary).", bounds=(0.0, 0.5))
    zeta5 = _ratio(_A["zeta5"], "ζ5", "Modal damping ratio of q5 (nonplanar secondary).", bounds=(0.0, 0.5))
    B0 = param.Number(_A["B0"], bounds=(1.0, 1e6), label="B0", doc="Bond number ρ g a²/σ (large: no surface tension).")
    h = param.Number(_A["h"], bounds=(0.01, 1000.0), label="h (cm)", doc="Mean liquid depth.")
    d = param.Number(_A["d"], bounds=(0.01, 1000.0), label="d (cm)", doc="Tank diameter.")
    truncation = param.Selector(objects=["nm", "full"], default="nm", label="Truncation",
                                doc="'nm': the paper's Narimanov–Moiseev ordering; 'full': all second-order terms.")
    baffle_formula = param.Selector(objects=["paper", "handbook"], default="paper", label="Miles formula",
                                    doc="'paper': log decrement of Eq. 18; 'handbook': Miles' damping-ratio form.")

    # run settings
    t_end = param.Integer(600, bounds=(10, 20000), label="t_end", doc="End of a recompute run (nondimensional time).")
    dt = param.Selector(objects=list(STEP_SIZES), default=0.1, label="RK4 step dt", doc="Fixed integration step.")
    init_X = param.Number(0.0, bounds=(-0.5, 0.5), label="X(0)", doc="Initial structure displacement (units of d).")
    init_q1 = param.Number(0.0, bounds=(-0.5, 0.5), label="q1(0)", doc="Initial planar primary mode (units of d).")
    init_q2 = param.Number(0.01, bounds=(-0.5, 0.5), label="q2(0)", doc="Initial nonplanar primary seed (units of d).")
    init_q3 = param.Number(0.0, bounds=(-0.5, 0.5), label="q3(0)", doc="Initial axisymmetric mode (units of d).")
    init_q4 = param.Number(0.0, bounds=(-0.5, 0.5), label="q4(0)", doc="Initial planar secondary mode (units of d).")
    init_q5 = param.Number(0.001, bounds=(-0.5, 0.5), label="q5(0)", doc="Initial nonplanar secondary seed (units of d).")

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

    def initial(self) -> dict[str, float]:
        """Return the initial conditions as ``{coordinate: value}`` (velocities zero)."""
        return {name: float(getattr(self, f"init_{name}")) for name in DOF_NAMES}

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

    @param.depends("preset", watch=True)
    def _apply_preset(self) -> None:
        if self.preset != CUSTOM:
            self.param.update(**preset_values(self.preset))

    @param.depends(*PRESET_FIELDS, watch=True)
    def _follow_preset(self) -> None:
        match = matching_preset(self.values())
        if match != self.preset:
            self.preset = match

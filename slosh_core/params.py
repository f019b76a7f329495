"""Frozen, validated parameters of the liquid–spacecraft coupled system; the paper's presets.

Units and conventions (docs/model.md §2): lengths ``d`` (tank diameter), ``h`` (mean liquid depth) and the
baffle's ``baffle_w`` (ring width) and ``baffle_D`` (ring depth below the mean free surface) are in cm,
as printed in the paper; only their ratios enter the nondimensional model. Everything else is
nondimensional with mass ``M`` (tank + dry mass), length ``d`` and time ``sqrt(M/k)``:
``mu = m_L/M``, ``nu1 = omega_1/sqrt(k/M)``, ``E_ex = F_ex/(k d)``, ``nu_x`` the excitation frequency.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

Mode = tuple[int, int, str]
"""A sloshing mode ``(m, radial index n >= 1, 'cos' | 'sin')``: ``J_m(k_mn r) cos(m θ)`` or ``sin(m θ)``."""

DEFAULT_MODES: tuple[Mode, ...] = ((1, 1, "cos"), (1, 1, "sin"), (0, 1, "cos"), (2, 1, "cos"), (2, 1, "sin"))
"""The paper's Table 1: planar and nonplanar primary, axisymmetric, planar and nonplanar secondary."""

MODE_SETS: dict[str, tuple[Mode, ...]] = {
    "paper-5": DEFAULT_MODES,
    "8": DEFAULT_MODES + ((1, 2, "cos"), (1, 2, "sin"), (0, 2, "cos")),
    "12": DEFAULT_MODES + ((1, 2, "cos"), (1, 2, "sin"), (0, 2, "cos"), (3, 1, "cos"), (3, 1, "sin"),
                           (2, 2, "cos"), (2, 2, "sin")),
}
"""Named mode sets that the CLI (``--mode-set``) and the app offer: the paper's five, then the next
radial m = 1 pair and m = 0 mode (8), then the m = 3 pair and the second m = 2 pair (12). Any other
tuple of modes is accepted by :class:`SystemParams` too."""

TRUNCATION_NAMES = ("nm", "full")
"""Names of the truncations, the keys of :data:`slosh_core.coefficients.TRUNCATIONS` (which implements them)."""

BAFFLE_FORMULA_NAMES = ("paper", "handbook")
"""Names of the Miles formulas, the keys of :data:`slosh_core.baffle.BAFFLE_FORMULAS` (which implements them).

The names of these two registries live here, not the registries themselves: this module is the bottom of
the import graph (coefficients.py and baffle.py import it) and stays light, so it validates
:class:`SystemParams` against plain names. The CLI lists its choices from the registries; the app, which builds
its widgets without importing the numerics, from these names. Tests check that each registry's keys equal its
names here."""


def _check_range(name: str, value, lo=None, hi=None, lo_open=False, hi_open=False) -> None:
    """Raise ``ValueError`` naming ``name``, ``value`` and the allowed range unless lo (<|<=) value (<|<=) hi."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise ValueError(f"{name} = {value!r} is not allowed: it must be a finite number in {left}{lo_s}, {hi_s}{right}")


@dataclass(frozen=True)
class SystemParams:
    """All inputs of one coupled system, validated on construction; use :func:`dataclasses.replace` for variants.

    Geometry (cm): ``d`` diameter, ``h`` depth. ``B0 = ρ g a²/σ`` Bond number (``math.inf`` turns surface
    tension off). ``mu`` liquid/dry mass ratio, ``nu1`` first sloshing frequency over ``sqrt(k/M)``.
    ``zeta``: modal damping ratios, one per mode of ``modes``; ``zeta_x``, ``zeta_y`` structural damping
    ratios. Baffle (Miles ring, docs/model.md §10): ``baffle`` on/off, width ``baffle_w`` and depth ``baffle_D``
    (cm), ``baffle_formula`` ``'paper'`` (log decrement, Eq. 18) or ``'handbook'`` (damping ratio).
    Excitation: ``E_ex cos(nu_x t)`` on X and ``E_ey cos(nu_x t)`` on Y. Model options: ``truncation``
    ``'nm'`` (Narimanov–Moiseev, default) or ``'full'`` second order; ``y_free`` True for 7 DOF (Y free),
    False for the paper's ``Y ≡ 0`` (6 DOF).
    """

    d: float = 3.1
    h: float = 3.0
    B0: float = 66.0
    mu: float = 0.16
    nu1: float = 0.9024
    zeta: tuple[float, ...] = (0.0348, 0.0348, 0.035, 0.035, 0.035)
    zeta_x: float = 0.05
    zeta_y: float = 0.05
    baffle: bool = False
    baffle_w: float = 0.0
    baffle_D: float = 0.0
    baffle_formula: str = "paper"
    E_ex: float = 0.010
    E_ey: float = 0.0
    nu_x: float = 0.9
    truncation: str = "nm"
    y_free: bool = False
    modes: tuple[Mode, ...] = field(default=DEFAULT_MODES)

    def __post_init__(self) -> None:
        object.__setattr__(self, "zeta", tuple(float(z) for z in self.zeta))
        object.__setattr__(self, "modes", tuple((int(m), int(n), str(cs)) for m, n, cs in self.modes))
        _check_range("d", self.d, 0.0, None, lo_open=True)
        _check_range("h", self.h, 0.0, None, lo_open=True)
        if not (isinstance(self.B0, (int, float)) and self.B0 > 0 and not math.isnan(self.B0)):
            raise ValueError(f"B0 = {self.B0!r} is not allowed: the Bond number must be > 0 (inf: no surface tension)")
        _check_range("mu", self.mu, 0.0, None, lo_open=True)
        _check_range("nu1", self.nu1, 0.0, None, lo_open=True)
        if len(self.zeta) != len(self.modes):
            raise ValueError(f"zeta has {len(self.zeta)} entries but there are {len(self.modes)} modes: give one per mode")
        for i, z in enumerate(self.zeta):
            _check_range(f"zeta{i + 1}", z, 0.0, 1.0)
        _check_range("zeta_x", self.zeta_x, 0.0, 10.0)
        _check_range("zeta_y", self.zeta_y, 0.0, 10.0)
        a = self.d / 2
        _check_range("baffle_w", self.baffle_w, 0.0, a, hi_open=True)
        _check_range("baffle_D", self.baffle_D, 0.0, self.h)
        if self.baffle_formula not in BAFFLE_FORMULA_NAMES:
            raise ValueError(f"baffle_formula = {self.baffle_formula!r} is not allowed: use one of {BAFFLE_FORMULA_NAMES}")
        _check_range("E_ex", self.E_ex, 0.0, 1.0)
        _check_range("E_ey", self.E_ey, 0.0, 1.0)
        _check_range("nu_x", self.nu_x, 0.0, 20.0, lo_open=True)
        if self.truncation not in TRUNCATION_NAMES:
            raise ValueError(f"truncation = {self.truncation!r} is not allowed: use one of {TRUNCATION_NAMES}")
        if not self.modes:
            raise ValueError("modes is empty: give at least the mode (1, 1, 'cos')")
        for mode in self.modes:
            m, n, cs = mode
            if m < 0 or n < 1 or cs not in ("cos", "sin") or (m == 0 and cs == "sin"):
                raise ValueError(f"mode {mode!r} is not allowed: need m >= 0, n >= 1, 'cos'|'sin' (no sin for m = 0)")
        if len(set(self.modes)) != len(self.modes):
            raise ValueError(f"modes {self.modes!r} contain a duplicate")
        if (1, 1, "cos") not in self.modes:
            raise ValueError("modes must contain (1, 1, 'cos'): it is the mode the structure couples to")
        if self.y_free and (1, 1, "sin") not in self.modes:
            raise ValueError("y_free = True needs the mode (1, 1, 'sin'): it is the mode Y couples to")

    @property
    def a(self) -> float:
        """Tank radius in cm."""
        return self.d / 2

    @property
    def h_over_a(self) -> float:
        """Depth ratio h/a."""
        return self.h / self.a

    @property
    def ndof(self) -> int:
        """Number of degrees of freedom: 2 (X, Y) or 1 (X) plus one per mode."""
        return (2 if self.y_free else 1) + len(self.modes)

    def replace(self, **changes) -> SystemParams:
        """Return a copy with ``changes`` applied (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict:
        """Return the parameters as a JSON-ready dict (tuples become lists, ``inf`` stays a float)."""
        out = asdict(self)
        out["zeta"] = list(self.zeta)
        out["modes"] = [list(m) for m in self.modes]
        return out

    @classmethod
    def from_dict(cls, data: dict) -> SystemParams:
        """Build from a dict as produced by :meth:`to_dict`; unknown keys raise ``ValueError``."""
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)}; known: {sorted(known)}")
        data = dict(data)
        if "zeta" in data:
            data["zeta"] = tuple(data["zeta"])
        if "modes" in data:
            data["modes"] = tuple(tuple(m) for m in data["modes"])
        return cls(**data)


_SYSTEM_A = SystemParams()

PRESETS: dict[str, SystemParams] = {
    "A": _SYSTEM_A,
    "A-h/a=2": _SYSTEM_A.replace(h=3.1),
    "B": SystemParams(
        d=29.2,
        h=18.05,
        B0=2870.0,
        mu=0.8253,
        nu1=0.8495,
        zeta=(0.0019, 0.0019, 0.0012, 0.0012, 0.0012),
        zeta_x=0.098,
        zeta_y=0.098,
        baffle=False,
        baffle_w=1.35,
        baffle_D=1.50,
        E_ex=0.010,
        nu_x=0.85,
    ),
}
"""The paper's systems (docs/model.md §3). ``A`` keeps the printed h = 3.0 cm; ``A-h/a=2`` uses h = d = 3.1 cm,
which reproduces the paper's coupled frequencies; ``B`` is the baffle study (baffle off; ``baffle=True``
installs the paper's ring w = 1.35 cm, D = 1.50 cm; ``zeta_x=0.15`` is the large damper)."""


def preset(name: str, **changes) -> SystemParams:
    """Return the preset ``name`` (one of :data:`PRESETS`) with ``changes`` applied."""
    if name not in PRESETS:
        raise ValueError(f"preset = {name!r} is not known: use one of {sorted(PRESETS)}")
    return PRESETS[name].replace(**changes) if changes else PRESETS[name]

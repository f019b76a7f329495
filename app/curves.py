"""Columns of the Response and Bifurcation plots, made from slosh_core's result objects without recomputing.

Every function returns ``{column: NumPy array}`` for one Bokeh ``ColumnDataSource``; the ``empty_*``
functions return the same columns with no rows. Amplitudes are in units of d, frequencies over
``sqrt(k/M)``. Where a branch changes stability, the stable and the unstable columns both keep the points
on either side, so the solid and the dashed line meet.
"""

from __future__ import annotations

import numpy as np

from slosh_core import BifurcationDiagram, BifurcationSet, SweepResults

Columns = dict[str, np.ndarray | list]

COORDINATES = ("X", "q1", "q2", "q3", "q4", "q5", "eta")
"""Amplitudes a sweep records (6-DOF model), in the order of the paper's figures."""

DIRECTIONS = ("up", "down")

POINT_MARKERS = {"pitchfork": "triangle", "fold": "square", "neimark_sacker": "diamond",
                 "period_doubling": "hex", "branch_point": "circle"}
POINT_COLORS = {"pitchfork": "#c51b7d", "fold": "#4d4d4d", "neimark_sacker": "#e08214",
                "period_doubling": "#542788", "branch_point": "#1b7837"}
POINT_NAMES = {"pitchfork": "pitchfork (synchronous Hopf)", "fold": "fold", "neimark_sacker": "Neimark–Sacker",
               "period_doubling": "period doubling", "branch_point": "branch point"}


TEXT_COLUMNS = ("case", "color", "motion_up", "motion_down", "fill_up", "fill_down", "kind", "name", "marker",
                "branch", "criticality")
"""Columns of strings: empty ones must be empty lists, not float arrays (BokehJS reads colours and markers)."""


def _empty(names) -> Columns:
    return {name: [] if name in TEXT_COLUMNS else np.zeros(0) for name in names}


# ------------------------------------------------------------------------------------------------ sweeps
SWEEP_SERIES = tuple(f"{c}_{d}" for d in DIRECTIONS for c in (*COORDINATES, "r2", "r5"))
"""Per-frequency values of a sweep pair: ``{coordinate}_{up|down}`` tail amplitudes, ``r2_*``, ``r5_*`` radii."""


def line_column_names() -> list[str]:
    return ["case", "color", "nu", *SWEEP_SERIES]


def point_sweep_column_names() -> list[str]:
    return ["case", "color", "nu", *SWEEP_SERIES, *(f"{k}_{d}" for d in DIRECTIONS for k in ("motion", "fill"))]


def _radius(result, name: str) -> np.ndarray:
    """Return the mean polar radii of coordinate ``name`` of a sweep or swirl branch (NaN if it has none)."""
    return np.asarray(result.radii.get(name, np.full(len(result.nu_x), np.nan)))


def empty_line_columns() -> Columns:
    return {name: [] for name in line_column_names()}


def empty_sweep_point_columns() -> Columns:
    return _empty(point_sweep_column_names())


def motion(result, k: int) -> str:
    """Return ``'planar'``, ``'swirling'`` or ``'stopped'`` for row ``k`` of a sweep result."""
    if result.status[k] != 0:
        return "stopped"
    return "planar" if result.planar[k] else "swirling"


def sweep_series(results: SweepResults) -> Columns:
    """Return the up and down sweep of ``results`` on one ascending ``nu`` (tail amplitudes and radii in
    :data:`SWEEP_SERIES`, NaN where a sweep stopped) and ``motion_up``/``motion_down`` (planar, swirling or
    stopped, per frequency)."""
    nu = np.asarray(results["up"].nu_x)
    data: Columns = {"nu": nu}
    for d in DIRECTIONS:
        r = results[d]
        order = slice(None) if d == "up" else slice(None, None, -1)
        if not np.array_equal(np.asarray(r.nu_x)[order], nu):
            raise ValueError("the up and down sweeps do not share one frequency grid")
        for name in COORDINATES:
            data[f"{name}_{d}"] = np.asarray(r.amplitude[name])[order]
        data[f"r2_{d}"] = _radius(r, "q2")[order]
        data[f"r5_{d}"] = _radius(r, "q5")[order]
        data[f"motion_{d}"] = [motion(r, k) for k in range(len(nu))][order]
    return data


def sweep_lines(results: list[SweepResults], labels: list[str], colors: list[str]) -> Columns:
    """Return one row per case for ``multi_line``: ``case``, ``color``, and per row the arrays of ``nu`` and of
    every :data:`SWEEP_SERIES` column."""
    series = [sweep_series(r) for r in results]
    data: Columns = {"case": list(labels), "color": list(colors)}
    for name in ("nu", *SWEEP_SERIES):
        data[name] = [s[name] for s in series]
    return data


def sweep_points(results: list[SweepResults], labels: list[str], colors: list[str]) -> Columns:
    """Return one row per case and frequency for markers: the :func:`sweep_series` columns, ``case``,
    ``color``, and ``fill_up``/``fill_down`` (the case's colour where the response swirls, else white)."""
    if not results:
        return empty_sweep_point_columns()
    series = [sweep_series(r) for r in results]
    data: Columns = {"case": [label for s, label in zip(series, labels) for _ in s["nu"]],
                     "color": [color for s, color in zip(series, colors) for _ in s["nu"]]}
    for name in ("nu", *SWEEP_SERIES):
        data[name] = np.concatenate([s[name] for s in series])
    for d in DIRECTIONS:
        data[f"motion_{d}"] = [m for s in series for m in s[f"motion_{d}"]]
        data[f"fill_{d}"] = [color if m == "swirling" else "white" for color, m in zip(data["color"],
                                                                                       data[f"motion_{d}"])]
    return data


def nearest_row(nu: np.ndarray, nu_x: float) -> int | None:
    """Return the index of the frequency in ``nu`` nearest ``nu_x`` (None if there is none)."""
    nu = np.asarray(nu)
    return None if nu.size == 0 else int(np.argmin(np.abs(nu - nu_x)))


# ------------------------------------------------------------------------------------- stability parts
def split_by_stability(values: np.ndarray, stable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(stable part, unstable part)`` of ``values`` along a branch (NaN elsewhere).

    The unstable part keeps the neighbours of its points, so the two lines join where stability changes.
    """
    values = np.asarray(values, dtype=float)
    stable = np.asarray(stable, dtype=bool)
    unstable = ~stable
    near = unstable.copy()
    near[1:] |= unstable[:-1]
    near[:-1] |= unstable[1:]
    return np.where(stable, values, np.nan), np.where(near, values, np.nan)


def branch_column_names() -> list[str]:
    return ["nu", "stable", "mu_planar", "mu_nonplanar",
            *(f"{c}_{part}" for c in COORDINATES for part in ("stable", "unstable"))]


def empty_branch_columns() -> Columns:
    return _empty(branch_column_names())


def branch_columns(diagram: BifurcationDiagram) -> Columns:
    """Return the planar periodic response of ``diagram`` in branch order (``ν_x`` may turn at folds).

    ``mu_planar``, ``mu_nonplanar``: largest Floquet multiplier modulus of each block; ``{coordinate}_stable``
    and ``_unstable``: the amplitude over one period where the response is stable / unstable.
    """
    b = diagram.branch
    data: Columns = {"nu": np.asarray(b.nu_x), "stable": np.asarray(b.stable),
                     "mu_planar": np.asarray(b.max_multiplier_planar),
                     "mu_nonplanar": np.asarray(b.max_multiplier_nonplanar)}
    for name in COORDINATES:
        values = b.amplitudes.get(name, np.full(len(b.nu_x), np.nan))
        data[f"{name}_stable"], data[f"{name}_unstable"] = split_by_stability(values, b.stable)
    return data


def swirl_column_names() -> list[str]:
    return ["nu", "mu", *(f"{c}_{part}" for c in (*COORDINATES, "r2", "r5") for part in ("stable", "unstable"))]


def empty_swirl_columns() -> Columns:
    return _empty(swirl_column_names())


def swirl_columns(diagram: BifurcationDiagram) -> Columns:
    """Return the swirl (nonplanar) branches of ``diagram`` one after another, separated by a NaN row.

    ``r2_*``, ``r5_*``: mean polar radii (the bifurcation track of paper Fig. 9); ``mu``: largest multiplier
    modulus; ``{coordinate}_stable`` / ``_unstable`` as in :func:`branch_columns`.
    """
    parts: list[Columns] = []
    for sw in diagram.swirl_branches:
        part: Columns = {"nu": np.asarray(sw.nu_x, dtype=float), "mu": np.asarray(sw.max_multiplier, dtype=float)}
        series = {name: sw.amplitudes.get(name, np.full(len(sw.nu_x), np.nan)) for name in COORDINATES}
        series.update(r2=_radius(sw, "q2"), r5=_radius(sw, "q5"))
        for name, values in series.items():
            part[f"{name}_stable"], part[f"{name}_unstable"] = split_by_stability(values, sw.stable)
        parts.append(part)
    if not parts:
        return empty_swirl_columns()
    gap = {k: np.array([np.nan]) for k in parts[0]}
    joined = [parts[0]]
    for part in parts[1:]:
        joined += [gap, part]
    return {k: np.concatenate([p[k] for p in joined]) for k in parts[0]}


def point_column_names() -> list[str]:
    return ["nu", "kind", "name", "marker", "color", "branch", "criticality", "mu", "r2", "r5", *COORDINATES]


def empty_point_columns() -> Columns:
    return _empty(point_column_names())


def _at(nu_branch: np.ndarray, values: np.ndarray, index: int, nu: float) -> float:
    """Return ``values`` interpolated in ``ν_x`` between branch points ``index`` and ``index + 1``."""
    i = min(max(index, 0), len(nu_branch) - 1)
    j = min(i + 1, len(nu_branch) - 1)
    span = nu_branch[j] - nu_branch[i]
    w = 0.0 if span == 0 else min(max((nu - nu_branch[i]) / span, 0.0), 1.0)
    return float((1 - w) * values[i] + w * values[j])


def point_columns(diagram: BifurcationDiagram) -> Columns:
    """Return the special points of the planar branch and of the swirl branches, each placed on its branch.

    ``kind`` is slosh_core's (``'pitchfork'``, ``'fold'`` …), ``name`` its reading, ``mu`` the critical
    multiplier's modulus (≈ 1), the coordinates and ``r2``, ``r5`` the branch's values there (0 for the
    nonplanar ones on the planar branch).
    """
    rows = []
    b = diagram.branch
    branches = [(diagram.points, np.asarray(b.nu_x), b.amplitudes, None, None)]
    branches += [(sw.points, np.asarray(sw.nu_x), sw.amplitudes, _radius(sw, "q2"), _radius(sw, "q5"))
                 for sw in diagram.swirl_branches]
    for points, nu_b, amplitudes, r2, r5 in branches:
        for sp in points:
            row = {"nu": float(sp.nu_x), "kind": sp.kind, "name": POINT_NAMES.get(sp.kind, sp.kind),
                   "marker": POINT_MARKERS.get(sp.kind, "circle"), "color": POINT_COLORS.get(sp.kind, "black"),
                   "branch": sp.branch, "criticality": sp.criticality or "", "mu": abs(complex(sp.multiplier))}
            for name in COORDINATES:
                values = amplitudes.get(name)
                row[name] = np.nan if values is None else _at(nu_b, np.asarray(values), sp.index, sp.nu_x)
            row["r2"] = 0.0 if r2 is None else _at(nu_b, np.asarray(r2), sp.index, sp.nu_x)
            row["r5"] = 0.0 if r5 is None else _at(nu_b, np.asarray(r5), sp.index, sp.nu_x)
            rows.append(row)
    if not rows:
        return empty_point_columns()
    return {k: [r[k] for r in rows] if k in TEXT_COLUMNS else np.array([r[k] for r in rows], dtype=float)
            for k in point_column_names()}


# --------------------------------------------------------------------------------------- bifurcation set
def region_column_names() -> list[str]:
    return ["left", "right", "bottom", "top", "E"]


def empty_region_columns() -> Columns:
    return _empty(region_column_names())


def region_columns(found: BifurcationSet) -> Columns:
    """Return one rectangle per unstable interval and ``E_ex`` value (height: the ``E_ex`` spacing), the
    region of paper Fig. 10 at the resolution it was computed."""
    E = np.asarray(found.E_ex, dtype=float)
    half = 0.5 * (np.diff(E).min() if E.size > 1 else 0.001)
    rows = [(lo, hi, e - half, e + half, e) for e, ivs in zip(E, found.intervals) for lo, hi in ivs]
    if not rows:
        return empty_region_columns()
    cols = np.array(rows, dtype=float).T
    return dict(zip(region_column_names(), cols))


def boundary_columns(found: BifurcationSet) -> Columns:
    """Return ``nu``, ``E``: both ends of every unstable interval (the boundary points of paper Fig. 10; a
    value of E_ex may have several intervals, so they are points, not two curves)."""
    ends = [(nu, e) for e, ivs in zip(np.asarray(found.E_ex, dtype=float), found.intervals) for iv in ivs for nu in iv]
    if not ends:
        return empty_boundary_columns()
    nu, E = np.array(ends, dtype=float).T
    return {"nu": nu, "E": E}


def empty_boundary_columns() -> Columns:
    return _empty(["nu", "E"])

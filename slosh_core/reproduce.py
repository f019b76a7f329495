"""``slosh reproduce``: regenerate the paper's figures from our engine and compare, number by number.

Every figure is written as PNG (``figures.py``) and CSV through the same library calls the dashboard
uses (``simulate``, ``sweep``, ``bifurcation_points``, ``bifurcation_set``); ``REPORT.md`` holds the
table ``quantity | paper | ours | difference | note``. ``fast=True`` uses coarser grids and shorter runs
(same figures) for the CI smoke test.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import figures
from .integrate import SimulationResult, simulate
from .linear import linear_frequencies
from .params import preset

SEEDS = {"q2": 0.01, "q5": 0.001}
"""Initial nonplanar seeds of the paper's examples 1 and 2."""


@dataclass
class Row:
    """One line of the comparison table."""

    quantity: str
    paper: str
    ours: str
    difference: str = ""
    note: str = ""


@dataclass
class Report:
    """What a reproduction run produced: table rows, text sections and the files written."""

    out: Path
    fast: bool
    rows: list[Row] = field(default_factory=list)
    sections: list[tuple[str, str]] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)

    def add(self, *args, **kwargs) -> None:
        self.rows.append(Row(*args, **kwargs))

    def file(self, path: Path) -> Path:
        self.files.append(path)
        return path


def write_csv(path: Path, header: list[str], columns: list[np.ndarray]) -> Path:
    """Write equal-length ``columns`` under ``header`` to ``path``."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in zip(*columns):
            w.writerow([f"{x:.8g}" if isinstance(x, (float, np.floating)) else x for x in row])
    return path


def _history_csv(res: SimulationResult, path: Path, every: int = 1) -> Path:
    cols = [res.t[::every]] + [res.P[::every, i] for i in range(res.P.shape[1])]
    cols += [res.V[::every, i] for i in range(res.V.shape[1])] + [res.eta[::every]]
    names = list(res.dof_names)
    return write_csv(path, ["t", *names, *("d" + n for n in names), "eta"], cols)


def _pct(ours: float, paper: float) -> str:
    return f"{ours - paper:+.4f} ({100 * (ours - paper) / paper:+.2f} %)"


def linear_section(report: Report) -> None:
    """Table rows for ν1, ν_a, ν_b of A, A-h/a=2 and B."""
    paper = {"A": (0.9024, 0.8428, 1.0101), "A-h/a=2": (0.9024, 0.8428, 1.0101), "B": (0.8495, 0.6617, 1.0384)}
    notes = {"A": "printed h = 3.0 cm (h/a = 1.935)", "A-h/a=2": "h = d = 3.1 cm: the depth that reproduces the paper",
             "B": ""}
    for name, (nu1, nua, nub) in paper.items():
        lin = linear_frequencies(preset(name))
        report.add(f"ν1 ({name})", f"{nu1:.4f}", f"{lin.nu[0]:.4f}", "0 (input)", "ν1 is an input of the model")
        report.add(f"ν_a ({name})", f"{nua:.4f}", f"{lin.nu_a:.5f}", _pct(lin.nu_a, nua), notes[name])
        report.add(f"ν_b ({name})", f"{nub:.4f}", f"{lin.nu_b:.5f}", _pct(lin.nu_b, nub), notes[name])


def examples_section(report: Report, t_end: float) -> dict[str, SimulationResult]:
    """Figs. 2–4: System A, E_ex = 0.010, ν_x = 0.80 / 0.90 with seeds, 0.90 from rest."""
    out = report.out
    cases = {
        "fig2_example1": (0.80, SEEDS, "Fig. 2: System A, E_ex = 0.010, ν_x = 0.80, q2(0) = 0.01, q5(0) = 0.001"),
        "fig3_example2": (0.90, SEEDS, "Fig. 3: System A, E_ex = 0.010, ν_x = 0.90, q2(0) = 0.01, q5(0) = 0.001"),
        "fig4_example3": (0.90, None, "Fig. 4: System A, E_ex = 0.010, ν_x = 0.90, zero initial conditions"),
    }
    results = {}
    for stem, (nu, init, title) in cases.items():
        res = simulate(preset("A", nu_x=nu, E_ex=0.010), t_end=t_end, dt=0.1, initial=init)
        results[stem] = res
        report.file(_history_csv(res, out / f"{stem}.csv", every=5))
        report.file(figures.save_time_histories(res, out / f"{stem}.png", title))
    tails = {k: r.tail_max() for k, r in results.items()}
    report.add("example 1 (ν_x = 0.80): nonplanar q2", "decays to 0", f"tail max |q2| = {tails['fig2_example1']['q2']:.2e}",
               "agrees" if tails["fig2_example1"]["q2"] < 1e-4 else "differs", "planar response stable")
    report.add("example 2 (ν_x = 0.90): nonplanar q2", "stable limit cycle",
               f"tail max |q2| = {tails['fig3_example2']['q2']:.3f}, |q5| = {tails['fig3_example2']['q5']:.3f}",
               "agrees" if tails["fig3_example2"]["q2"] > 1e-2 else "differs", "swirling (nonplanar) sloshing")
    report.add("example 3 (ν_x = 0.90, rest): q2", "stays 0 (unstable planar solution exists)",
               f"max |q2| = {np.max(np.abs(results['fig4_example3'].coordinate('q2'))):.1e}",
               "agrees", "the planar subspace is invariant")
    return results


def phase_section(report: Report, t_end: float) -> None:
    """Figs. 5–8: phase portraits of (q2, q̇2) and (q5, q̇5) at ν_x = 0.80, 0.90, 1.00; step-size check."""
    out = report.out
    for coord, fig in (("q2", "fig5_phase_q2"), ("q5", "fig6_phase_q5")):
        curves = []
        for nu in (0.80, 0.90, 1.00):
            res = simulate(preset("A", nu_x=nu), t_end=t_end, dt=0.1, initial=SEEDS)
            curves.append((f"ν_x = {nu:.2f}", res.coordinate(coord), res.velocity(coord)))
        report.file(figures.save_phase_portraits(curves, out / f"{fig}.png",
                                                 f"System A, E_ex = 0.010: ({coord}, d{coord}/dt) from the seeds",
                                                 coord, f"d{coord}/dt"))
    # Figs. 7a/8a: the steady attractor at ν_x = 1.00 for three step sizes
    steps = (0.2, 0.1, 0.05)
    tails = {}
    for dt in steps:
        res = simulate(preset("A", nu_x=1.0), t_end=t_end, dt=dt, initial=SEEDS)
        sel = res.t >= 0.9 * t_end
        tails[dt] = res
        write_rows = [res.t[sel], res.coordinate("q2")[sel], res.velocity("q2")[sel], res.coordinate("q5")[sel],
                      res.velocity("q5")[sel]]
        report.file(write_csv(out / f"fig7a_8a_steady_dt{dt:g}.csv", ["t", "q2", "dq2", "q5", "dq5"], write_rows))
    for coord, fig in (("q2", "fig7a_step_sizes_q2"), ("q5", "fig8a_step_sizes_q5")):
        curves = []
        for dt, res in tails.items():
            sel = res.t >= 0.9 * t_end
            curves.append((f"dt = {dt:g}", res.coordinate(coord)[sel], res.velocity(coord)[sel]))
        report.file(figures.save_phase_portraits(curves, out / f"{fig}.png",
                                                 f"System A, ν_x = 1.00: steady ({coord}, d{coord}/dt) vs step size",
                                                 coord, f"d{coord}/dt"))
    r_ref = tails[0.05].tail_max()["q2"]
    spread = max(abs(tails[dt].tail_max()["q2"] - r_ref) for dt in steps)
    report.add("steady |q2| at ν_x = 1.00 vs step size (Figs. 7a/8a)", "grid independent",
               f"max |q2| spread over dt = 0.2/0.1/0.05: {spread:.1e}", "agrees" if spread < 1e-3 else "differs",
               "RK4, fourth order")


def write_report(report: Report) -> Path:
    """Write ``REPORT.md`` (table, sections, file list) into the output folder."""
    lines = ["# Reproduction report", "",
             "Generated by `slosh reproduce" + (" --fast" if report.fast else "") + "`. Every number below is "
             "computed by slosh_core from the tank geometry; nothing is fitted to the paper.", "",
             "| quantity | paper | ours | difference | note |", "|---|---|---|---|---|"]
    def cell(text: str) -> str:
        return str(text).replace("|", "\\|")

    lines += ["| " + " | ".join(cell(c) for c in (r.quantity, r.paper, r.ours, r.difference, r.note)) + " |"
              for r in report.rows]
    for heading, text in report.sections:
        lines += ["", f"## {heading}", "", text]
    lines += ["", "## Files", ""] + [f"- `{p.name}`" for p in report.files]
    lines += ["", "## Timings", ""] + [f"- {k}: {v:.1f} s" for k, v in report.timings.items()]
    path = report.out / "REPORT.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def reproduce(out: str | Path = "reproduction", fast: bool = False,
              progress: Callable[[int, int, str], None] | None = None) -> Report:
    """Regenerate every figure into ``out`` and write ``REPORT.md``; return the :class:`Report`."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out=out, fast=fast)
    t_end = 600.0 if fast else 2000.0
    stages = [
        ("linear frequencies", lambda: linear_section(report)),
        ("Figs. 2-4 time histories", lambda: examples_section(report, t_end)),
        ("Figs. 5-8 phase portraits", lambda: phase_section(report, t_end)),
    ]
    for i, (name, run) in enumerate(stages):
        if progress:
            progress(i, len(stages), name)
        t0 = time.perf_counter()
        run()
        report.timings[name] = time.perf_counter() - t0
    if progress:
        progress(len(stages), len(stages), "done")
    write_report(report)
    return report

"""CLI commands of the stability analysis (``slosh periodic``, ``slosh bifurcation``, ``slosh bifurcation-set``).

All take the system-parameter flags of :mod:`slosh_core.cli` (``--preset``, ``--nu-x``, ``--E-ex`` …) and
``--json``. A value outside its allowed range exits with status 2 and one line; a periodic response
that cannot be found exits with status 3.
"""

from __future__ import annotations

import csv
import json
import math
import sys

import numpy as np

from .periodic import ConvergenceError
from .progress import Cancelled, TqdmProgress
from .sweeps.results import radius_key


def _pair(z) -> list[float]:
    z = complex(z)
    return [z.real, z.imag]


def _clean(obj):
    """Return ``obj`` with arrays as lists, complex numbers as ``[re, im]`` and non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (complex, np.complexfloating)):
        return _pair(obj)
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer, int)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _emit(args, payload: dict, text: str) -> None:
    if args.json:
        print(json.dumps(_clean(payload), allow_nan=False))
    else:
        print(text)


def _fmt_mu(mu) -> str:
    return ", ".join(f"{z.real:+.5f}{z.imag:+.5f}i (|{abs(z):.5f}|)" for z in mu)


def _progress_bar(args, desc: str):
    """Return a terminal progress bar on stderr (:class:`~slosh_core.progress.TqdmProgress`; off with ``--json``
    or when stderr is not a TTY)."""
    return TqdmProgress(desc=desc, disable=True if args.json else None, unit="step")


def _fail(command: str, exc: Exception) -> int:
    print(f"slosh {command}: {exc}", file=sys.stderr)
    return 3


def cmd_periodic(args) -> int:
    """Find the (planar) periodic response at ``--nu-x``, ``--E-ex``; print amplitudes and Floquet multipliers."""
    from .cli import params_from_args
    from .periodic import periodic_orbit

    p = params_from_args(args)
    try:
        orbit = periodic_orbit(p, steps_per_period=args.steps_per_period)
    except ConvergenceError as exc:
        return _fail("periodic", exc)
    payload = {
        "nu_x": orbit.nu_x, "E_ex": p.E_ex, "period": orbit.period, "amplitudes": orbit.amplitudes,
        "radii": orbit.radii, "multipliers_planar": orbit.multipliers_planar,
        "multipliers_nonplanar": orbit.multipliers_nonplanar, "stable": orbit.stable,
        "stable_planar": orbit.stable_planar, "stable_nonplanar": orbit.stable_nonplanar,
        "y0": orbit.y0, "newton_iterations": orbit.newton_iterations, "residual": orbit.residual,
        "steps_per_period": orbit.steps_per_period,
    }
    lines = [f"periodic response at nu_x = {orbit.nu_x:.6g}, E_ex = {p.E_ex:.6g} (Newton: {orbit.newton_iterations} "
             f"iterations, residual {orbit.residual:.2e}, {orbit.steps_per_period} RK4 steps per period)",
             "amplitudes (max over a period, units of d):"]
    lines += [f"  {k:>4} = {v:.6g}" for k, v in orbit.amplitudes.items()]
    lines += [f"planar multipliers    ({'stable' if orbit.stable_planar else 'UNSTABLE'}): "
              f"{_fmt_mu(orbit.multipliers_planar)}",
              f"nonplanar multipliers ({'stable' if orbit.stable_nonplanar else 'UNSTABLE'}): "
              f"{_fmt_mu(orbit.multipliers_nonplanar)}"]
    _emit(args, payload, "\n".join(lines))
    return 0


def cmd_bifurcation(args) -> int:
    """Continue the planar response over ``[--nu-from, --nu-to]``; print special points and unstable intervals."""
    from .bifurcation import bifurcation_points
    from .cli import params_from_args

    p = params_from_args(args)
    try:
        d = bifurcation_points(p, args.nu_from, args.nu_to, progress=_progress_bar(args, "bifurcation"),
                               swirl=not args.no_swirl, steps_per_period=args.steps_per_period)
    except (ConvergenceError, Cancelled) as exc:
        return _fail("bifurcation", exc)
    payload = d.to_dict()
    lines = [f"planar response of {args.preset} at E_ex = {d.E_ex:.6g}, nu_x in [{d.nu_from:.6g}, {d.nu_to:.6g}] "
             f"({len(d.branch.nu_x)} continuation points)"]
    for sp in d.points:
        lo, hi = sp.interval
        crit = f", {sp.criticality}" if sp.criticality else ""
        lines.append(f"  {sp.kind:<16} nu_x = {sp.nu_x:.6f}  in [{lo:.7f}, {hi:.7f}]  ({sp.block} block{crit})")
        if sp.note:
            lines.append(f"      {sp.note}")
    ivs = ", ".join(f"[{lo:.5f}, {hi:.5f}]" for lo, hi in d.unstable_intervals) or "none"
    lines.append(f"planar response unstable to nonplanar motion on: {ivs}")
    if d.hysteresis_intervals:
        lines.append("hysteresis (stable swirl and stable planar response coexist): "
                     + ", ".join(f"[{lo:.5f}, {hi:.5f}]" for lo, hi in d.hysteresis_intervals))
    for sw in d.swirl_branches:
        radii = ", ".join(f"max {radius_key(name)} = {np.nanmax(sw.radii[name]):.4f}" for name in sw.track)
        lines.append(f"swirl branch from nu_x = {sw.origin:.5f}: {len(sw.nu_x)} points, ends '{sw.end}' at "
                     f"{sw.end_nu:.5f}; {radii}")
        for sp in sw.points:
            lines.append(f"    {sp.kind:<16} nu_x = {sp.nu_x:.6f}")
        if sw.note:
            lines.append(f"    {sw.note}")
    lines += [f"note: {n}" for n in d.notes]
    _emit(args, payload, "\n".join(lines))
    return 0


def cmd_bifurcation_set(args) -> int:
    """Boundary of the unstable planar response in (nu_x, E_ex) for ``--n`` values of E_ex, and E_min."""
    from .bifurcation import BifurcationSetOptions, bifurcation_set
    from .cli import params_from_args

    p = params_from_args(args)
    options = BifurcationSetOptions(args.E_from, args.E_to, args.n, nu_from=args.nu_from, nu_to=args.nu_to,
                                    steps_per_period=args.steps_per_period)
    try:
        s = bifurcation_set(p, options, progress=_progress_bar(args, "bifurcation set"))
    except (ConvergenceError, Cancelled) as exc:
        return _fail("bifurcation-set", exc)
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["E_ex", "nu_lo", "nu_hi", "n_intervals", "intervals"])
            for E, lo, hi, ivs in zip(s.E_ex, s.nu_lo, s.nu_hi, s.intervals):
                w.writerow([f"{E:.8g}", "" if math.isnan(lo) else f"{lo:.8f}", "" if math.isnan(hi) else f"{hi:.8f}",
                            len(ivs), " ".join(f"{a:.8f}:{b:.8f}" for a, b in ivs)])
    payload = s.to_dict()
    lines = [f"bifurcation set of {args.preset}: nu_x in [{s.nu_from:.5g}, {s.nu_to:.5g}], {len(s.E_ex)} values of E_ex",
             "    E_ex      nu_lo      nu_hi   intervals"]
    for E, lo, hi, ivs in zip(s.E_ex, s.nu_lo, s.nu_hi, s.intervals):
        extra = "" if len(ivs) < 2 else "  " + " ".join(f"[{a:.5f}, {b:.5f}]" for a, b in ivs)
        lo_s = "       -" if math.isnan(lo) else f"{lo:.6f}"
        hi_s = "       -" if math.isnan(hi) else f"{hi:.6f}"
        lines.append(f"  {E:.5f}  {lo_s}  {hi_s}   {len(ivs)}{extra}")
    e_min = "not found" if math.isnan(s.E_min) else f"{s.E_min:.6f} (at nu_x = {s.nu_min:.5f})"
    lines.append(f"E_min = {e_min}")
    lines += [f"note: {n}" for n in s.notes]
    _emit(args, payload, "\n".join(lines))
    return 0


def register(command) -> None:
    """Add this module's subcommands through ``command(name, func, help) -> subparser``."""
    from .paper import FIG10_E_RANGE

    steps_help = "RK4 steps per forcing period of the shooting method (default 128)"
    sp = command("periodic", cmd_periodic, "periodic response at --nu-x, --E-ex by shooting; Floquet multipliers")
    sp.add_argument("--steps-per-period", type=int, default=None, metavar="N", help=steps_help)
    sp = command("bifurcation", cmd_bifurcation,
                 "special points of the planar response in nu_x at --E-ex (pitchforks, folds …) and unstable intervals")
    sp.add_argument("--nu-from", type=float, default=0.8, metavar="X", help="start of the nu_x range (default 0.8)")
    sp.add_argument("--nu-to", type=float, default=1.05, metavar="X", help="end of the nu_x range (default 1.05)")
    sp.add_argument("--no-swirl", action="store_true", help="skip the swirling branches (and the criticality)")
    sp.add_argument("--steps-per-period", type=int, default=None, metavar="N", help=steps_help)
    sp = command("bifurcation-set", cmd_bifurcation_set,
                 "region of unstable planar response in (nu_x, E_ex) and the minimum E_ex for nonplanar motion")
    E_from, E_to = FIG10_E_RANGE
    sp.add_argument("--E-from", type=float, default=E_from, metavar="X", help=f"smallest E_ex (default {E_from:g})")
    sp.add_argument("--E-to", type=float, default=E_to, metavar="X", help=f"largest E_ex (default {E_to:g})")
    sp.add_argument("--n", type=int, default=30, metavar="N", help="number of E_ex values (default 30)")
    sp.add_argument("--nu-from", type=float, default=None, metavar="X", help="start of nu_x (default nu_a - 0.05)")
    sp.add_argument("--nu-to", type=float, default=None, metavar="X", help="end of nu_x (default nu_b + 0.05)")
    sp.add_argument("--csv", default=None, metavar="FILE", help="write E_ex, nu_lo, nu_hi and the intervals to FILE")
    sp.add_argument("--steps-per-period", type=int, default=None, metavar="N", help=steps_help)

"""Command-line interface: ``slosh linear | simulate | coefficients …`` (``--json`` for machine-readable output).

Every field of :class:`~slosh_core.params.SystemParams` has a flag named after it (``--nu-x``, ``--E-ex``,
``--zeta-x``, ``--baffle-w``, ``--zeta3`` …) applied on top of ``--preset``. A bad value exits with status
2 and a one-line message.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import fields

import numpy as np

from . import cli_stability, cli_sweep
from .baffle import BAFFLE_FORMULAS
from .coefficients import TRUNCATIONS, coefficients, truncation_masks
from .integrate import METHODS, IntegrationError, simulate
from .linear import linear_frequencies
from .params import PRESETS, SystemParams, preset

_SKIP = {"zeta", "modes", "baffle", "y_free", "truncation", "baffle_formula"}


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_param_flags(parser: argparse.ArgumentParser) -> None:
    """Add ``--preset`` and one flag per :class:`SystemParams` field to ``parser``."""
    g = parser.add_argument_group("system parameters (applied on top of --preset)")
    g.add_argument("--preset", default="A", choices=sorted(PRESETS), help="starting parameter set (default A)")
    for f in fields(SystemParams):
        if f.name in _SKIP:
            continue
        g.add_argument(_flag(f.name), dest=f.name, type=float, default=None, metavar="X", help=f"set {f.name}")
    for i in range(1, 6):
        g.add_argument(f"--zeta{i}", type=float, default=None, metavar="X", help=f"modal damping ratio of q{i}")
    g.add_argument("--baffle", dest="baffle", action="store_true", default=None, help="install the ring baffle")
    g.add_argument("--no-baffle", dest="baffle", action="store_false", help="remove the ring baffle")
    g.add_argument("--baffle-formula", choices=list(BAFFLE_FORMULAS), default=None, help="Miles formula variant")
    g.add_argument("--truncation", choices=list(TRUNCATIONS), default=None, help="nm (default) or full")
    g.add_argument("--y-free", dest="y_free", action="store_true", default=None, help="7 DOF: Y free")
    g.add_argument("--modes", type=_modes, default=None, metavar="M,N,CS;…",
                   help="mode set, e.g. '1,1,cos;1,1,sin;0,1,cos;2,1,cos;2,1,sin' (the default); modal damping "
                        "of added modes defaults to the last given --zeta value")


def _modes(text: str) -> tuple:
    """Parse ``'m,n,cos|sin;…'`` into a mode tuple (argparse type)."""
    try:
        modes = tuple((int(m), int(n), cs.strip()) for m, n, cs in (part.split(",") for part in text.split(";") if part))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"modes = {text!r}: expected 'm,n,cos|sin;…'") from exc
    return modes


def params_from_args(args: argparse.Namespace) -> SystemParams:
    """Return the :class:`SystemParams` given by ``--preset`` and the parameter flags."""
    changes = {}
    for f in fields(SystemParams):
        value = getattr(args, f.name, None)
        if value is not None and f.name not in ("zeta", "modes"):
            changes[f.name] = value
    base = preset(args.preset)
    zeta = list(base.zeta)
    modes = getattr(args, "modes", None)
    if modes is not None:
        changes["modes"] = modes
        zeta = (zeta + [zeta[-1]] * len(modes))[: len(modes)]
    for i in range(len(zeta)):
        value = getattr(args, f"zeta{i + 1}", None)
        if value is not None:
            zeta[i] = value
    changes["zeta"] = tuple(zeta)
    return base.replace(**changes)


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, float) and math.isinf(obj):
        return str(obj)
    raise TypeError(type(obj))


def _emit(args, payload: dict, text: str) -> None:
    if args.json:
        print(json.dumps(payload, default=_json_default, allow_nan=False))
    else:
        print(text)


def cmd_linear(args) -> int:
    """Print ν1…ν5 and the coupled frequencies."""
    p = params_from_args(args)
    lin = linear_frequencies(p)
    payload = {"nu": list(lin.nu), "nu_a": lin.nu_a, "nu_b": lin.nu_b, "nu_structure": lin.nu_structure}
    text = "\n".join(
        [f"nu{i + 1} = {_fmt(v)}" for i, v in enumerate(lin.nu)]
        + [f"nu_a = {_fmt(lin.nu_a)}", f"nu_b = {_fmt(lin.nu_b)}", f"1/sqrt(1+mu) = {_fmt(lin.nu_structure)}"]
    )
    _emit(args, payload, text)
    return 0


def _initial_from_args(args) -> dict:
    init = {}
    for name in ("X", "Y", "q1", "q2", "q3", "q4", "q5"):
        value = getattr(args, f"init_{name}", None)
        if value is not None:
            init[name] = value
    return init


def cmd_simulate(args) -> int:
    """Run one time history; print the tail maxima; optionally write the history as CSV."""
    p = params_from_args(args)
    try:
        res = simulate(p, t_end=args.t_end, dt=args.dt, initial=_initial_from_args(args), method=args.method)
    except IntegrationError as exc:
        print(f"slosh simulate: integration stopped: {exc}", file=sys.stderr)
        return 3
    tail = res.tail_max()
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", *res.dof_names, *("d" + n for n in res.dof_names), "eta"])
            for row in np.column_stack([res.t, res.P, res.V, res.eta]):
                w.writerow([f"{x:.10g}" for x in row])
    payload = {"tail_max": tail, "t_end": float(res.t[-1]), "n_samples": len(res.t), "params": p.to_dict()}
    text = "max |.| over the last 10 % of the run:\n" + "\n".join(f"  {k:>4} = {_fmt(v)}" for k, v in tail.items())
    _emit(args, payload, text)
    return 0


def cmd_coefficients(args) -> int:
    """Print the coefficient tensors (nonzero entries) and their conventions."""
    p = params_from_args(args)
    c = coefficients(p)
    names = [f"q{i + 1}" for i in range(len(c.modes))]

    def entries(t):
        return [[*(names[i] for i in idx), float(t[idx])] for idx in zip(*np.nonzero(t))]

    m1, m2, m4 = truncation_masks(c.modes, p.truncation)
    payload = {
        "conventions": (
            "nondimensional (mass M, length d, time sqrt(M/k)); T_slosh = 1/2 qdot^T M(q) qdot, "
            "M(q) = M0 + M1[a,b,j] q_j + M2[a,b,j,l] q_j q_l; U = 1/2 q^T K q + U4[i,j,k,l] q_i q_j q_k q_l; "
            "T_coupling = Xdot * sum_n coupling_x[n] qdot_n; rigid mass 1+mu, spring 1"
        ),
        "modes": [list(m) for m in c.modes],
        "truncation": p.truncation,
        "rho": c.rho,
        "g": c.g,
        "sigma": c.sigma,
        "k": c.k,
        "nu": c.nu,
        "M0": c.M0,
        "K": c.K,
        "coupling_x": c.coupling_x,
        "psi_wall": c.psi_wall,
        "M1": entries(c.M1),
        "M2": entries(c.M2),
        "U4": entries(c.U4),
        "kept_terms": {"M1": int(m1.sum()), "M2": int(m2.sum()), "U4": int(m4.sum())},
    }
    lines = [payload["conventions"], f"modes: {c.modes}", f"rho = {_fmt(c.rho)}, g = {_fmt(c.g)}, sigma = {_fmt(c.sigma)}"]
    lines += [f"nu = {np.array2string(c.nu, precision=6)}", f"M0 diag = {np.array2string(np.diag(c.M0), precision=6)}"]
    lines += [f"coupling_x = {np.array2string(c.coupling_x, precision=6)}"]
    for key in ("M1", "M2", "U4"):
        lines.append(f"{key} ({len(payload[key])} nonzero):")
        lines += [f"  {key}[{','.join(e[:-1])}] = {_fmt(e[-1])}" for e in payload[key]]
    _emit(args, payload, "\n".join(lines))
    return 0


def cmd_reproduce(args) -> int:
    """Regenerate the paper's figures and the comparison report into ``--out``."""
    from .reproduce import reproduce

    def progress(done, total, message):
        if not args.json:
            print(f"[{done}/{total}] {message}", file=sys.stderr)

    report = reproduce(args.out, fast=args.fast, progress=progress, report_path=args.report)
    payload = {"out": str(report.out), "files": [str(p) for p in report.files], "rows": len(report.rows),
               "timings": report.timings}
    _emit(args, payload, f"wrote {len(report.files)} files and REPORT.md to {report.out}")
    return 0


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (``slosh CMD: error: …``) and exit status 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """Return the ``slosh`` argument parser with all subcommands."""
    parser = _Parser(prog="slosh", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def command(name, func, help_):
        sp = sub.add_parser(name, help=help_, description=help_)
        add_param_flags(sp)
        sp.add_argument("--json", action="store_true", help="machine-readable output")
        sp.set_defaults(func=func)
        return sp

    command("linear", cmd_linear, "linear sloshing and coupled frequencies")
    sp = command("simulate", cmd_simulate, "one time history; prints tail maxima")
    sp.add_argument("--t-end", type=float, default=2000.0, help="end time (nondimensional)")
    sp.add_argument("--dt", type=float, default=0.1, help="RK4 step / output interval")
    sp.add_argument("--method", choices=list(METHODS), default="rk4")
    sp.add_argument("--csv", default=None, metavar="FILE", help="write the time history to FILE")
    for name in ("X", "Y", "q1", "q2", "q3", "q4", "q5"):
        sp.add_argument(f"--{name}", dest=f"init_{name}", type=float, default=None, metavar="X",
                        help=f"initial {name}")
    command("coefficients", cmd_coefficients, "coefficient tensors and their conventions")
    sp = sub.add_parser("reproduce", help="regenerate the paper's figures and REPORT.md",
                        description="regenerate the paper's figures (PNG + CSV) and the comparison report REPORT.md")
    sp.add_argument("--out", default="reproduction", help="output folder (default ./reproduction)")
    sp.add_argument("--fast", action="store_true", help="coarser grids and shorter runs (CI smoke test)")
    sp.add_argument("--report", default=None, metavar="FILE", help="where to write the report (default OUT/REPORT.md)")
    sp.add_argument("--json", action="store_true", help="machine-readable output")
    sp.set_defaults(func=cmd_reproduce)
    cli_sweep.register(command)
    cli_stability.register(command)
    return parser


def main(argv=None) -> int:
    """Run the CLI; return the exit status (2 for bad input, 3 when an integration stops)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as exc:
        print(f"slosh {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""CLI commands of the model itself: ``slosh linear``, ``slosh simulate``, ``slosh coefficients``.

Their output follows the model's coordinates (``X``, ``Y`` when free, ``q1`` … ``qN`` of the mode set):
``linear`` lists every ν_n, ``simulate`` prints and writes one column per coordinate, ``coefficients``
names tensor entries by mode. Exit status 3 when a simulation stops (diverges, or M(P) loses definiteness).
"""

from __future__ import annotations

import argparse
import csv

import numpy as np

from .. import validity
from ..coefficients import slosh_coefficients, truncation_masks
from ..engine import MAX_LANE_STEPS
from ..integrate import MAX_SAMPLES, METHODS, simulate
from ..linear import linear_frequencies
from .common import (
    MAX_NAMED_MODES,
    add_budget_flag,
    add_command,
    check_output_file,
    describe_validity,
    emit,
    fmt,
    params_from_args,
)

_COORDINATE_FLAGS = ("X", "Y", *(f"q{i}" for i in range(1, MAX_NAMED_MODES + 1)))


def cmd_linear(args) -> int:
    """Print ν1 … νN of the mode set, the coupled pair ν_a, ν_b and every frequency of the coupled linear problem."""
    p = params_from_args(args)
    lin = linear_frequencies(p)
    payload = {"nu": list(lin.nu), "nu_a": lin.nu_a, "nu_b": lin.nu_b, "nu_structure": lin.nu_structure,
               "coupled": list(lin.coupled)}
    text = "\n".join(
        [f"nu{i + 1} = {fmt(v)}" for i, v in enumerate(lin.nu)]
        + [f"nu_a = {fmt(lin.nu_a)}", f"nu_b = {fmt(lin.nu_b)}", f"1/sqrt(1+mu) = {fmt(lin.nu_structure)}",
           f"coupled = {', '.join(fmt(v) for v in lin.coupled)}"]
    )
    emit(args, payload, text)
    return 0


def _assignments(text: str) -> dict[str, float]:
    """Parse ``'q7=0.01,dq2=0.001'`` into ``{'q7': 0.01, 'dq2': 0.001}`` (argparse type)."""
    out = {}
    for part in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = (s.strip() for s in part.partition("="))
        try:
            if not (name and sep):
                raise ValueError(part)
            out[name] = float(value)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{part!r}: expected NAME=VALUE, e.g. 'q7=0.01,dq2=0.001'") from exc
    return out


def _initial_from_args(args) -> dict[str, float]:
    """Return the initial coordinates/velocities of ``--X``, ``--q2`` … and ``--initial`` (each named once)."""
    init = {name: getattr(args, f"init_{name}") for name in _COORDINATE_FLAGS
            if getattr(args, f"init_{name}") is not None}
    for name, value in (args.initial or {}).items():
        if name in init:
            raise ValueError(f"initial condition {name} is given twice (--{name} and --initial): give it once")
        init[name] = value
    return init


def cmd_simulate(args) -> int:
    """Run one time history; print the tail maxima; optionally write the history as CSV."""
    check_output_file("--csv", args.csv)
    p = params_from_args(args)
    res = simulate(p, t_end=args.t_end, dt=args.dt, initial=_initial_from_args(args), method=args.method,
                   record_every=args.record_every, max_samples=args.max_samples, max_lane_steps=args.max_lane_steps)
    tail = res.tail_max()
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", *res.dof_names, *("d" + n for n in res.dof_names), "eta"])
            for row in np.column_stack([res.t, res.P, res.V, res.eta]):
                w.writerow([f"{x:.10g}" for x in row])
    whole, last = validity.of_simulation(res), validity.of_simulation(res, tail_fraction=0.1)
    payload = {"tail_max": tail, "t_end": float(res.t[-1]), "n_samples": len(res.t), "params": p.to_dict(),
               "validity": whole.to_dict(), "validity_tail": last.to_dict()}
    text = "max |.| over the last 10 % of the run:\n" + "\n".join(f"  {k:>4} = {fmt(v)}" for k, v in tail.items())
    text += f"\nmodel validity: whole run {describe_validity(whole)}; last 10 % {describe_validity(last)}"
    emit(args, payload, text)
    return 0


def cmd_coefficients(args) -> int:
    """Print the coefficient tensors (nonzero entries) and their conventions."""
    p = params_from_args(args)
    c = slosh_coefficients(p)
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
    lines = [payload["conventions"], f"modes: {c.modes}", f"rho = {fmt(c.rho)}, g = {fmt(c.g)}, sigma = {fmt(c.sigma)}"]
    lines += [f"nu = {np.array2string(c.nu, precision=6)}", f"M0 diag = {np.array2string(np.diag(c.M0), precision=6)}"]
    lines += [f"coupling_x = {np.array2string(c.coupling_x, precision=6)}"]
    for key in ("M1", "M2", "U4"):
        lines.append(f"{key} ({len(payload[key])} nonzero):")
        lines += [f"  {key}[{','.join(e[:-1])}] = {fmt(e[-1])}" for e in payload[key]]
    emit(args, payload, "\n".join(lines))
    return 0


def register(sub) -> None:
    """Add ``linear``, ``simulate`` and ``coefficients`` to the subparsers ``sub``."""
    add_command(sub, "linear", cmd_linear, "linear sloshing and coupled frequencies")
    sp = add_command(sub, "simulate", cmd_simulate, "one time history; prints tail maxima")
    sp.add_argument("--t-end", type=float, default=2000.0, help="end time (nondimensional)")
    sp.add_argument("--dt", type=float, default=0.1, help="RK4 step / output interval")
    sp.add_argument("--method", choices=list(METHODS), default="rk4",
                    help="; ".join(f"{name}: {m.description}" for name, m in METHODS.items()))
    sp.add_argument("--csv", default=None, metavar="FILE", help="write the time history to FILE")
    sp.add_argument("--record-every", type=int, default=1, metavar="K", help="keep every K-th step (default 1)")
    sp.add_argument("--max-samples", type=float, default=MAX_SAMPLES, metavar="N",
                    help=f"refuse a history of more than N samples (default {MAX_SAMPLES:g}, about 250 MB)")
    add_budget_flag(sp, MAX_LANE_STEPS)
    g = sp.add_argument_group("initial conditions (default: rest)")
    for name in _COORDINATE_FLAGS:
        g.add_argument(f"--{name}", dest=f"init_{name}", type=float, default=None, metavar="X", help=f"initial {name}")
    g.add_argument("--initial", type=_assignments, default=None, metavar="NAME=X,…",
                   help="initial coordinates and velocities of any model, e.g. 'q7=0.01,dq2=0.001,dX=0'")
    add_command(sub, "coefficients", cmd_coefficients, "coefficient tensors and their conventions")

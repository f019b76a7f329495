"""CLI commands of the sweep engine (``slosh sweep``, ``slosh bench``).

``slosh sweep`` prints a table per direction (``--json``: ``{"up": [rows], "down": [rows], "params": …,
"settings": …}``; a row holds ``nu_x``, the amplitude of every coordinate the result carries (``X, q1 …
q5`` for the paper's modes), ``eta``, ``r2``, ``r5``, ``planar``, ``stopped``; NaN becomes null) and
shows a progress bar on stderr when stderr is a terminal and ``--json`` is not given. Exit status: 0,
2 for bad input, 3 if a sweep stopped (its rows say where and why; the output is still complete),
4 if a worker failed, 130 when interrupted (finished frequencies stay in the cache).
"""

from __future__ import annotations

import csv
import sys

from .common import add_command, emit, fmt, params_from_args, progress_bar


def _table(rows: dict[str, list[dict]], columns: list[str]) -> str:
    """Return the rows as one text table per direction (a stopped row ends with its message)."""
    shown = [c for c in columns if c != "stopped"]
    lines = []
    for d, rs in rows.items():
        lines += [f"# {d}", " ".join(f"{c:>9}" for c in shown)]
        lines += [" ".join(f"{fmt(r[c], 5):>9}" for c in shown) + (f"  {r['stopped']}" if r["stopped"] else "")
                  for r in rs]
    return "\n".join(lines)


def cmd_sweep(args) -> int:
    """Run an experiment-simulating sweep and print/write its rows."""
    from ..sweep import frequency_grid, sweep

    p = params_from_args(args)
    grid = frequency_grid(args.nu_from, args.nu_to, args.nu_step)
    cache = False if args.no_cache else None
    try:
        with progress_bar(args, "sweep") as bar:
            res = sweep(p, grid, args.direction, t_per=args.t_per, dt=args.dt, seed=args.seed,
                        tail_fraction=args.tail_fraction, progress=bar, cache=cache, cache_dir=args.cache_dir,
                        scheduler=args.scheduler, executor=args.executor, phase=args.phase, on_stop=args.on_stop)
    except KeyboardInterrupt:
        print("slosh sweep: interrupted; finished frequencies are kept in the cache", file=sys.stderr)
        return 130
    rows = res.rows()
    columns = list(rows[next(iter(rows))][0])
    if args.csv:
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["direction", *columns])
            for d, rs in rows.items():
                for r in rs:
                    w.writerow([d, *("" if r[c] is None else r[c] for c in columns)])
    payload = {
        **rows,
        "params": p.to_dict(),
        "settings": {"nu_from": args.nu_from, "nu_to": args.nu_to, "nu_step": args.nu_step, "t_per": args.t_per,
                     "dt": args.dt, "seed": args.seed, "tail_fraction": args.tail_fraction, "phase": args.phase,
                     "on_stop": args.on_stop},
    }
    emit(args, payload, _table(rows, columns))
    if res.stopped:
        print(f"slosh sweep: {res.stopped}", file=sys.stderr)
        return 3
    return 0


def cmd_bench(args) -> int:
    """Run the main benchmarks and print their figures."""
    from ..bench import format_report, run_benchmarks

    report = run_benchmarks(quick=args.quick, log=None if args.json else sys.stderr)
    emit(args, report, format_report(report))
    return 0


def register(sub) -> None:
    """Add ``sweep`` and ``bench`` to the subparsers ``sub``."""
    from ..jobs import EXECUTORS
    from ..sweep import DIRECTIONS, ON_STOP, PHASES

    sp = add_command(sub, "sweep", cmd_sweep,
                     "experiment-simulating frequency sweep (the paper's algorithm), up and/or down")
    g = sp.add_argument_group("sweep")
    g.add_argument("--nu-from", type=float, default=0.5, metavar="X", help="first excitation frequency (0.5)")
    g.add_argument("--nu-to", type=float, default=1.3, metavar="X", help="last excitation frequency (1.3)")
    g.add_argument("--nu-step", type=float, default=0.01, metavar="X", help="frequency step (0.01)")
    g.add_argument("--direction", choices=DIRECTIONS, default="both", help="up, down or both (both)")
    g.add_argument("--t-per", type=float, default=2500.0, metavar="T", help="time per frequency (2500)")
    g.add_argument("--dt", type=float, default=0.5, metavar="X", help="RK4 step (0.5)")
    g.add_argument("--seed", type=float, default=1e-4, metavar="X", help="nonplanar re-seed of q2, units of d (1e-4)")
    g.add_argument("--tail-fraction", type=float, default=0.1, metavar="X", help="tail for the amplitudes (0.1)")
    g.add_argument("--phase", choices=PHASES, default="continuous", help="excitation phase at a switch")
    g.add_argument("--on-stop", choices=ON_STOP, default="end", help="after a stopped frequency: end or restart")
    g.add_argument("--csv", default=None, metavar="FILE", help="also write the rows to FILE")
    g = sp.add_argument_group("execution")
    g.add_argument("--cache-dir", default=None, metavar="DIR", help="result cache (default $SLOSH_CACHE_DIR or "
                   "~/.cache/slosh/results)")
    g.add_argument("--no-cache", action="store_true", help="neither read nor write the result cache")
    g.add_argument("--scheduler", default=None, metavar="ADDR", help="run on a Dask cluster, e.g. tcp://HOST:8786")
    g.add_argument("--executor", choices=EXECUTORS, default=None, help="local executor (threads)")
    sp = add_command(sub, "bench", cmd_bench, "engine and sweep benchmarks (RK4 speed, ratios, Fig. 11 set, warm-up)")
    sp.add_argument("--quick", action="store_true", help="shorter runs (less accurate figures)")

"""Engine benchmarks (issue 3, items a–c and the 10 000-step history): prints its figures.

    python benchmarks/bench_engine.py [--json] [--quick]

a. RK4 steps/s, System A (NM, 6 DOF): one lane on one thread; batched 8, 64, 512 lanes on 1 and 2 threads;
   one lane of each Fig. 11 variant (System B, baffle off/on: the Miles term costs three square roots per RHS).
b. solve_ivp (DOP853, NumPy RHS) over t = 0…250 against RK4 dt = 0.1: at rtol 1e-8, and at the largest
   rtol as accurate at t = 250 as RK4 dt = 0.1.
c. the pure-Python reference RK4 (``simulate(engine='numpy')``, extrapolated from 2000 steps).
"""

import argparse
import json
import os
import time

import numpy as np

from slosh_core.bench import bench_history, bench_python, bench_rk4, bench_solve_ivp, format_report
from slosh_core.engine import coefficient_matrix, integrate_lanes, with_frequency
from slosh_core.paper import fig11_params
from slosh_core.warmup import warmup


def one_thread_batched(lane_counts=(8, 64, 512), lane_steps=2e6):
    """Lane-steps per CPU second of batched lanes on a single thread (the per-core figure without threading)."""
    from slosh_core.params import preset

    p = preset("A", nu_x=0.8)
    rows = coefficient_matrix([p])
    out = {}
    for lanes in lane_counts:
        steps = max(100, min(25_000, int(lane_steps / lanes)))  # t <= 2500: no subnormal q2 (see bench_rk4)
        y0 = np.zeros((lanes, 12))
        y0[:, 2] = 0.01
        c0 = time.thread_time()
        integrate_lanes([p] * lanes, y0, 0.0, steps, 0.1, coefficients=np.repeat(rows, lanes, axis=0), threads=1)
        out[str(lanes)] = lanes * steps / (time.thread_time() - c0)
    return out


def fig11_variants(runs=40):
    """Steps/s (per CPU second) of one lane of each Fig. 11 parameter set at ν_x = 0.85: ``runs`` runs of
    one ``t_per`` (5000 steps of dt = 0.5) from the seeded rest state, as in a sweep."""
    out = {}
    for p in fig11_params():
        rows = with_frequency(p, coefficient_matrix([p]), 0.85)
        y0 = np.zeros((1, 12))
        y0[0, 2] = 1e-4
        integrate_lanes(p, y0, 0.0, 10, 0.5, coefficients=rows, threads=1)
        c0 = time.thread_time()
        for _ in range(runs):
            integrate_lanes(p, y0, 0.0, 5000, 0.5, coefficients=rows, threads=1)
        out[f"baffle={p.baffle} zeta_x={p.zeta_x}"] = runs * 5000 / (time.thread_time() - c0)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    warmup(["6-DOF nm"])
    report = {"other_load": os.getloadavg()[0]}
    report |= bench_rk4(lane_steps=5e5 if args.quick else 2e6, repeats=1 if args.quick else 3)
    report["lane_steps_per_s_batched_1_thread"] = one_thread_batched(lane_steps=5e5 if args.quick else 2e6)
    report["fig11_variant_steps_per_cpu_s"] = fig11_variants(10 if args.quick else 40)
    report |= bench_history()
    report |= bench_solve_ivp(t_end=100.0 if args.quick else 250.0, repeats=1 if args.quick else 3)
    report |= bench_python(n_steps=500 if args.quick else 2000, one_lane_steps_per_s=report["steps_per_s_one_lane"])
    report["other_load_after"] = os.getloadavg()[0]
    print(json.dumps(report) if args.json else format_report(report))


if __name__ == "__main__":
    main()

"""Stability analysis against brute force: one periodic orbit, the bifurcation points at one E_ex, the set.

Run: python benchmarks/bench_stability.py [--preset A] [--repeat 3]

Each method is timed (median of ``--repeat`` runs, after a warm-up that loads the compiled kernel) and set
against the brute-force chained RK4 sweeps (the paper's experiment-simulating algorithm: t_per = 2500,
dt = 0.1 per frequency, up and down sweeps at frequency step 0.005) that would resolve the same
boundaries to ±0.005. Their cost is estimated from their RK4 step count × the measured throughput of
chained sweeps on this machine (a short sweep is run to measure it, with as many lanes as the brute
force could batch), not by running them all. Targets (issue 4): bifurcation points at one E_ex to
±1e-4 in ν_x in ≤ 1 s; the 30-value set in ≤ 15 s and ≥ 20× faster than brute force.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from slosh_core import preset
from slosh_core.bifurcation import BifurcationSetOptions, bifurcation_points, bifurcation_set
from slosh_core.engine import coefficient_matrix, integrate_lanes, with_frequency
from slosh_core.linear import linear_frequencies
from slosh_core.periodic import periodic_orbit

T_PER, DT, STEP = 2500.0, 0.1, 0.005


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def sweep_rate(params, lanes: int, n_freq: int = 3, steps: int = 2500) -> float:
    """Measured lane-steps/s of chained RK4 sweeps with ``lanes`` sweeps batched (dt = 0.1)."""
    rows0 = coefficient_matrix([params])[0]
    nus = np.linspace(0.85, 0.95, lanes)
    y, t = np.zeros((lanes, 12)), np.zeros(lanes)
    y[:, 2] = 0.01
    integrate_lanes(params, y, t, 10, DT, coefficients=np.repeat(rows0[None], lanes, 0))
    t0 = time.perf_counter()
    for k in range(n_freq):
        rows = with_frequency(params, np.repeat(rows0[None], lanes, 0), nus + 0.01 * k)
        res = integrate_lanes(params, y, t, steps, DT, coefficients=rows)
        y, t = res.y, res.t
    return lanes * n_freq * steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="A")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    p = preset(args.preset)
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} "
          "(other tenants' load slows every timing below)")
    # warm-up: load the compiled kernel and the coefficient caches
    bifurcation_points(p.replace(E_ex=0.01), 0.95, 0.96, swirl=False)
    steps_run = int(round(T_PER / DT))
    rate1 = sweep_rate(p, 1)
    rate2 = sweep_rate(p, 2)
    rate60 = sweep_rate(p, 60)
    print(f"chained RK4 sweep throughput: {rate1:.3g} (1 lane), {rate2:.3g} (2 lanes), {rate60:.3g} (60 lanes) "
          "lane-steps/s")
    rows = []

    # 1. one periodic orbit with multipliers vs one run to the steady state
    t_orbit, orbit = timed(lambda: periodic_orbit(p.replace(nu_x=0.9, E_ex=0.005)), max(args.repeat, 5))
    brute = steps_run / rate1
    rows.append(("periodic orbit + 12 multipliers (A, nu_x 0.9, E_ex 0.005)", t_orbit, brute,
                 f"{orbit.newton_iterations} Newton its, residual {orbit.residual:.1e}; brute force: one run of "
                 f"t = {T_PER:g} to the steady state (no multipliers)"))

    # 2. bifurcation points at one E_ex
    nu_from, nu_to = 0.8, 1.05
    n_freq = int(round((nu_to - nu_from) / STEP)) + 1
    brute = 2 * n_freq * steps_run / rate2  # an up and a down sweep, as 2 lanes
    for swirl in (False, True):
        t_d, d = timed(lambda swirl=swirl: bifurcation_points(p.replace(E_ex=0.01), nu_from, nu_to, swirl=swirl),
                       args.repeat)
        widths = max(sp.interval[1] - sp.interval[0] for sp in d.points) if d.points else float("nan")
        label = "with swirl branches + criticality" if swirl else "planar branch and its special points"
        rows.append((f"bifurcation points, E_ex 0.010, nu_x {nu_from}-{nu_to}: {label}", t_d, brute,
                     f"{len(d.points)} points bracketed to {widths:.1e}; {d.lane_steps / 1e6:.2f}M lane-steps vs "
                     f"{2 * n_freq * steps_run / 1e6:.2f}M for the sweeps"))
    pts = ", ".join(f"{sp.kind} {sp.nu_x:.6f} ({sp.criticality})" for sp in d.points)
    print(f"  {args.preset}, E_ex = 0.010: {pts}; unstable {d.unstable_intervals}; hysteresis {d.hysteresis_intervals}")

    # 3. the bifurcation set, 30 values of E_ex
    lin = linear_frequencies(p)
    s_from, s_to = lin.nu_a - 0.05, lin.nu_b + 0.05
    n_freq_set = int(round((s_to - s_from) / STEP)) + 1
    steps_set = 30 * 2 * n_freq_set * steps_run
    t_s, s = timed(lambda: bifurcation_set(p, BifurcationSetOptions(0.002, 0.015, 30)), args.repeat)
    rate60 = max(rate60, sweep_rate(p, 60))  # measured again after the runs: the brute force gets the better one
    brute60 = steps_set / rate60
    brute2 = steps_set / rate2
    rows.append((f"bifurcation set, 30 E_ex in 0.002-0.015, nu_x {s_from:.3f}-{s_to:.3f}", t_s, brute60,
                 f"E_min = {s.E_min:.6f} at nu_x {s.nu_min:.5f}; {s.lane_steps / 1e6:.2f}M lane-steps vs "
                 f"{steps_set / 1e6:.1f}M for the 60 sweeps (all batched as 60 lanes; as 30 x 2-lane runs "
                 f"{brute2:.0f} s)"))

    print(f"{'method':<84} {'time [s]':>9} {'brute [s]':>10} {'speed-up':>9}")
    for name, t, b, note in rows:
        print(f"{name:<84} {t:9.3f} {b:10.3f} {b / t:8.1f}x")
        print(f"    {note}")
    t_points = rows[1][1]
    print(f"targets: points at one E_ex <= 1 s: {t_points:.2f} s ({'met' if t_points <= 1 else 'MISSED'}); "
          f"set <= 15 s: {t_s:.2f} s ({'met' if t_s <= 15 else 'MISSED'}); set >= 20x brute force: "
          f"{brute60 / t_s:.0f}x ({'met' if brute60 / t_s >= 20 else 'MISSED'})")


if __name__ == "__main__":
    main()

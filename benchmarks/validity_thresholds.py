"""Where slosh's two truncations part: the measurement behind the validity limits of slosh_core.validity.

For Systems A and B, planar forced responses (no nonplanar seed) at several frequencies and forcing levels are
run with the 'nm' and the 'full' truncation. The steady wall wave ``η_w/a`` (max over θ and the last 20 % of
the run) of each is compared; their relative difference estimates the size of the terms the expansion drops.
Printed: one row per run, then, for each validity class's band of ``η_w/a``, the largest disagreement seen
and how many 'full' runs left their domain (mass matrix no longer positive definite).

Run: python benchmarks/validity_thresholds.py   (about a minute)
"""

import math

import numpy as np

from slosh_core import IntegrationError, build_model, preset, simulate
from slosh_core.surface import wall_trace
from slosh_core.validity import CLASSES, WALL_LIMITS

CASES = {"A": ((0.7, 0.8, 0.86, 1.1), 1500.0, 0.1), "B": ((0.6, 0.8, 1.1), 2500.0, 0.25)}
FORCING = (0.0005, 0.001, 0.002, 0.004, 0.007, 0.01, 0.015, 0.02, 0.03)


def steady_wall_wave(name: str, nu: float, E: float, truncation: str, t_end: float, dt: float) -> float:
    """Return ``max |η(a, θ)| / a`` over the last 20 % of a planar run (NaN when the run leaves the model)."""
    p = preset(name, nu_x=nu, E_ex=E, truncation=truncation)
    try:
        res = simulate(p, t_end=t_end, dt=dt)
    except IntegrationError:
        return math.nan
    tail = res.P[res.t >= 0.8 * t_end]
    return float(np.abs(wall_trace(build_model(p), tail)).max()) / 0.5


def main() -> None:
    worst = {c: [0.0, 0, 0] for c in CLASSES}  # largest disagreement, runs, 'full' runs out of domain
    print(f"{'system':6} {'nu_x':>5} {'E_ex':>7} {'eta_w/a nm':>11} {'full':>8} {'rel. diff':>9}")
    for name, (nus, t_end, dt) in CASES.items():
        for nu in nus:
            for E in FORCING:
                nm = steady_wall_wave(name, nu, E, "nm", t_end, dt)
                full = steady_wall_wave(name, nu, E, "full", t_end, dt)
                if not math.isfinite(nm):
                    continue
                rel = abs(full - nm) / nm
                band = CLASSES[0 if nm <= WALL_LIMITS[0] else 1 if nm <= WALL_LIMITS[1] else 2]
                w = worst[band]
                w[1] += 1
                if math.isfinite(rel):
                    w[0] = max(w[0], rel)
                else:
                    w[2] += 1
                print(f"{name:6} {nu:5.2f} {E:7.4f} {nm:11.4f} {full:8.4f} {rel:9.4f}")
    print(f"\nlimits eta_w/a: inside <= {WALL_LIMITS[0]}, marginal <= {WALL_LIMITS[1]}, outside beyond")
    for band, (rel, runs, lost) in worst.items():
        print(f"{band:8}: {runs:2d} runs, largest nm/full disagreement {rel:6.1%}, 'full' out of its domain in {lost}")


if __name__ == "__main__":
    main()

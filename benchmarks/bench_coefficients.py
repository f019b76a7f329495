"""Time to compute the modal integrals and coefficient tensors from scratch (issue 2 target: < 1 s).

Run: python benchmarks/bench_coefficients.py
"""

import time

from slosh_core import preset
from slosh_core.coefficients import _coefficients_cached, geometric_integrals, slosh_coefficients
from slosh_core.modes import sampled_modes


def main() -> None:
    for name in ("A", "A-h/a=2", "B"):
        for truncation in ("nm", "full"):
            geometric_integrals.cache_clear()
            _coefficients_cached.cache_clear()
            sampled_modes.cache_clear()
            t0 = time.perf_counter()
            slosh_coefficients(preset(name, truncation=truncation))
            cold = time.perf_counter() - t0
            t0 = time.perf_counter()
            slosh_coefficients(preset(name, truncation=truncation))
            warm = time.perf_counter() - t0
            print(f"coefficients {name:8s} {truncation:4s}: cold {cold * 1e3:7.1f} ms, cached {warm * 1e6:6.1f} us")


if __name__ == "__main__":
    main()

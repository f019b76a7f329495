"""Sweep benchmarks (issue 3, items d–e): the Fig. 11 set cold and cached on each executor; fresh-process warm-up.

    python benchmarks/bench_sweep.py [--json] [--no-dask]

d. The Fig. 11 set (System B, baffle off/on × ζ_x 0.098/0.15, ν_x 0.50…1.30 step 0.01, t_per 2500, dt 0.5,
   up and down: 8 lanes × 81 × 5000 steps): first call, cold (empty result cache, median of 3) and cached,
   on the in-process threads (default); then cold on a warm 2-process pool and on a Dask LocalCluster
   (2 workers × 1 thread; cluster start excluded), to compare the executors.
e. Fresh ``python -m slosh_core.warmup`` processes with the on-disk kernel cache (median of 3).
"""

import argparse
import json
import os
import statistics
import tempfile
import time

from slosh_core.bench import bench_fig11, bench_warmup, format_report
from slosh_core.cache import Cache
from slosh_core.jobs import DaskExecutor, ProcessExecutor
from slosh_core.paper import FIG11_GRID, FIG11_SETTINGS, fig11_params
from slosh_core.sweeps import sweep_many
from slosh_core.warmup import warmup


def cold_on(executor, repeats=3):
    times = []
    with tempfile.TemporaryDirectory() as d:
        for i in range(repeats):
            t0 = time.perf_counter()
            sweep_many(fig11_params(), FIG11_GRID, FIG11_SETTINGS, cache=Cache(os.path.join(d, str(i))), executor=executor)
            times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    warmup(["6-DOF nm"])
    report = {"other_load": os.getloadavg()[0]}
    report |= bench_fig11(repeats=3)
    pool = ProcessExecutor(workers=2)
    t0 = time.perf_counter()
    pool.warm(warmup, ["6-DOF nm"])
    report["process_pool_start_s"] = time.perf_counter() - t0
    report["fig11_cold_processes_s"], report["fig11_cold_processes_all_s"] = cold_on(pool)
    pool.close()
    if not args.no_dask:
        from distributed import LocalCluster

        t0 = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
            ex = DaskExecutor(cluster.scheduler_address)
            ex.client.run(warmup, ["6-DOF nm"])
            report["dask_start_s"] = time.perf_counter() - t0
            report["fig11_cold_dask_s"], report["fig11_cold_dask_all_s"] = cold_on(ex)
            ex.close()
    report |= bench_warmup(repeats=3)
    report["other_load_after"] = os.getloadavg()[0]
    print(json.dumps(report) if args.json else format_report(report))


if __name__ == "__main__":
    main()

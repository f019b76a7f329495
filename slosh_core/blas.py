"""One BLAS thread per process: slosh parallelises over lanes and sessions, not inside a matrix product.

slosh's linear algebra is small: mode shapes times a period of states (about 129 × 5 · 5 × 1024), Jacobians of a
few dozen rows. On such products OpenBLAS's own worker threads cost more than they give, and on a loaded machine
much more: on this project's 2-core machine, with the cores busy, a 129 × 5 · 5 × 1024 product took 13 ms with two
BLAS threads against 0.9 ms with one, which made the bifurcation set's validity map 9.8 s instead of 0.75 s. The
compiled kernels already use every core (batched lanes, threads that release the GIL), so BLAS threads only
compete with them.

:func:`limit_blas_threads` is called by the programs that own their process (the CLI, the dashboard, the
warm-up), never on import: a library user keeps the BLAS settings of their own program.
"""

from __future__ import annotations

from threadpoolctl import threadpool_info, threadpool_limits


def limit_blas_threads(threads: int = 1) -> None:
    """Limit every BLAS library loaded in this process (numpy's, scipy's) to ``threads`` threads, for good."""
    if not (isinstance(threads, int) and threads >= 1):
        raise ValueError(f"threads = {threads!r} is not allowed: give an integer >= 1")
    threadpool_limits(limits=threads, user_api="blas")


def blas_threads() -> list[int]:
    """Return the thread count of each loaded BLAS library (for checks and diagnostics)."""
    return [info["num_threads"] for info in threadpool_info() if info.get("user_api") == "blas"]

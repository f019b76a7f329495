"""Executors (threads, local processes, Dask LocalCluster), worker failures, progress protocol, cancel token."""

import operator
import os
import threading

import numpy as np
import pytest

from slosh_core import ModelError, preset
from slosh_core.jobs import (
    CallbackProgress,
    Cancelled,
    CancelToken,
    NullProgress,
    ProcessExecutor,
    ThreadExecutor,
    WorkerError,
    as_progress,
    close_shared_executors,
    get_executor,
    run_round,
    split,
)
from slosh_core.sweeps import SweepSettings, sweep_many

GRID = [0.80, 0.86, 0.92]
KW = dict(cache=False)
BOTH = SweepSettings(t_per=40.0, dt=0.1)
UP = BOTH.replace(direction="up")


def _params():
    return [preset("A"), preset("A", E_ex=0.006), preset("B", baffle=True)]


def _rows(results):
    return [r.rows() for r in results]


@pytest.fixture(scope="module")
def local_rows():
    return _rows(sweep_many(_params(), GRID, BOTH, executor="threads", **KW))


def test_cancel_token_is_thread_safe_and_stays_cancelled():
    token = CancelToken()
    assert not token.cancelled
    threads = [threading.Thread(target=token.cancel) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert token.cancelled and token.wait(0.0)
    with pytest.raises(Cancelled, match="stop"):
        token.raise_if_cancelled("stop")


def test_progress_adapters_and_a_sweep_reports_monotonic_progress_to_the_total():
    assert isinstance(as_progress(None), NullProgress)
    seen = []
    assert isinstance(as_progress(lambda d, t, m: seen.append((d, t))), CallbackProgress)

    class Meter:
        def __init__(self):
            self.calls = []

        def init(self, total, message=""):
            self.calls.append(("init", total))

        def step(self, done, total, message=""):
            self.calls.append(("step", done))

        def close(self):
            self.calls.append(("close",))

    meter = Meter()
    assert as_progress(meter) is meter
    with pytest.raises(TypeError):
        as_progress(42)
    sweep_many([preset("A")], GRID, BOTH, progress=lambda d, t, m: seen.append((d, t)), chunk=1, **KW)
    done = [d for d, _ in seen]
    assert done[0] == 0 and done == sorted(done) and done[-1] == seen[-1][1] == 2 * len(GRID)
    sweep_many([preset("A")], GRID, UP, progress=meter, chunk=1, **KW)
    assert meter.calls[0] == ("init", 3) and meter.calls[-1] == ("close",) and ("step", 3) in meter.calls


def test_split_gives_contiguous_nonempty_parts():
    assert split(list(range(5)), 2) == [[0, 1, 2], [3, 4]] or split(list(range(5)), 2) == [[0, 1], [2, 3, 4]]
    assert split([1], 4) == [[1]]


def test_process_pool_gives_the_same_rows_as_threads(local_rows):
    ex = ProcessExecutor(workers=2)
    try:
        assert _rows(sweep_many(_params(), GRID, BOTH, executor=ex, **KW)) == local_rows
    finally:
        ex.close()


def test_a_dead_worker_process_is_an_error_not_a_hang_and_the_pool_recovers():
    ex = ProcessExecutor(workers=1)
    try:
        with pytest.raises(WorkerError, match="worker process died"):
            run_round(ex, os._exit, [(3,)], timeout=60)
        assert run_round(ex, operator.add, [(1, 2)], timeout=60) == [3]
    finally:
        ex.close()


def _diverge(t):
    raise ModelError(f"the response diverged at t = {t:g}", t)


def test_a_diverged_response_in_a_task_passes_through():
    with pytest.raises(ModelError, match="diverged") as info:
        run_round(ThreadExecutor(), _diverge, [(4.2,)])
    assert info.value.t == 4.2


def test_a_python_error_in_a_task_names_it():
    with pytest.raises(WorkerError, match="ZeroDivisionError"):
        run_round(ThreadExecutor(), operator.truediv, [(1, 0)])


def test_executor_names_and_bad_values():
    assert get_executor("threads") is get_executor(None)
    with pytest.raises(ValueError, match="executor"):
        get_executor("gpu")
    with pytest.raises(ValueError, match="scheduler"):
        get_executor(scheduler="localhost")
    with pytest.raises(TypeError):
        get_executor(object())


@pytest.fixture(scope="module")
def dask_cluster():
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    with dask.config.set({"distributed.scheduler.allowed-failures": 0, "distributed.worker.daemon": False}):
        cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                           silence_logs=40)
        try:
            yield cluster
        finally:
            close_shared_executors()  # the shared client of this address, before its scheduler goes
            cluster.close()


def test_dask_cluster_gives_the_same_rows_as_the_local_path(dask_cluster, local_rows):
    rows = _rows(sweep_many(_params(), GRID, BOTH, scheduler=dask_cluster.scheduler_address, **KW))
    assert rows == local_rows


def test_a_dead_dask_worker_is_reported(dask_cluster):
    from slosh_core.jobs import DaskExecutor

    ex = DaskExecutor(dask_cluster.scheduler_address)
    try:
        with pytest.raises(WorkerError, match="Dask worker died"):
            run_round(ex, os._exit, [(3,)], timeout=60)
    finally:
        ex.close()


def test_an_unreachable_scheduler_is_a_clear_error():
    from slosh_core.jobs import DaskExecutor

    with pytest.raises(WorkerError, match="cannot reach the Dask scheduler"):
        DaskExecutor("tcp://127.0.0.1:9", connect_timeout=0.5)


def test_results_are_numpy_arrays_of_the_grid_length(local_rows):
    res = sweep_many(_params()[:1], GRID, UP, **KW)[0]["up"]
    assert isinstance(res.radii["q2"], np.ndarray) and res.radii["q2"].shape == (3,) and len(local_rows[0]["up"]) == 3

"""The fair analysis pool: the session running fewest goes first, per-session and global limits, places in line, cancel,
low priority; and a session's queued job says where it waits."""

from __future__ import annotations

import os
import threading
import time

import pytest

from app.fair import FairPool, lower_priority
from app.jobs import BackgroundJob
from app.runner import run_inline


class Gate:
    """Jobs that start, record their start, and wait until the test opens their gate."""

    def __init__(self):
        self.started: list[str] = []
        self.gates: dict[str, threading.Event] = {}
        self.lock = threading.Lock()

    def job(self, name: str):
        self.gates[name] = threading.Event()

        def run():
            with self.lock:
                self.started.append(name)
            assert self.gates[name].wait(10), f"{name} was never released"
            return name
        return run

    def release(self, name: str) -> None:
        self.gates[name].set()


def wait_until(condition, timeout: float = 5.0) -> None:
    end = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.005)


@pytest.fixture
def pool():
    p = FairPool(workers=3, per_session=2, nice=0)
    yield p
    p.shutdown(wait=False)


def test_a_second_session_starts_on_the_next_free_worker_however_much_the_first_queued(pool):
    gate, hog, other = Gate(), pool.share(), pool.share()
    hog_jobs = [hog.submit(gate.job(f"hog{i}")) for i in range(5)]
    wait_until(lambda: len(gate.started) == 2)
    assert gate.started == ["hog0", "hog1"]  # a session runs at most per_session = 2 at once
    late = other.submit(gate.job("other"))
    wait_until(lambda: "other" in gate.started)  # the third worker was kept free by the per-session limit
    assert pool.position(hog_jobs[2]) == 1 and pool.position(late) is None
    for name in ("other", "hog0", "hog1", "hog2", "hog3", "hog4"):
        gate.release(name)
    assert [f.result(5) for f in hog_jobs] == [f"hog{i}" for i in range(5)] and late.result(5) == "other"


def test_round_robin_between_waiting_sessions(pool):
    gate = Gate()
    a, b, c = pool.share(), pool.share(), pool.share()
    first = [a.submit(gate.job("a0")), a.submit(gate.job("a1")), b.submit(gate.job("b0"))]  # fill the 3 workers
    wait_until(lambda: len(gate.started) == 3)
    queued = [a.submit(gate.job("a2")), a.submit(gate.job("a3")), b.submit(gate.job("b1")), c.submit(gate.job("c0"))]
    # the session running fewest first (c runs none, b one, a two), then the longest waiting
    assert [pool.position(f) for f in queued] == [3, 4, 2, 1]
    gate.release("b0")  # b and c now run none: b1 has waited longer than c0
    wait_until(lambda: len(gate.started) == 4)
    assert gate.started[3] == "b1" and pool.position(queued[3]) == 1
    gate.release("a0")
    wait_until(lambda: len(gate.started) == 5)
    assert gate.started[4] == "c0"
    for name in gate.gates:
        gate.release(name)
    for f in first + queued:
        f.result(5)


def test_a_cancelled_job_leaves_the_line_and_the_others_move_up(pool):
    gate, share = Gate(), pool.share()
    running = [share.submit(gate.job(f"r{i}")) for i in range(2)]
    wait_until(lambda: len(gate.started) == 2)
    waiting = [share.submit(gate.job(f"w{i}")) for i in range(3)]
    places: list[int] = []
    share.watch(waiting[2], places.append)
    assert waiting[0].cancel() and pool.position(waiting[2]) == 2 and places == [3, 2]
    assert pool.queued() == 2
    for name in gate.gates:
        gate.release(name)
    assert [f.result(5) for f in running + waiting[1:]] == ["r0", "r1", "w1", "w2"]
    assert "w0" not in gate.started


def test_a_failing_job_reports_its_error_and_frees_its_worker():
    pool = FairPool(workers=1, per_session=1, nice=0)
    share = pool.share()

    def broken():
        raise ZeroDivisionError("boom")

    bad, good = share.submit(broken), share.submit(lambda: 42)
    with pytest.raises(ZeroDivisionError, match="boom"):
        bad.result(5)
    assert good.result(5) == 42
    pool.shutdown()


@pytest.mark.parametrize("workers, per_session", [(0, 1), (2, 3), (2, 0), (1.5, 1)])
def test_bad_sizes_are_refused(workers, per_session):
    with pytest.raises(ValueError, match="not allowed"):
        FairPool(workers, per_session)


@pytest.mark.skipif(not hasattr(os, "getpriority"), reason="no per-thread priorities on this platform")
def test_the_analysis_threads_run_at_lower_priority():
    seen = {}

    def probe():
        seen["nice"] = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    thread = threading.Thread(target=lambda: (lower_priority(5), probe()))
    thread.start()
    thread.join()
    assert seen["nice"] == min(19, os.getpriority(os.PRIO_PROCESS, 0) + 5)
    pool = FairPool(workers=1, per_session=1, nice=7)
    pool.share().submit(probe).result(5)
    assert seen["nice"] == min(19, os.getpriority(os.PRIO_PROCESS, 0) + 7)
    pool.shutdown()


def test_a_queued_job_says_how_many_wait_ahead_of_it(pool):
    gate, hog = Gate(), pool.share()
    running = [hog.submit(gate.job(f"hog{i}")) for i in range(2)]
    queued = hog.submit(gate.job("hog2"))
    wait_until(lambda: len(gate.started) == 2)
    job = BackgroundJob(pool.share(), run_inline)
    other = BackgroundJob(hog, run_inline)
    other.submit("mine", lambda meter, token: "done")  # waits behind hog2: one job ahead
    assert other.status == "queued" and other.detail == "waiting for a free worker (1 job ahead; the server is busy)"
    job.submit("free", lambda meter, token: "ran")  # another session: a free worker at once
    wait_until(lambda: job.status == "done")
    for name in gate.gates:
        gate.release(name)
    wait_until(lambda: other.status == "done")
    assert other.result == "done" and queued.result(5) == "hog2" and all(f.result(5) for f in running)


LANES_PROBE = """
import os, threading
import numpy as np
import slosh_core.engine as engine
from app.fair import FairPool
from slosh_core import preset
p = preset("A")
y = np.zeros((4, 12))
ran = []  # the priority of each lane thread as it starts a chunk, after its adjustment
lower = engine._lower_to
engine._lower_to = lambda nice: (lower(nice), ran.append(engine._priority()))
engine.integrate_lanes(p, y, 0.0, 2, 0.1, coefficients=engine.coefficient_matrix([p] * 4))  # at normal priority
first, ran[:] = list(ran), []
pool = FairPool(workers=1, per_session=1, nice=3)
pool.share().submit(engine.integrate_lanes, p, y, 0.0, 2, 0.1, coefficients=engine.coefficient_matrix([p] * 4)).result(30)
print(repr((first, ran, os.getpriority(os.PRIO_PROCESS, 0))))
"""


@pytest.mark.skipif(not hasattr(os, "getpriority"), reason="no per-thread priorities on this platform")
def test_batched_lanes_never_run_above_the_priority_of_their_caller():
    """The shared lane threads of slosh_core.engine take the caller's lower priority, so a low-priority analysis
    does not compute at normal priority in them (in a fresh process: priorities are only ever lowered)."""
    import ast
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", LANES_PROBE], capture_output=True, text=True, check=True, timeout=120)
    first, low, base = ast.literal_eval(out.stdout.strip().splitlines()[-1])
    assert first == [base, base] and low == [min(19, base + 3)] * 2  # two chunks each, in the lane threads

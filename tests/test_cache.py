"""Persistent sweep cache: hits, keys, corrupt entries, computing once (threads, processes), cancel and resume."""

import logging
import multiprocessing
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pytest

import slosh_core
import slosh_core.sweeps.algorithm as sweep_mod
from slosh_core import preset
from slosh_core.cache import Cache, decode, encode, resolve_cache
from slosh_core.jobs import Cancelled, CancelToken
from slosh_core.sweeps import SweepSettings, sweep

GRID = [0.80, 0.84, 0.88, 0.92]
KW = dict(t_per=40.0, dt=0.1)
BOTH = SweepSettings(**KW)
UP = BOTH.replace(direction="up")


@pytest.fixture
def counter(monkeypatch):
    """Count the lane-frequencies the engine integrates (optionally slowed down)."""
    calls = {"lane_frequencies": 0, "delay": 0.0}
    real = sweep_mod.integrate_lanes

    def counted(params, y0, *args, **kwargs):
        calls["lane_frequencies"] += len(y0)
        time.sleep(calls["delay"])
        return real(params, y0, *args, **kwargs)

    monkeypatch.setattr(sweep_mod, "integrate_lanes", counted)
    return calls


def _same(a, b):
    for d in a:
        for name in a[d].amplitude:
            np.testing.assert_array_equal(a[d].amplitude[name], b[d].amplitude[name])
        np.testing.assert_array_equal(a[d].radii["q2"], b[d].radii["q2"])
        np.testing.assert_array_equal(a[d].planar, b[d].planar)
        np.testing.assert_array_equal(a[d].final_state, b[d].final_state)


def _keys(cache, prefix="sweep/"):
    return [k for k in cache.raw().iterkeys() if k.startswith(prefix)]


def test_repeat_comes_from_the_cache_without_recomputing(tmp_path, counter):
    cache = Cache(tmp_path)
    first = sweep(preset("A"), GRID, BOTH, cache=cache)
    assert counter["lane_frequencies"] == 2 * len(GRID)
    assert len(_keys(cache)) == 2 and not _keys(cache, "partial/") and not _keys(cache, "lease/")
    again = sweep(preset("A"), GRID, BOTH, cache=Cache(tmp_path))
    assert counter["lane_frequencies"] == 2 * len(GRID)
    _same(first, again)
    # only the missing direction of a partly cached request is computed
    sweep(preset("A"), GRID, UP, cache=cache)
    assert counter["lane_frequencies"] == 2 * len(GRID)


def test_key_covers_parameters_settings_grid_and_model_version(tmp_path, counter, monkeypatch):
    cache = Cache(tmp_path)
    sweep(preset("A"), GRID, UP, cache=cache)
    n = counter["lane_frequencies"]
    sweep(preset("A", nu_x=0.5), GRID, UP, cache=cache)  # ν_x is set by the grid: same sweep
    assert counter["lane_frequencies"] == n
    variants = [
        (preset("A", E_ex=0.011), GRID, KW),
        (preset("A", zeta=(0.0348, 0.0348, 0.035, 0.035, 0.036)), GRID, KW),
        (preset("A"), GRID[:-1], KW),
        (preset("A"), GRID, dict(KW, t_per=50.0)),
        (preset("A"), GRID, dict(KW, seed=2e-4)),
        (preset("A"), GRID, dict(KW, tail_fraction=0.2)),
    ]
    for p, grid, kw in variants:
        before = counter["lane_frequencies"]
        sweep(p, grid, SweepSettings(direction="up", **kw), cache=cache)
        assert counter["lane_frequencies"] == before + len(grid)
    monkeypatch.setattr(slosh_core.versions, "MODEL_VERSION", slosh_core.versions.MODEL_VERSION + "-next")
    before = counter["lane_frequencies"]
    sweep(preset("A"), GRID, UP, cache=cache)
    assert counter["lane_frequencies"] == before + len(GRID)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "pickle", "other_key", "bad_shape"])
def test_corrupt_entry_is_recomputed_not_a_crash(tmp_path, counter, damage):
    cache = Cache(tmp_path)
    first = sweep(preset("A"), GRID, UP, cache=cache)
    (key,) = _keys(cache)
    blob = cache.raw().get(key)
    bad = {
        "garbage": b"\x00not an npz at all",
        "truncated": blob[: len(blob) // 2],
        "pickle": {"amp": [1, 2, 3]},
        "other_key": encode("sweep/other", *decode(key, blob)),
        "bad_shape": encode(key, {**decode(key, blob)[0], "amp": np.zeros((2, 2))}, decode(key, blob)[1]),
    }[damage]
    cache.raw().set(key, bad)
    n = counter["lane_frequencies"]
    again = sweep(preset("A"), GRID, UP, cache=cache)
    assert counter["lane_frequencies"] == n + len(GRID)
    _same(first, again)
    assert cache.get(key) is not None  # the recomputed entry replaced the damaged one


def test_concurrent_requests_in_one_process_compute_once(tmp_path, counter, monkeypatch):
    counter["delay"] = 0.05
    roles = []
    real_claim = Cache.claim

    def spy(self, key):
        role, future = real_claim(self, key)
        roles.append(role)
        return role, future

    monkeypatch.setattr(Cache, "claim", spy)
    cache = Cache(tmp_path)
    results, errors = [None, None], []
    start = threading.Barrier(2)

    def request(i):
        try:
            start.wait()
            if i == 1:
                time.sleep(0.05)  # let the first request claim the lanes
            results[i] = sweep(preset("A"), GRID, BOTH, cache=cache)
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=request, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors
    assert counter["lane_frequencies"] == 2 * len(GRID)
    assert roles.count("owner") == 2 and roles.count("thread") == 2  # the second waited on the first's futures
    _same(results[0], results[1])


def _request_in_process(directory, queue):
    import slosh_core.sweeps.algorithm as sm
    from slosh_core import preset, sweep
    from slosh_core.cache import Cache
    from slosh_core.sweeps import SweepSettings

    n = {"lane_frequencies": 0}
    real = sm.integrate_lanes

    def counted(params, y0, *args, **kwargs):
        n["lane_frequencies"] += len(y0)
        time.sleep(0.25)  # long enough for the two requests to overlap
        return real(params, y0, *args, **kwargs)

    sm.integrate_lanes = counted
    res = sweep(preset("A"), GRID, SweepSettings(**KW), cache=Cache(directory))
    queue.put((n["lane_frequencies"], res["up"].amplitude["q1"].tolist()))


def test_concurrent_requests_in_two_processes_compute_once(tmp_path):
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    procs = [ctx.Process(target=_request_in_process, args=(str(tmp_path), queue)) for _ in range(2)]
    for p in procs:
        p.start()
    out = [queue.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(30)
    assert sum(n for n, _ in out) == 2 * len(GRID)  # one process computed, the other read the result
    assert out[0][1] == out[1][1]


def test_a_dead_owner_s_lease_expires_and_a_waiter_takes_over(tmp_path, counter):
    cache = Cache(tmp_path, lease=0.5)
    probe = Cache(tmp_path)
    sweep(preset("A"), GRID, UP, cache=probe)  # learn the key, then forget the result
    (key,) = _keys(probe)
    probe.clear()
    cache.raw().add("lease/" + key, "some-host:999999:dead", expire=0.5)
    n = counter["lane_frequencies"]
    t0 = time.perf_counter()
    res = sweep(preset("A"), GRID, UP, cache=cache)
    assert time.perf_counter() - t0 >= 0.3  # it waited for the lease to expire …
    assert counter["lane_frequencies"] == n + len(GRID) and res["up"].ok.all()  # … then computed it


def test_cancel_keeps_finished_frequencies_and_the_next_call_resumes(tmp_path, counter):
    cache = Cache(tmp_path)
    token = CancelToken()
    seen = []

    def progress(done, total, message):
        seen.append(done)
        if done >= 4:  # two frequencies of both lanes
            token.cancel()

    grid = [0.80, 0.82, 0.84, 0.86, 0.88, 0.90]
    with pytest.raises(Cancelled):
        sweep(preset("A"), grid, BOTH, cache=cache, progress=progress, cancel=token, chunk=2)
    assert counter["lane_frequencies"] == 4
    assert len(_keys(cache, "partial/")) == 2 and not _keys(cache, "sweep/") and not _keys(cache, "lease/")
    resumed = sweep(preset("A"), grid, BOTH, cache=cache, chunk=2)
    assert counter["lane_frequencies"] == 4 + 2 * (len(grid) - 2)  # only the unfinished frequencies ran
    assert not _keys(cache, "partial/") and len(_keys(cache, "sweep/")) == 2
    _same(resumed, sweep(preset("A"), grid, BOTH, cache=False))  # bit-identical to an uninterrupted run


def test_cache_false_writes_nothing_and_env_sets_the_default_location(tmp_path, monkeypatch):
    monkeypatch.setenv("SLOSH_CACHE_DIR", str(tmp_path / "env"))
    assert resolve_cache(False) is None
    store = resolve_cache(None)
    assert store.directory == tmp_path / "env"
    sweep(preset("A"), GRID[:2], UP, cache=False)
    assert not _keys(store)
    sweep(preset("A"), GRID[:2], UP)
    assert len(_keys(store)) == 1
    explicit = resolve_cache(None, cache_dir=tmp_path / "flag")
    assert explicit.directory == tmp_path / "flag"


def test_a_cache_that_cannot_store_warns_and_the_sweep_still_returns(tmp_path, monkeypatch):
    def broken(self, items, delete=()):
        raise OSError("disk full")

    monkeypatch.setattr(Cache, "put_many", broken)
    with pytest.warns(RuntimeWarning, match="could not store"):
        res = sweep(preset("A"), GRID, UP, cache=Cache(tmp_path))
    assert res["up"].ok.all()
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x")
    with pytest.raises(ValueError, match="cache_dir"):
        sweep(preset("A"), GRID, UP, cache_dir=not_a_dir)


# -- faults heal by themselves (issue 16) ------------------------------------------------------------

def _fill(directory):
    """Store the UP sweep of GRID in ``directory``; return it."""
    cache = Cache(directory)
    res = sweep(preset("A"), GRID, UP, cache=cache)
    cache.close()
    return res


def _runtime_warnings(record, fragment):
    return [w for w in record if issubclass(w.category, RuntimeWarning) and fragment in str(w.message)]


@pytest.mark.parametrize("damage", ["garbage", "truncated"])
def test_a_corrupt_index_is_moved_aside_and_rebuilt_with_one_warning(tmp_path, counter, damage):
    first = _fill(tmp_path)
    db = tmp_path / "cache.db"
    data = db.read_bytes()
    bad = b"not a database " * 1000 if damage == "garbage" else data[: len(data) // 2]
    db.write_bytes(bad)
    n = counter["lane_frequencies"]
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        res = sweep(preset("A"), GRID, UP, cache_dir=tmp_path)  # used to fail: "not a database" / "malformed"
        again = sweep(preset("A"), GRID, UP, cache_dir=tmp_path)
    assert len(_runtime_warnings(record, "moved")) == 1 and len(record) == 1
    (kept,) = tmp_path.glob("cache.db.corrupt-*")
    assert kept.read_bytes() == bad  # kept for inspection
    assert counter["lane_frequencies"] == n + len(GRID)  # recomputed once, then from the rebuilt index
    _same(first, res)
    _same(first, again)


def test_a_full_disk_runs_that_call_uncached_and_the_next_call_uses_the_cache(tmp_path, counter, monkeypatch):
    import diskcache

    def full(*args, **kwargs):
        raise sqlite3.OperationalError("database or disk is full")

    cache = Cache(tmp_path)
    reference = sweep(preset("A"), GRID, UP, cache=False)
    n = counter["lane_frequencies"]
    with monkeypatch.context() as m:  # storing fails
        m.setattr(diskcache.Cache, "set", full)
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            res = sweep(preset("A"), GRID, UP, cache=cache)
    assert len(record) == 1 and "could not store" in str(record[0].message) and "full" in str(record[0].message)
    _same(reference, res)
    assert not _keys(cache) and not _keys(cache, "lease/")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _same(reference, sweep(preset("A"), GRID, UP, cache=cache))  # space is back: stored again …
        _same(reference, sweep(preset("A"), GRID, UP, cache=cache))  # … and read back
    assert counter["lane_frequencies"] == n + 2 * len(GRID) and len(_keys(cache)) == 1


def test_a_full_disk_when_taking_a_lease_still_runs(tmp_path, counter, monkeypatch):
    import diskcache

    def full(*args, **kwargs):
        raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(diskcache.Cache, "add", full)
    res = sweep(preset("A"), GRID, UP, cache=Cache(tmp_path))  # used to raise "database or disk is full"
    _same(sweep(preset("A"), GRID, UP, cache=False), res)


def test_a_full_disk_when_opening_runs_uncached_then_recovers(tmp_path, counter, monkeypatch):
    import diskcache

    def full(*args, **kwargs):
        raise sqlite3.OperationalError("database or disk is full")

    directory = tmp_path / "full"
    with monkeypatch.context() as m:
        m.setattr(diskcache.Cache, "__init__", full)
        with pytest.warns(RuntimeWarning, match="disk is full.*without a cache"):
            res = sweep(preset("A"), GRID, UP, cache_dir=directory)  # used to be a ValueError (exit 2)
    assert res["up"].ok.all()
    sweep(preset("A"), GRID, UP, cache_dir=directory)
    assert len(_keys(resolve_cache(None, cache_dir=directory))) == 1


_HOLD_A_LEASE = """
import sys, time
from slosh_core.cache import Cache
role, _ = Cache(sys.argv[1]).claim(sys.argv[2])
print(role, flush=True)
time.sleep(600)
"""


def test_a_lease_of_a_killed_owner_on_this_host_is_broken_not_waited_out(tmp_path, counter):
    probe = Cache(tmp_path)
    sweep(preset("A"), GRID, UP, cache=probe)  # learn the key, then forget the result
    (key,) = _keys(probe)
    probe.clear()
    owner = subprocess.Popen([sys.executable, "-c", _HOLD_A_LEASE, str(tmp_path), key], stdout=subprocess.PIPE,
                             text=True)
    try:
        assert owner.stdout.readline().strip() == "owner"
        assert _keys(probe, "lease/")
    finally:
        owner.send_signal(signal.SIGKILL)
        owner.wait(30)
    n = counter["lane_frequencies"]
    t0 = time.perf_counter()
    res = sweep(preset("A"), GRID, UP, cache=Cache(tmp_path))  # the lease has 60 s left
    assert time.perf_counter() - t0 < 5
    assert counter["lane_frequencies"] == n + len(GRID) and res["up"].ok.all()


def test_a_live_owner_s_lease_is_kept_and_a_long_wait_says_what_it_waits_for(tmp_path, counter, caplog):
    probe = Cache(tmp_path)
    sweep(preset("A"), GRID, UP, cache=probe)
    (key,) = _keys(probe)
    probe.clear()
    owner = f"{os.uname().nodename}:{os.getpid()}:elsewhere"  # alive: this very process, another cache
    probe.raw().add("lease/" + key, owner, expire=1.6)
    messages = []
    with caplog.at_level(logging.WARNING, logger="slosh_core.sweeps.runner"):
        sweep(preset("A"), GRID, UP, cache=Cache(tmp_path), progress=lambda d, t, m: messages.append(m))
    assert any(f"waiting for process {owner}" in m and "lease runs out in" in m for m in messages)
    (logged,) = [r.getMessage() for r in caplog.records if "waiting for" in r.getMessage()]
    assert owner in logged and "s so far" in logged

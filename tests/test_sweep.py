"""Experiment-simulating sweeps: equal to a chain of simulate() calls, hysteresis, re-seed, stops, CLI."""

import json
import math

import numpy as np
import pytest

from slosh_core import MODE_SETS, preset, simulate
from slosh_core.cli import main
from slosh_core.paper import fig11_params
from slosh_core.sweeps import (
    SKIPPED,
    SweepResults,
    SweepSettings,
    frequency_grid,
    sweep,
    sweep_many,
)

NAMES = ("X", "q1", "q2", "q3", "q4", "q5")


def _chain(p, grid, t_per, dt, seed, tail_fraction, phase):
    """The algorithm written out with simulate(): each frequency continues the last state and clock."""
    n_steps = int(round(t_per / dt))
    tail = max(1, int(round(tail_fraction * n_steps)))
    y, t, nu_old = np.zeros(12), 0.0, None
    rows = []
    for nu in grid:
        y = y.copy()
        y[2] = math.copysign(max(abs(y[2]), seed), y[2])  # re-seed q2
        if phase == "continuous" and nu_old is not None:
            t = math.fmod(nu_old * t, 2 * math.pi) / nu
        res = simulate(p.replace(nu_x=nu), t_start=t, t_end=t + t_per, dt=dt, initial=y)
        P, V = res.P[-tail:], res.V[-tail:]
        row = {name: np.max(np.abs(P[:, i])) for i, name in enumerate(NAMES)}
        row["eta"] = np.max(np.abs(res.eta[-tail:]))
        row["r2"] = np.mean(np.hypot(P[:, 2], V[:, 2] / nu))
        row["r5"] = np.mean(np.hypot(P[:, 5], V[:, 5] / nu))
        rows.append(row)
        y, t, nu_old = res.final_state, res.t[-1], nu
    return rows, y, t


@pytest.mark.parametrize("phase", ["continuous", "time"])
def test_rows_equal_an_independent_chain_of_simulate_calls(phase):
    p = preset("A")
    grid = [0.84, 0.86, 0.88]
    res = sweep(p, grid, SweepSettings(t_per=60.0, dt=0.1, seed=1e-3, tail_fraction=0.2, phase=phase), cache=False)
    assert isinstance(res, SweepResults) and list(res) == ["up", "down"]
    for direction, order in (("up", grid), ("down", grid[::-1])):
        expected, y_end, t_end = _chain(p, order, 60.0, 0.1, 1e-3, 0.2, phase)
        got = res[direction]
        np.testing.assert_array_equal(got.nu_x, order)
        for k, row in enumerate(got.rows()):
            assert row["nu_x"] == order[k] and row["stopped"] is None
            for name, value in expected[k].items():
                assert row[name] == pytest.approx(value, rel=1e-9, abs=1e-15), (direction, k, name)
        np.testing.assert_allclose(got.final_state, y_end, rtol=1e-9, atol=1e-15)
        assert got.t_final == pytest.approx(t_end, rel=1e-12)


def test_rows_have_the_documented_keys_and_arrays_are_read_only():
    res = sweep(preset("A"), [0.8, 0.85], SweepSettings(direction="up", t_per=20.0, dt=0.1), cache=False)["up"]
    rows = res.rows()
    assert list(rows[0]) == ["nu_x", *NAMES, "eta", "r2", "r5", "planar", "stopped"]
    assert set(res.amplitude) == {*NAMES, "eta"}
    with pytest.raises(ValueError):
        res.amplitude["q1"][0] = 1.0


def test_up_and_down_differ_for_system_b_without_baffle_and_the_baffle_removes_it():
    """Hysteresis: sweeping down keeps the nonplanar branch over 0.80–0.84 where sweeping up stays planar."""
    grid = frequency_grid(0.79, 0.87, 0.01)
    plain, baffled = sweep_many([preset("B"), preset("B", baffle=True)], grid, SweepSettings(t_per=2500.0, dt=0.5),
                                cache=False)
    up, down = plain["up"], plain["down"]
    band = (grid >= 0.80 - 1e-9) & (grid <= 0.84 + 1e-9)
    down_by_nu = {nu: k for k, nu in enumerate(down.nu_x)}
    for k in np.flatnonzero(band):
        j = down_by_nu[grid[k]]
        assert up.planar[k] and not down.planar[j], grid[k]
        assert down.amplitude["q2"][j] > 0.05 > 1e-3 > up.amplitude["q2"][k]
        assert down.amplitude["q1"][j] < up.amplitude["q1"][k]
    # with the ring baffle the sloshing stays planar and its primary amplitude smaller in both directions
    def primary(r, d):
        return np.hypot(r[d].amplitude["q1"], r[d].amplitude["q2"])

    for d in ("up", "down"):
        assert baffled[d].planar.all()
        assert np.all(primary(baffled, d) < primary(plain, d))


def test_reseed_lets_the_nonplanar_instability_appear():
    """System A, E_ex = 0.010: planar at ν_x = 0.80, nonplanar at 0.90 — but only with the re-seed."""
    p = preset("A", E_ex=0.010)
    seeded = sweep(p, [0.80, 0.90], SweepSettings(direction="up", t_per=500.0, dt=0.1), cache=False)["up"]
    assert seeded.planar.tolist() == [True, False]
    assert seeded.amplitude["q2"][0] < 1e-8 and seeded.radii["q2"][1] > 0.1 and seeded.radii["q5"][1] > 0.01
    exact = sweep(p, [0.80, 0.90], SweepSettings(direction="up", t_per=500.0, dt=0.1, seed=0.0), cache=False)["up"]
    assert exact.planar.all() and np.all(exact.amplitude["q2"] == 0.0) and np.all(exact.radii["q5"] == 0.0)


def test_batched_lanes_equal_separate_sweeps():
    a, b = preset("A", E_ex=0.004), preset("B", baffle=True)
    settings = SweepSettings(t_per=30.0, dt=0.1)
    both = sweep_many([a, b], [0.7, 0.9], settings, cache=False)
    for p, res in zip([a, b], both):
        alone = sweep(p, [0.7, 0.9], settings, cache=False)
        for d in ("up", "down"):
            for name in (*NAMES, "eta"):
                np.testing.assert_array_equal(res[d].amplitude[name], alone[d].amplitude[name])


def test_partial_results_grow_round_by_round_and_end_equal_to_the_result():
    a, b = preset("A", E_ex=0.004), preset("B", baffle=True)
    settings, grid = SweepSettings(t_per=30.0, dt=0.1), [0.7, 0.75, 0.8, 0.85, 0.9]
    seen = []
    both = sweep_many([a, b], grid, settings, cache=False, chunk=1, partial=seen.append)
    counts = [[int(np.isfinite(r[d].amplitude["X"]).sum()) for r in results for d in ("up", "down")] for results in seen]
    assert counts == [[k] * 4 for k in range(1, 6)]  # one frequency per round, every lane
    first = seen[0][0]["up"]
    assert list(first.status) == [0, -1, -1, -1, -1] and first.messages[1] == "not computed yet"
    for part, final in zip(seen[-1], both):
        for d in ("up", "down"):
            np.testing.assert_array_equal(part[d].amplitude["q2"], final[d].amplitude["q2"])
            np.testing.assert_array_equal(part[d].status, final[d].status)
    assert not np.shares_memory(seen[-1][0]["up"].amplitude["X"], both[0]["up"].amplitude["X"])
    with pytest.raises(ValueError, match="partial"):
        sweep_many([a], grid, settings, cache=False, partial="print")


def test_six_and_seven_dof_lanes_run_in_one_call_and_agree_where_the_motion_is_planar():
    six, seven = preset("A"), preset("A", y_free=True)
    r6, r7 = sweep_many([six, seven], [0.70, 0.80], SweepSettings(direction="up", t_per=300.0, dt=0.1), cache=False)
    assert "Y" not in r6["up"].amplitude and list(r7["up"].amplitude)[:3] == ["X", "Y", "q1"]
    assert r7["up"].planar.all() and r7["up"].amplitude["Y"][-1] < 1e-6
    for name in ("X", "q1", "q3", "q4", "eta"):
        np.testing.assert_allclose(r7["up"].amplitude[name], r6["up"].amplitude[name], rtol=1e-6)


@pytest.mark.parametrize("on_stop", ["end", "restart"])
def test_a_stopped_lane_is_reported_per_frequency_and_others_go_on(on_stop):
    grid = [0.6, 0.84, 1.2]
    strong, weak = preset("A"), preset("A", E_ex=0.001)
    settings = SweepSettings(direction="up", t_per=300.0, dt=0.1, amplitude_bound=0.1, on_stop=on_stop)
    res = sweep_many([strong, weak], grid, settings, cache=False)
    s, w = res[0]["up"], res[1]["up"]
    assert w.stopped is None and w.ok.all()
    assert s.status[0] == 0 and s.status[1] == 3
    rows = s.rows()
    assert math.isnan(rows[1]["q1"]) and rows[1]["planar"] is None
    assert "amplitude bound" in rows[1]["stopped"] and "nu_x = 0.84" in rows[1]["stopped"]
    assert s.stopped == rows[1]["stopped"]
    if on_stop == "end":
        assert s.status[2] == SKIPPED and math.isnan(rows[2]["X"]) and "not computed" in rows[2]["stopped"]
    else:
        assert s.status[2] == 0 and rows[2]["stopped"] is None and rows[2]["q1"] < 0.1
        assert "restarts from rest" in rows[1]["stopped"]


def test_bad_arguments_name_the_parameter():
    p = preset("A")
    for kwargs, fragment in [
        (dict(nu_grid=[0.9, 0.8]), "strictly increasing"),
        (dict(nu_grid=[0.0, 0.8]), "nu_grid"),
        (dict(nu_grid=[]), "nonempty"),
        (dict(nu_grid=[0.8], direction="sideways"), "direction"),
        (dict(nu_grid=[0.8], dt=0.3, t_per=1.0), "whole steps"),
        (dict(nu_grid=[0.8], seed=-1.0), "seed"),
        (dict(nu_grid=[0.8], tail_fraction=0.0), "tail_fraction"),
        (dict(nu_grid=[0.8], phase="random"), "phase"),
    ]:
        with pytest.raises(ValueError, match=fragment):
            sweep(p, kwargs.pop("nu_grid"), SweepSettings(**kwargs), cache=False)
    with pytest.raises(ValueError, match="nu_step"):
        frequency_grid(0.5, 1.3, 0.0)
    np.testing.assert_array_equal(frequency_grid(0.5, 0.53, 0.01), [0.5, 0.51, 0.52, 0.53])


def test_fig11_set_is_eight_lanes_of_system_b():
    ps = fig11_params()
    assert len(ps) == 4 and {(p.baffle, p.zeta_x) for p in ps} == {(False, 0.098), (False, 0.15), (True, 0.098),
                                                                   (True, 0.15)}
    assert all(p.mu == 0.8253 and p.nu1 == 0.8495 for p in ps)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_sweep_json_shape_and_csv(capsys, tmp_path):
    csv_file = tmp_path / "s.csv"
    code, out, err = run(capsys, "sweep", "--preset", "B", "--nu-from", "0.8", "--nu-to", "0.82", "--nu-step", "0.01",
                         "--t-per", "50", "--dt", "0.5", "--direction", "both", "--baffle", "--zeta-x", "0.15",
                         "--json", "--csv", str(csv_file), "--cache-dir", str(tmp_path / "cache"))
    assert code == 0, err
    data = json.loads(out)
    assert set(data) >= {"up", "down", "params"}
    assert data["params"]["baffle"] is True and data["params"]["zeta_x"] == 0.15
    assert [r["nu_x"] for r in data["up"]] == [0.8, 0.81, 0.82] and [r["nu_x"] for r in data["down"]] == [0.82, 0.81, 0.8]
    for r in data["up"] + data["down"]:
        assert set(r) == {"nu_x", "X", "q1", "q2", "q3", "q4", "q5", "eta", "r2", "r5", "planar", "stopped", "validity"}
        assert isinstance(r["planar"], bool) and r["q1"] > 0
    lines = csv_file.read_text().splitlines()
    assert lines[0].startswith("direction,nu_x,X,q1") and len(lines) == 7
    # the same request again comes from the cache and gives the same numbers
    code2, out2, _ = run(capsys, "sweep", "--preset", "B", "--nu-from", "0.8", "--nu-to", "0.82", "--t-per", "50",
                         "--baffle", "--zeta-x", "0.15", "--json", "--cache-dir", str(tmp_path / "cache"))
    assert code2 == 0 and json.loads(out2)["up"] == data["up"]


def test_cli_sweep_stopped_rows_are_null_and_exit_3(capsys):
    code, out, err = run(capsys, "sweep", "--preset", "A", "--nu-from", "0.6", "--nu-to", "1.2", "--nu-step", "0.24",
                         "--t-per", "300", "--dt", "0.1", "--direction", "up", "--E-ex", "0.2", "--json", "--no-cache")
    assert code == 3 and "stopped" in err
    rows = json.loads(out)["up"]
    assert any(r["stopped"] for r in rows)
    assert all(r["q1"] is None for r in rows if r["stopped"])


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--nu-step", "0"], "nu_step = 0.0"),
        (["--nu-step", "-0.01"], "nu_step"),
        (["--nu-from", "1.0", "--nu-to", "0.5"], "nu_to = 0.5"),
        (["--nu-from", "1.0", "--nu-to", "1.0"], "nu_to"),
        (["--nu-from", "0"], "nu_from = 0.0"),
        (["--dt", "0"], "dt"),
        (["--t-per", "-5"], "t_per"),
        (["--tail-fraction", "2"], "tail_fraction"),
        (["--zeta-x", "-1"], "zeta_x"),
        (["--scheduler", "nowhere"], "scheduler"),
    ],
)
def test_cli_sweep_bad_value_exits_2_with_one_line(capsys, argv, fragment):
    code, out, err = run(capsys, "sweep", "--no-cache", "--t-per", "1", "--dt", "0.5", *argv)
    assert code == 2 and fragment in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_an_eight_mode_sweep_records_every_coordinate_and_names_the_new_radii():
    """MODE_SETS['8'] adds (1,2,cos), (1,2,sin), (0,2,cos) as q6, q7, q8: their statistics are recorded and
    the rows name the radius of the new sin mode r7; the extra modes only correct the paper's five slightly."""
    modes = MODE_SETS["8"]
    eight = preset("A", modes=modes, zeta=(0.0348, 0.0348) + (0.035,) * 6)
    settings = SweepSettings(direction="up", t_per=300.0, dt=0.1)
    res = sweep(eight, [0.80, 0.90], settings, cache=False)["up"]
    names = ("X", *(f"q{i}" for i in range(1, 9)))
    assert tuple(res.amplitude) == (*names, "eta") and res.dof_names == names and res.track == ("q2", "q5", "q7")
    rows = res.rows()
    assert list(rows[0]) == ["nu_x", *names, "eta", "r2", "r5", "r7", "planar", "stopped"]
    for name in ("q6", "q7", "q8"):
        assert np.all(np.isfinite(res.amplitude[name])) and np.all(np.isfinite(res.radii[name]))
    assert np.all(res.amplitude["q6"] > 0) and np.all(res.amplitude["q8"] > 0)
    assert np.all(res.amplitude["q6"] < 0.1 * res.amplitude["q1"])
    assert res.planar.tolist() == [True, False]  # the band of swirling motion is still there
    five = sweep(preset("A"), [0.80], settings, cache=False)["up"]
    assert res.amplitude["q1"][0] == pytest.approx(five.amplitude["q1"][0], rel=1e-2)

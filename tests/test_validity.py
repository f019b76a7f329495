"""Validity of results: wall wave, slope and class, and where the class changes."""

import math

import numpy as np
import pytest

from slosh_core import build_model, preset, simulate
from slosh_core.periodic import periodic_orbit
from slosh_core.validity import (
    PLANAR_SLOPE_PER_WALL,
    SLOPE_LIMITS,
    WALL_LIMITS,
    classify,
    of_amplitudes,
    of_orbit,
    of_simulation,
    of_states,
    of_sweep,
)

SEEDS = {"q2": 0.01, "q5": 0.001}


def test_small_amplitude_run_is_inside():
    v = of_simulation(simulate(preset("A", nu_x=0.8, E_ex=0.0005), t_end=500, dt=0.1, initial=SEEDS))
    assert v.cls == "inside" and 0 < v.max_wall_wave_over_a < 0.05
    assert v.to_dict() == {"max_wall_wave_over_a": v.max_wall_wave_over_a, "max_slope": v.max_slope, "class": "inside"}


def test_papers_headline_comparison_is_not_inside():
    res = simulate(preset("A", nu_x=0.9, E_ex=0.010), t_end=2000, dt=0.1, initial=SEEDS)
    whole, tail = of_simulation(res), of_simulation(res, tail_fraction=0.1)
    assert whole.cls != "inside" and tail.cls != "inside"
    assert tail.max_wall_wave_over_a > 1.0  # the swirl's wall wave exceeds the radius
    assert whole.max_wall_wave_over_a >= tail.max_wall_wave_over_a


@pytest.mark.parametrize("limits, measure", [(WALL_LIMITS, "wall"), (SLOPE_LIMITS, "slope")])
def test_class_changes_at_the_documented_limits(limits, measure):
    def cls(x):
        return classify(x, 0.0).cls if measure == "wall" else classify(0.0, x).cls

    lo, hi = limits
    assert [cls(lo * 0.999), cls(lo), cls(lo * 1.001), cls(hi), cls(hi * 1.001)] == [
        "inside", "inside", "marginal", "marginal", "outside"]
    assert cls(math.nan) == "outside"


def test_class_of_a_planar_wave_changes_where_its_wall_wave_crosses_the_limit():
    model = build_model(preset("A"))
    P = np.zeros(model.ndof)
    P[model.index("q1")] = 1.0
    unit = of_states(model, P).max_wall_wave_over_a  # η_w/a per unit q1
    # the pure planar wave has the slope the limits were carried over with
    assert of_states(model, P).max_slope / unit == pytest.approx(PLANAR_SLOPE_PER_WALL, rel=1e-3)
    for target, expected in [(0.149, "inside"), (0.151, "marginal"), (0.299, "marginal"), (0.301, "outside")]:
        assert of_states(model, P * target / unit).cls == expected


def test_orbit_validity_is_that_of_its_period():
    orbit = periodic_orbit(preset("A", nu_x=0.8, E_ex=0.001))
    v = of_orbit(orbit)
    assert v.cls == "inside"
    assert v.max_wall_wave_over_a == pytest.approx(orbit.amplitudes["eta"] / 0.5, rel=2e-3)  # planar: crest at θ = 0


def test_bound_from_amplitudes_is_exact_for_planar_and_above_for_swirl():
    for nu, exact_expected in [(0.8, True), (0.9, False)]:
        p = preset("A", nu_x=nu, E_ex=0.004)
        res = simulate(p, t_end=2000, dt=0.1, initial=SEEDS)
        exact = of_simulation(res, tail_fraction=0.1)
        bound = of_amplitudes(p, res.tail_max())
        assert bound.bound
        assert bound.max_wall_wave_over_a >= exact.max_wall_wave_over_a * (1 - 1e-3)
        assert bound.max_slope >= exact.max_slope * (1 - 1e-2)
        if exact_expected:
            assert bound.max_wall_wave_over_a == pytest.approx(exact.max_wall_wave_over_a, rel=0.05)
        else:
            assert bound.max_wall_wave_over_a <= math.sqrt(2) * 1.3 * exact.max_wall_wave_over_a


def _cli_json(capsys, *argv):
    from slosh_core.cli import main

    assert main([*argv, "--json"]) == 0
    import json

    return json.loads(capsys.readouterr().out)


def test_cli_simulate_and_periodic_report_validity(capsys):
    out = _cli_json(capsys, "simulate", "--preset", "A", "--nu-x", "0.9", "--E-ex", "0.01", "--t-end", "2000",
                    "--dt", "0.1", "--q2", "0.01", "--q5", "0.001")
    assert set(out["validity"]) == {"max_wall_wave_over_a", "max_slope", "class"}
    assert out["validity"]["class"] == "outside" and out["validity_tail"]["class"] == "outside"
    small = _cli_json(capsys, "periodic", "--preset", "A", "--nu-x", "0.8", "--E-ex", "0.001")
    orbit = periodic_orbit(preset("A", nu_x=0.8, E_ex=0.001))
    assert small["validity"] == of_orbit(orbit).to_dict()
    assert small["validity"]["class"] == "inside"


def test_cli_sweep_rows_carry_their_bound_validity(capsys, tmp_path):
    from slosh_core import SweepSettings, sweep

    argv = ["sweep", "--preset", "A", "--E-ex", "0.0005", "--nu-from", "0.7", "--nu-to", "0.9", "--nu-step", "0.1",
            "--t-per", "300", "--dt", "0.1", "--no-cache"]
    out = _cli_json(capsys, *argv)
    res = sweep(preset("A", E_ex=0.0005), [0.7, 0.8, 0.9], SweepSettings(t_per=300, dt=0.1), cache=False)
    for d in ("up", "down"):
        expected = [v.to_dict() for v in of_sweep(res[d])]
        assert [row["validity"] for row in out[d]] == expected
        assert all(v["bound"] and v["class"] == "inside" for v in expected)
    csv_path = tmp_path / "rows.csv"
    from slosh_core.cli import main

    assert main([*argv, "--csv", str(csv_path)]) == 0
    header = csv_path.read_text().splitlines()[0].split(",")
    assert header[-3:] == ["wall_wave_over_a_bound", "slope_bound", "validity"]


@pytest.mark.parametrize("name", ["A", "B"])
def test_planar_map_equals_the_periodic_orbits_validity(name):
    from slosh_core.bifurcation.plane_validity import planar_validity_map

    p = preset(name)
    m = planar_validity_map(p, [0.8, 0.95], [0.001, 0.004])
    for i, E in enumerate(m.E_ex):
        for j, nu in enumerate(m.nu_x):
            v = of_orbit(periodic_orbit(p.replace(nu_x=float(nu), E_ex=float(E))))
            assert m.wall[i, j] == pytest.approx(v.max_wall_wave_over_a, rel=1e-3)
            assert m.cls[i][j] == v.cls
    if name == "A":
        assert m.cls[0][0] == "inside" and m.cls[1][0] == "marginal"  # the class changes with the forcing
    with pytest.raises(ValueError, match="non-empty 1-D grids"):
        planar_validity_map(p, [0.8, math.nan], [0.001])

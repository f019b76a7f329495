"""Bounded work (issue 16): the RK4 step-size check, the history's sample limit and the lane-step budget,
all refused before any step with a message naming the limit and how to raise it."""

import time

import numpy as np
import pytest

from slosh_core import preset
from slosh_core.engine import MAX_LANE_STEPS, RK4_STABILITY_LIMIT, STEP_MARGIN, check_step, stiffest_rate
from slosh_core.equations import build_model
from slosh_core.integrate import MAX_SAMPLES, simulate
from slosh_core.params import MODE_SETS
from slosh_core.periodic import periodic_orbit
from slosh_core.sweeps import SweepSettings, frequency_grid, sweep, sweep_many


def test_stiffest_rate_is_the_largest_linear_frequency_without_damping():
    p = preset("A", zeta=(0.0,) * 5, zeta_x=0.0)
    from slosh_core.linear import linear_frequencies

    rate, _ = stiffest_rate(build_model(p))
    assert rate == pytest.approx(max(linear_frequencies(p).coupled), rel=1e-9)


def test_heavy_damping_makes_the_system_stiffer():
    light, _ = stiffest_rate(build_model(preset("A")))
    heavy, name = stiffest_rate(build_model(preset("A", zeta_x=10.0)))
    assert heavy > 10 * light and name == "X"


@pytest.mark.parametrize("dt", [5.0, 50.0])
def test_an_unstable_step_is_refused_before_any_step(dt):
    """Issue 16: --dt 5 ran and was blamed on the mass matrix leaving the expansion's validity."""
    with pytest.raises(ValueError, match=r"dt = .* RK4 is stable for \|λ dt\| <= 2.78 .* \|λ\| = 1.405 .* at most 1.78"):
        simulate(preset("A"), t_end=500.0, dt=dt)
    with pytest.raises(ValueError, match=r"dt = 5.0 is not allowed: RK4"):
        sweep(preset("A"), [0.9], SweepSettings(t_per=500.0, dt=5.0), cache=False)


def test_the_limit_follows_the_mode_set_and_dop853_has_none():
    p8 = preset("A", modes=MODE_SETS["8"], zeta=(0.035,) * 8)
    limit = STEP_MARGIN * RK4_STABILITY_LIMIT / stiffest_rate(build_model(p8))[0]
    check_step(p8, 0.99 * limit)
    with pytest.raises(ValueError, match="mostly q8"):
        check_step(p8, 1.01 * limit)
    assert simulate(preset("A"), t_end=20.0, dt=5.0, method="dop853").t[-1] == 20.0  # dt: the output interval


def test_the_shooting_step_sets_a_lowest_frequency():
    with pytest.raises(ValueError, match=r"nu_x = 0.05 is not allowed with steps_per_period = 16"):
        periodic_orbit(preset("A", nu_x=0.05), steps_per_period=16)


def test_a_history_beyond_max_samples_is_refused_at_once_unless_decimated_or_allowed():
    """Issue 16: t_end 1e7 allocated 8.9 GiB up front (MemoryError), 1e6 peaked at 1.3 GB."""
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"keeps 1e\+08 samples: at most max_samples = 1e\+06 .* --max-samples"):
        simulate(preset("A"), t_end=1e7, dt=0.1)
    assert time.perf_counter() - t0 < 2 and MAX_SAMPLES == 1_000_000
    with pytest.raises(ValueError, match="max_samples = 100"):
        simulate(preset("A"), t_end=20.0, dt=0.1, max_samples=100)
    thinned = simulate(preset("A"), t_end=20.0, dt=0.1, max_samples=101, record_every=2)
    full = simulate(preset("A"), t_end=20.0, dt=0.1)
    np.testing.assert_array_equal(thinned.P, full.P[::2])


def test_work_beyond_the_budget_is_refused_and_the_budget_is_a_parameter():
    with pytest.raises(ValueError, match=r"needs 1e\+06 lane-steps .* max_lane_steps = 1e\+05"):
        simulate(preset("A"), t_end=1e5, dt=0.1, max_lane_steps=1e5, record_every=10)
    with pytest.raises(ValueError, match=r"numpy engine.* needs 2e\+05 lane-steps"):
        simulate(preset("A"), t_end=20.0, dt=0.1, engine="numpy", max_lane_steps=1e5)
    with pytest.raises(ValueError, match=r"dop853 .* needs 4e\+06 lane-steps"):
        simulate(preset("A"), t_end=200.0, dt=0.1, method="dop853", max_lane_steps=1e6)


def test_a_sweep_beyond_the_budget_is_refused_before_any_work():
    """Issue 16: `slosh sweep --dt 1e-7` ran for more than 300 s with no progress in --json mode."""
    grid = frequency_grid(0.5, 1.3, 0.01)
    calls = []
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"this sweep \(2 lane\(s\) × 81 frequencies × 25000000000 steps .*"
                                         r"max_lane_steps = 2e\+08"):
        sweep(preset("A"), grid, SweepSettings(t_per=2500.0, dt=1e-7), cache=False,
              progress=lambda *a: calls.append(a))
    assert time.perf_counter() - t0 < 2 and not calls and MAX_LANE_STEPS == 2e8
    small = SweepSettings(t_per=10.0, dt=0.5, direction="up")
    with pytest.raises(ValueError, match=r"\(2 lane\(s\) × 3 frequencies × 20 steps"):
        sweep_many([preset("A"), preset("B")], [0.8, 0.9, 1.0], small, cache=False, max_lane_steps=100)
    assert len(sweep_many([preset("A"), preset("B")], [0.8, 0.9, 1.0], small, cache=False, max_lane_steps=120)) == 2


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(t_per=1e308), r"t_per = 1e\+308 is not allowed: .*\(0, 1e\+07\]"),
    (dict(t_per=float("inf")), "t_per = inf"),
    (dict(dt=1e-300), r"dt = 1e-300 is not allowed: .*\[1e-08, 1e\+07\]"),
])
def test_sweep_settings_bounds(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        SweepSettings(**kwargs)


@pytest.mark.parametrize("args, fragment", [
    ((0.5, 1e308, 0.01), r"nu_to = 1e\+308 is not allowed: .*\[0.01, 20\]"),
    ((1e-300, 1.3, 0.01), r"nu_from = 1e-300"),
    ((0.5, 1.3, 1e-320), r"nu_step = 1e-320 gives"),
])
def test_frequency_grid_bounds(args, fragment):
    """Issue 16: --nu-to 1e308 overflowed in round(), --nu-from 1e-300 printed an 8-line array."""
    with pytest.raises(ValueError, match=fragment):
        frequency_grid(*args)


def test_a_bad_grid_names_the_entry_in_one_line():
    with pytest.raises(ValueError) as info:
        sweep(preset("A"), np.linspace(1e-300, 1.0, 101), SweepSettings(t_per=10.0, dt=0.5), cache=False)
    assert "\n" not in str(info.value) and "entry 0" in str(info.value)

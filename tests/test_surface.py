"""The free surface rebuilt from the modal coordinates: wall values, volume, symmetry, crest motion."""

import numpy as np
import pytest

from slosh_core import build_model, preset, simulate
from slosh_core.equations import wall_height
from slosh_core.params import MODE_SETS
from slosh_core.surface import (
    PolarGrid,
    crest_angle,
    crest_motion,
    free_surface,
    mean_level,
    rotate_modal,
    surface_slope,
    wall_trace,
)


def _params(mode_set, **changes):
    modes = MODE_SETS[mode_set]
    return preset("A", modes=modes, zeta=(0.035,) * len(modes), **changes)


def _random_states(model, n=7, scale=0.05, seed=1):
    return scale * np.random.default_rng(seed).standard_normal((n, model.ndof))


@pytest.mark.parametrize("mode_set", list(MODE_SETS))
def test_surface_at_the_wall_on_the_axis_equals_the_reported_eta(mode_set):
    model = build_model(_params(mode_set))
    P = _random_states(model)
    eta = wall_height(model, P)
    grid = PolarGrid.build(24, 96)
    np.testing.assert_allclose(free_surface(model, P, grid)[:, -1, 0], eta, rtol=0, atol=1e-14)
    np.testing.assert_allclose(wall_trace(model, P, 96)[:, 0], eta, rtol=0, atol=1e-14)
    np.testing.assert_allclose(wall_trace(model, P, 96), free_surface(model, P, grid)[:, -1, :], atol=1e-14)


def test_surface_of_a_run_at_the_wall_equals_the_history_eta():
    p = preset("A", nu_x=0.9)
    res = simulate(p, t_end=100, dt=0.1, initial={"q2": 0.01, "q5": 0.001})
    np.testing.assert_allclose(wall_trace(build_model(p), res.P)[:, 0], res.eta, rtol=0, atol=1e-14)


@pytest.mark.parametrize("mode_set", list(MODE_SETS))
def test_mean_level_stays_zero_for_every_mode_set(mode_set):
    p = _params(mode_set, nu_x=0.86, E_ex=0.004)
    res = simulate(p, t_end=200, dt=0.1, initial={"q2": 0.01})
    model = build_model(p)
    level = mean_level(model, res.P)
    assert np.max(np.abs(res.eta)) > 0.05  # a real wave, not a flat surface
    assert np.max(np.abs(level)) < 1e-12


@pytest.mark.parametrize("mode_set", list(MODE_SETS))
def test_turning_a_state_by_90_degrees_turns_its_surface(mode_set):
    model = build_model(_params(mode_set))
    P = _random_states(model, seed=3)
    grid = PolarGrid.build(12, 96)
    turned = free_surface(model, rotate_modal(model, P), grid)
    # η'(θ) = η(θ − 90°): a shift of a quarter of the 96 angles
    np.testing.assert_allclose(turned, np.roll(free_surface(model, P, grid), 24, axis=-1), atol=1e-13)
    np.testing.assert_allclose(rotate_modal(model, P, 4), P, atol=1e-15)


def test_turning_the_paper_modes_is_the_models_symmetry():
    model = build_model(preset("A"))
    P = _random_states(model, n=1)[0]
    q = P[1:]
    expected = np.concatenate([[P[0]], [-q[1], q[0], q[2], -q[3], -q[4]]])
    np.testing.assert_allclose(rotate_modal(model, P), expected, atol=0)


def test_swirl_crest_turns_once_per_period_and_planar_crest_stays_on_the_axis():
    seeds = {"q2": 0.01, "q5": 0.001}
    swirl_p, planar_p = preset("A", nu_x=0.9), preset("A", nu_x=0.8)
    model = build_model(swirl_p)
    swirl = simulate(swirl_p, t_end=2000, dt=0.1, initial=seeds)
    tail = slice(-700, None)  # 10 forcing periods of the settled response
    motion = crest_motion(swirl.t[tail], wall_trace(model, swirl.P[tail]), 0.9)
    assert motion.swirling and motion.monotonic
    assert abs(abs(motion.turns_per_period) - 1) < 1e-3
    assert motion.sense in ("clockwise", "counter-clockwise")
    assert "turn per forcing period" in motion.describe()

    planar = simulate(planar_p, t_end=2000, dt=0.1, initial=seeds)
    wall = wall_trace(model, planar.P[tail])
    theta = crest_angle(wall)
    assert np.all(np.abs(np.sin(theta)) < 1e-9)  # θ_c is 0 or π
    motion = crest_motion(planar.t[tail], wall, 0.8)
    assert not motion.swirling and motion.turns_per_period == 0 and motion.sense == "none"


def test_mirror_swirl_turns_the_other_way():
    p = preset("A", nu_x=0.9)
    model = build_model(p)
    runs = [simulate(p, t_end=1500, dt=0.1, initial={"q2": s * 0.01, "q5": s * 0.001}) for s in (1, -1)]
    senses = [crest_motion(r.t[-700:], wall_trace(model, r.P[-700:]), 0.9).sense for r in runs]
    assert sorted(senses) == ["clockwise", "counter-clockwise"]


def test_slope_of_one_planar_mode_is_steepest_at_the_centre():
    model = build_model(preset("A"))
    P = np.zeros(model.ndof)
    P[model.index("q1")] = 0.01
    slope = surface_slope(model, P, PolarGrid.build(24, 96))
    assert np.unravel_index(np.argmax(slope), slope.shape)[0] == 0


@pytest.mark.parametrize("n_r, n_theta", [(1, 96), (24, 4), (24.5, 96), (True, 96), (24, 10**6)])
def test_bad_grid_is_refused_with_a_message(n_r, n_theta):
    with pytest.raises(ValueError, match="is not allowed"):
        PolarGrid.build(n_r, n_theta)


def test_bad_states_are_refused_with_a_message():
    model = build_model(preset("A"))
    with pytest.raises(ValueError, match="last axis"):
        free_surface(model, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="not finite"):
        wall_trace(model, np.full(model.ndof, np.nan))
    with pytest.raises(ValueError, match="nu_x"):
        crest_motion(np.arange(3.0), np.zeros((3, 96)), 0.0)
    with pytest.raises(ValueError, match="at least 2 times"):
        crest_motion(np.arange(3.0), np.zeros((4, 96)), 0.9)

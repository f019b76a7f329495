"""The dashboard's state (app/state.py), run requests and guided examples: no browser, no server, no threads."""

import math

import param
import pytest

from app.examples import EXAMPLES, apply_example
from app.request import MAX_SAMPLES
from app.state import ALL_INITIAL_FIELDS as INITIAL_FIELDS
from app.state import (
    CUSTOM,
    INPUT_FIELDS,
    PRESET_FIELDS,
    AppState,
    matching_preset,
    preset_values,
)
from slosh_core import PRESETS, SystemParams, preset

pytestmark = pytest.mark.usefixtures("panel_state")


@pytest.fixture
def state():
    return AppState()


def test_every_input_is_bounded_and_documented(state):
    for name in INPUT_FIELDS:
        p = state.param[name]
        assert p.doc, name
        if isinstance(p, param.Number):
            lo, hi = p.bounds
            assert lo is not None and hi is not None, name
        else:
            assert isinstance(p, (param.Selector, param.Boolean)), name


def test_out_of_bounds_value_is_rejected_by_the_state(state):
    with pytest.raises(ValueError):
        state.nu_x = 5.0
    assert state.nu_x == 0.9


def test_defaults_are_system_a_with_the_papers_seeds(state):
    assert state.preset == "A"
    assert state.system_params() == preset("A")
    assert state.initial() == {"X": 0.0, "q1": 0.0, "q2": 0.01, "q3": 0.0, "q4": 0.0, "q5": 0.001}


def test_choosing_a_preset_sets_its_fields_and_keeps_the_excitation(state):
    state.nu_x = 0.8
    state.preset = "B"
    chosen = (state.d, state.h, state.mu, state.nu1, state.baffle_w, state.zeta_x)
    assert chosen == (29.2, 18.05, 0.8253, 0.8495, 1.35, 0.098)
    assert state.system_params() == preset("B", nu_x=0.8)


def test_changing_a_preset_field_switches_to_custom_only_if_it_differs(state):
    state.mu = PRESETS["A"].mu  # same value: still the preset
    assert state.preset == "A"
    state.mu = 0.2
    assert state.preset == CUSTOM
    state.mu = PRESETS["A"].mu  # back to A's values: A again
    assert state.preset == "A"


def test_an_edit_can_land_on_another_preset(state):
    state.h = PRESETS["A-h/a=2"].h
    assert state.preset == "A-h/a=2"


def test_excitation_and_model_options_are_not_part_of_a_preset(state):
    state.param.update(nu_x=0.8, E_ex=0.02, truncation="full")
    assert state.preset == "A"
    state.preset = "B"  # B defines its baffle: switching it on keeps the preset
    state.baffle = True
    assert state.preset == "B"


def test_ticking_the_baffle_of_a_system_without_one_installs_the_papers_ring_scaled_to_the_tank(state):
    assert (state.baffle_w, state.baffle_D) == (0.0, 0.0)  # system A has no baffle
    state.baffle = True
    assert (state.baffle_w, state.baffle_D) == (0.15, 0.15)  # B's 1.35, 1.50 cm over a = 14.6 cm, times 1.55 cm
    assert state.preset == "custom" and state.problem() == ""


def test_slider_values_are_kept_to_the_sliders_decimals(state):
    state.nu_x = 0.8 + 2 * 0.0025  # 0.8050000000000002, as a browser slider sends it back
    state.E_ex = 0.0115 + 1e-16
    assert (state.nu_x, state.E_ex) == (0.805, 0.0115)
    assert repr(state.nu_x) == "0.805"


def test_slider_rounding_noise_keeps_the_preset(state):
    state.preset = "B"
    state.zeta_x = 0.098 + 1e-17 + 0.1 - 0.1  # what a browser slider may send back
    assert state.preset == "B"


def test_selecting_custom_keeps_the_fields(state):
    state.preset = "B"
    state.preset = CUSTOM
    assert state.d == 29.2


def test_preset_values_cover_the_preset_fields():
    for name in PRESETS:
        assert set(preset_values(name)) == set(PRESET_FIELDS)
        assert matching_preset(preset_values(name)) == name


def test_the_state_refuses_a_ring_wider_than_the_tank_admits(state):
    with pytest.raises(ValueError, match="baffle_w.*at most 1.5"):
        state.baffle_w = 2.0  # w < a = 1.55 cm on a 0.05 cm step: at most 1.5
    with pytest.raises(ValueError, match="baffle_D.*at most 3.0"):
        state.baffle_D = 3.5
    state.d = 6.0
    state.baffle_w = 2.95
    state.preset = "A"  # the preset's own tank bounds its ring again
    assert state.param.baffle_w.bounds == (0.0, 1.5) and state.baffle_w == 0.0


def test_invalid_combination_gives_the_core_message(state):
    state.baffle_w = 1.5
    state.d = 2.0  # a = 1.0 cm: the ring is now wider than the radius
    message = state.problem()
    assert "baffle_w = 1.5" in message and "[0, 1)" in message
    with pytest.raises(ValueError, match="baffle_w"):
        state.system_params()
    with pytest.raises(ValueError, match="baffle_w"):
        state.run_request()
    state.baffle_w = 0.5
    assert state.problem() == ""


def test_run_request_carries_the_choices(state):
    state.param.update(t_end=50, dt=0.2, init_q2=0.02, init_X=0.001)
    request = state.run_request()
    assert request.params == state.system_params()
    assert (request.t_end, request.dt) == (50.0, 0.2)
    assert request.initial["q2"] == 0.02 and request.initial["X"] == 0.001
    assert request.record_every == 1


def test_long_runs_are_thinned_to_the_sample_limit(state):
    state.param.update(t_end=20000, dt=0.01)
    request = state.run_request()
    n_steps = round(request.t_end / request.dt)
    assert request.record_every > 1
    assert math.ceil(n_steps / request.record_every) <= MAX_SAMPLES


def test_step_sizes_divide_every_whole_end_time(state):
    for dt in state.param.dt.objects:
        for t_end in (10, 37, 601, 2500):
            assert abs(t_end / dt - round(t_end / dt)) < 1e-9 * t_end / dt


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda e: e.title)
def test_each_guided_example_sets_its_preset_and_settings(state, example):
    state.mode = "run live"
    state.preset = "B" if example.preset == "A" else "A"
    apply_example(state, example)
    assert state.mode == "recompute"
    for name, value in example.settings.items():
        assert getattr(state, name) == value, name
    base = {f: getattr(PRESETS[example.preset], f) for f in ("d", "h", "mu", "nu1", "B0")}
    assert {f: getattr(state, f) for f in base} == base
    assert isinstance(state.system_params(), SystemParams)
    assert example.look_for


def test_examples_match_the_paper():
    by_title = {e.title: e for e in EXAMPLES}
    ex1, ex2, ex3 = (by_title[t] for t in ("Example 1: A, ν_x = 0.80", "Example 2: A, ν_x = 0.90",
                                           "Example 3: A, ν_x = 0.90, at rest"))
    assert (ex1.settings["nu_x"], ex2.settings["nu_x"], ex3.settings["nu_x"]) == (0.80, 0.90, 0.90)
    assert ex1.settings["init_q2"] == 0.01 and ex1.settings["init_q5"] == 0.001
    assert all(ex3.settings[f] == 0.0 for f in INITIAL_FIELDS)
    fig11 = [e for e in EXAMPLES if e.title.startswith("Fig. 11")]
    assert {e.preset for e in fig11} == {"B"}
    assert {e.settings["baffle"] for e in fig11} == {True, False}
    assert {e.settings["zeta_x"] for e in fig11} == {0.098, 0.15}

"""The tank view's data, headless: what the browser combines into a frame is the free surface, the wall image is the
wall trace, the scrubber picks the nearest sample, the report is slosh_core's validity and crest motion, and bad
grid or time input gets the page's message.

The browser draws ``η = Σ_n q_n ψ_n`` from the mode shapes the server sends and the history columns; here that sum
is formed from the same arrays and compared with :func:`slosh_core.surface.free_surface`. Runs are short
(t_end ≤ 50, dt = 0.1), work runs inline.
"""

import numpy as np
import panel as pn
import pytest

from app.surface_data import (
    GRID_LIMITS,
    crest_of,
    modal_basis,
    run_report,
    sample_index,
    surface_limit,
    tail,
    tank_grid,
    tank_shape,
)
from app.views.simulation import simulation_view
from app.views.tank import WALL_ROWS, TankView
from slosh_core import build_model, preset, simulate
from slosh_core.params import MODE_SETS
from slosh_core.surface import PolarGrid, crest_motion, free_surface, wall_trace
from slosh_core.validity import of_simulation, of_states

pytestmark = pytest.mark.usefixtures("panel_state")




def combine(basis, columns: dict, index: int):
    """Return what the browser draws at sample ``index``: the mode shapes weighted by the history's columns."""
    q = np.array([columns[name][index] for name in basis.names])
    return np.tensordot(q, basis.surface, axes=1), q @ basis.wall


# --- the data functions ---------------------------------------------------------------------------------
@pytest.mark.parametrize("mode_set", list(MODE_SETS))
def test_frames_from_the_mode_shapes_equal_the_free_surface(mode_set):
    modes = MODE_SETS[mode_set]
    params = preset("A", modes=modes, zeta=(0.035,) * len(modes), nu_x=0.9)
    result = simulate(params, t_end=30, dt=0.1, initial={"q2": 0.01})
    model = build_model(params)
    grid = PolarGrid.build(24, 96)
    basis = modal_basis(model, grid)
    assert basis.names == tuple(f"q{k + 1}" for k in range(len(modes)))  # every mode, not the structure's X
    columns = {name: result.coordinate(name) for name in result.dof_names}
    for index in (0, 17, len(result.t) - 1):
        surface, wall = combine(basis, columns, index)
        np.testing.assert_allclose(surface, free_surface(model, result.P[index], grid), rtol=0, atol=1e-14)
        np.testing.assert_allclose(wall, wall_trace(model, result.P[index], 96), rtol=0, atol=1e-14)


def test_the_wall_image_rows_equal_the_wall_trace():
    params = preset("A", nu_x=0.9)
    result = simulate(params, t_end=40, dt=0.1, initial={"q2": 0.01, "q5": 0.001})
    model = build_model(params)
    basis = modal_basis(model, PolarGrid.build(8, 48))
    q = np.stack([result.coordinate(name) for name in basis.names], axis=1)
    np.testing.assert_allclose(q @ basis.wall, wall_trace(model, result.P, 48), rtol=0, atol=1e-14)


def test_the_scrubber_picks_the_nearest_sample():
    t = np.arange(0, 50.05, 0.1)
    assert sample_index(t, 0) == 0 and sample_index(t, 50.0) == len(t) - 1
    assert sample_index(t, 12.34) == 123 and sample_index(t, 12.36) == 124
    assert sample_index(t, -0.04) == 0 and sample_index(t, 50.04) == len(t) - 1  # within half a step of the ends
    assert sample_index(np.array([3.0]), 3.0) == 0


@pytest.mark.parametrize("time, words", [(60.0, "t = 60 is not allowed: the computed history spans t = 0 … 50"),
                                         (-1.0, "t = -1 is not allowed"), (float("nan"), "must be a number"),
                                         ("7", "must be a number")])
def test_a_time_outside_the_history_is_refused_with_its_value_and_the_span(time, words):
    with pytest.raises(ValueError, match="Tank view: time") as error:
        sample_index(np.arange(0, 50.05, 0.1), time)
    assert words in str(error.value)


def test_no_history_no_pick():
    with pytest.raises(ValueError, match="no computed history"):
        sample_index([], 1.0)


@pytest.mark.parametrize("n_r, n_theta, name", [(1, 96, "n_r"), (65, 96, "n_r"), (None, 96, "n_r"), (True, 96, "n_r"),
                                                (24, 7, "n_theta"), (24, 361, "n_theta"), (24, 96.5, "n_theta")])
def test_a_bad_grid_is_refused_with_the_allowed_range(n_r, n_theta, name):
    low, high = GRID_LIMITS[name]
    with pytest.raises(ValueError, match=f"{name} = .* is not allowed: it must be a whole number from {low} to {high}"):
        tank_grid(n_r, n_theta)


def test_the_tank_shape_in_units_of_d():
    shape = tank_shape(preset("A", baffle=True))
    p = preset("A")
    assert shape.depth == pytest.approx(p.h / p.d)
    assert shape.baffle_inner == pytest.approx(0.5 - p.baffle_w / p.d)
    assert shape.baffle_depth == pytest.approx(p.baffle_D / p.d)
    assert tank_shape(p).baffle_inner is None and tank_shape(p).baffle_depth is None


def test_the_report_is_slosh_cores_validity_and_crest_motion():
    params = preset("A", nu_x=0.9)
    result = simulate(params, t_end=50, dt=0.1, initial={"q2": 0.01, "q5": 0.001})
    model = build_model(params)
    grid = PolarGrid.build(24, 96)
    report = run_report(result, grid)
    assert report.validity == of_simulation(result)
    settled = tail(result.t)
    assert result.t[settled][0] == pytest.approx(45.0)
    assert report.crest == crest_motion(result.t[settled], wall_trace(model, result.P[settled], 96), 0.9)
    assert report.limit == pytest.approx(np.abs(free_surface(model, result.P, grid)).max())  # short: every state
    assert report.window == pytest.approx(8 * 2 * np.pi / 0.9)


def test_the_colour_limit_of_a_long_history_catches_its_highest_wave():
    params = preset("A", nu_x=0.9)
    result = simulate(params, t_end=300, dt=0.1, initial={"q2": 0.01, "q5": 0.001})
    model = build_model(params)
    grid = PolarGrid.build(12, 48)
    exact = np.abs(free_surface(model, result.P, grid)).max()
    assert surface_limit(model, result.P, grid) == pytest.approx(exact, rel=1e-3)


def test_too_short_a_tail_has_no_crest_motion():
    model = build_model(preset("A"))
    assert crest_of(model, np.array([0.0]), np.zeros((1, model.ndof)), 0.9, 96) is None


# --- the session's feed and the page ----------------------------------------------------------------------
def test_a_run_gives_the_scrubber_its_samples_and_the_report(session):
    view = TankView(session)
    feed, result = session.tank, session.recompute.result
    assert (feed.samples, feed.index, feed.dt) == (len(result.t), len(result.t) - 1, pytest.approx(0.1))
    assert (view.player.end, view.player.value) == (len(result.t) - 1, len(result.t) - 1)
    assert feed.report.validity == of_simulation(result)
    assert view.basis.data["names"] == [list(feed.basis.names)] == [["q1", "q2", "q3", "q4", "q5"]]
    np.testing.assert_array_equal(view.basis.data["surface"][0], feed.basis.surface)
    assert view.image.data["image"][0].shape == (WALL_ROWS, 96)
    assert view.mapper.high == pytest.approx(feed.report.limit) and view.mapper.low == -view.mapper.high
    assert view.settings.data["live"] == [False] and view.settings.data["depth"] == [pytest.approx(3.0 / 3.1)]
    assert "Model validity: **" + feed.report.validity.cls + "**" in view.validity.object
    assert feed.report.crest.describe() in view.crest.object


def test_the_scrubber_and_the_time_input_pick_the_shown_sample(session):
    view = TankView(session)
    view.player.value = 120
    assert session.tank.index == 120
    session.tank.goto = 12.34
    assert session.tank.index == 123 and view.player.value == 123
    session.state.nu_x = 0.85  # a new run of as many samples keeps the shown time
    assert session.tank.index == 123
    session.state.t_end = 40  # fewer samples: the last one
    assert session.tank.index == 400


def test_bad_grid_or_time_input_gets_the_pages_message(session):
    view = simulation_view(session)
    alert = next(iter(view.select(pn.pane.Alert)))
    [n_r] = [w for w in view.select(pn.widgets.IntInput) if w.label == "Grid n_r"]
    [goto] = [w for w in view.select(pn.widgets.FloatInput) if w.label == "Go to t"]
    basis = session.tank.basis
    n_r.value = 1
    assert "n_r = 1 is not allowed" in session.message and alert.visible
    assert session.tank.basis is basis  # the last good grid stays
    n_r.value = 12
    assert session.message == "" and not alert.visible
    assert session.tank.basis.surface.shape == (5, 12, 96)
    goto.value = 75.0
    assert "t = 75 is not allowed: the computed history spans t = 0 … 50" in session.message
    goto.value = 25.0
    assert session.message == "" and session.tank.index == 250


def test_live_pieces_report_over_the_window(session, clock):
    TankView(session)
    session.state.mode = "run live"
    session.live.play()
    assert session.tank.live and session.tank.samples == 0
    rows = []
    for _ in range(3):
        clock.fire()
        chunk = session.live.chunk
        rows.append(chunk.result.P[chunk.new_rows])
    model = build_model(session.state.system_params())
    every = np.concatenate(rows)
    expected = of_states(model, every)
    report = session.tank.report
    assert report.validity.max_wall_wave_over_a == pytest.approx(expected.max_wall_wave_over_a, rel=1e-12)
    assert report.validity.cls == expected.cls
    grid = session.tank.grid
    assert report.limit == pytest.approx(np.abs(free_surface(model, every, grid)).max(), rel=1e-12)


def test_a_closed_tank_view_is_not_fed(session):
    view = TankView(session)
    session.tank.shown = False
    report = session.tank.report
    session.state.nu_x = 0.8
    assert session.tank.report is report and not view.panel.visible
    session.tank.shown = True
    assert session.tank.report.validity == of_simulation(session.recompute.result)


def test_another_mode_set_rebuilds_the_view_on_the_new_history_source(session):
    from app.views.tank import tank_view

    slots = tank_view(session)
    slots.fill(session)
    first = slots.view
    session.state.mode_set = "8"
    assert session.coordinates[-3:] == ("q6", "q7", "q8")
    assert slots.view is not first and slots.panel.objects == [slots.view.panel]
    assert slots.view.basis.data["names"] == [[f"q{k}" for k in range(1, 9)]]
    renderers = [cb for cb in session.source.js_property_callbacks.get("change:data", [])]
    assert any(cb.args.get("history") is session.source for cb in renderers)  # the browser reads the new columns

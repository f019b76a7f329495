"""The Bifurcation tab and the stability overlay, headless: the data behind the plots equals what
``slosh_core.bifurcation`` returns, clicks set ν_x and E_ex, results are shared between sessions, bad input
shows the message, cancel and stale results behave like the sweeps'.

System A over a narrow band around its lower pitchfork (ν_x 0.84–0.88) and three values of E_ex keep every
analysis well under a second.
"""

import numpy as np
import panel as pn
import pytest
from bokeh.events import Tap

from app.analyses import STABILITY_RESULTS, DiagramRequest, SetRequest
from app.curves import split_by_stability
from app.runner import run_inline
from app.session import AppSession
from app.testing import ImmediateExecutor, ManualClock, ManualExecutor
from app.views.bifurcation import bifurcation_view
from app.views.response import response_view
from slosh_core import (
    BifurcationSetOptions,
    SweepSettings,
    bifurcation_points,
    bifurcation_set,
    frequency_grid,
    linear_frequencies,
    sweep,
)

SETTINGS = {"nu_from": 0.84, "nu_to": 0.88, "nu_step": 0.01, "t_per": 100.0, "dt": 0.1,
            "E_from": 0.006, "E_to": 0.012, "E_count": 3}


pytestmark = pytest.mark.usefixtures("isolated_app")


def make_session(executor=None) -> AppSession:
    s = AppSession(executor=executor or ImmediateExecutor(), dispatch=run_inline, clock=ManualClock())
    s.state.param.update(t_end=50)
    s.analysis.param.update(**SETTINGS)
    s.start()
    return s


@pytest.fixture
def session():
    s = make_session()
    yield s
    s.close()


@pytest.fixture(scope="module")
def diagram():
    """What slosh_core gives for system A at E_ex = 0.010 over the test band."""
    from slosh_core import preset

    return bifurcation_points(preset("A", nu_x=0.84), 0.84, 0.88)


def test_multipliers_and_points_equal_bifurcation_points(session, diagram):
    session.show_view("Bifurcation")
    data = session.stability.branch_source.data
    b = diagram.branch
    np.testing.assert_array_equal(data["nu"], b.nu_x)
    np.testing.assert_array_equal(data["mu_planar"], b.max_multiplier_planar)
    np.testing.assert_array_equal(data["mu_nonplanar"], b.max_multiplier_nonplanar)
    stable, unstable = split_by_stability(b.amplitudes["q1"], b.stable)
    np.testing.assert_array_equal(data["q1_stable"], stable)
    np.testing.assert_array_equal(data["q1_unstable"], unstable)
    points = session.stability.points_source.data
    expected = [*diagram.points, *(p for sw in diagram.swirl_branches for p in sw.points)]
    assert points["kind"] == [p.kind for p in expected]
    np.testing.assert_array_equal(points["nu"], [p.nu_x for p in expected])
    pitchfork = diagram.points[0]
    assert pitchfork.kind == "pitchfork" and points["criticality"][0] == pitchfork.criticality
    assert f"pitchfork at ν_x = {pitchfork.nu_x:.5f} ({pitchfork.criticality})" in session.stability.summary


def test_track_equals_the_swirl_branches_and_the_sweep(session, diagram):
    session.show_view("Bifurcation")
    swirl = session.stability.swirl_source.data
    (sw,) = diagram.swirl_branches
    np.testing.assert_array_equal(swirl["nu"], sw.nu_x)
    r2_stable, r2_unstable = split_by_stability(sw.radii["q2"], sw.stable)
    np.testing.assert_array_equal(swirl["r2_stable"], r2_stable)
    np.testing.assert_array_equal(swirl["r2_unstable"], r2_unstable)
    np.testing.assert_array_equal(swirl["mu"], sw.max_multiplier)
    runs = sweep(session.state.system_params(), frequency_grid(0.84, 0.88, 0.01), SweepSettings(t_per=100.0, dt=0.1),
                 cache=False)
    track = session.stability.track_source.data
    np.testing.assert_array_equal(track["r2_up"], runs["up"].radii["q2"])
    np.testing.assert_array_equal(track["r5_down"], runs["down"].radii["q5"][::-1])


def test_set_equals_bifurcation_set(session):
    session.show_view("Bifurcation")
    params = session.state.system_params()
    found = bifurcation_set(params.replace(nu_x=0.84, E_ex=0.006),
                            BifurcationSetOptions(0.006, 0.012, 3, nu_from=0.84, nu_to=0.88))
    region = session.stability.region_source.data
    intervals = [iv for ivs in found.intervals for iv in ivs]
    assert intervals, "the test band should cross the unstable region"
    boundary = session.stability.boundary_source.data
    np.testing.assert_array_equal(boundary["nu"], [nu for iv in intervals for nu in iv])
    np.testing.assert_array_equal(np.nanmin(boundary["nu"]), np.nanmin(found.nu_lo))
    np.testing.assert_array_equal(np.nanmax(boundary["nu"]), np.nanmax(found.nu_hi))
    np.testing.assert_array_equal(region["left"], [lo for lo, _ in intervals])
    np.testing.assert_array_equal(region["right"], [hi for _, hi in intervals])
    lin = linear_frequencies(params)
    assert session.stability.linear_source.data["x"] == [lin.nu[0], lin.nu_a, lin.nu_b]
    assert "Bifurcation set**, 3 values of E_ex" in session.stability.summary


def test_the_plots_draw_the_study_sources(session):
    session.show_view("Bifurcation")
    view = bifurcation_view(session)
    multipliers, track, plane = (p.object for p in view.select(pn.pane.Bokeh))
    s = session.stability
    assert {(r.data_source, r.glyph.y) for r in multipliers.renderers} >= {
        (s.branch_source, "mu_planar"), (s.branch_source, "mu_nonplanar"), (s.swirl_source, "mu")}
    assert (s.track_source, "r2_up") in {(r.data_source, getattr(r.glyph, "y", None)) for r in track.renderers}
    assert s.region_source in {r.data_source for r in plane.renderers}
    assert s.current_source in {r.data_source for r in plane.renderers}


def test_clicking_the_plane_sets_nu_x_and_E_ex_and_recomputes_the_multipliers(session):
    session.show_view("Bifurcation")
    view = bifurcation_view(session)
    plane = list(view.select(pn.pane.Bokeh))[2].object
    plane._trigger_event(Tap(plane, x=0.8612, y=0.00830))
    assert (session.state.nu_x, session.state.E_ex) == (0.8600, 0.0085)  # the sliders' steps
    assert session.stability.current_source.data == {"nu": [0.86], "E": [0.0085]}
    assert session.stability.diagram.key.params.E_ex == 0.0085  # updated automatically
    assert session.stability.set.key.E_from == 0.006  # the set does not depend on E_ex: not recomputed
    multipliers = list(view.select(pn.pane.Bokeh))[0].object
    multipliers._trigger_event(Tap(multipliers, x=0.8701, y=1.0))
    assert (session.state.nu_x, session.state.E_ex) == (0.87, 0.0085)


def test_response_overlay_shows_the_same_diagram(session, diagram):
    session.show_view("Response")
    assert session.stability.diagram.status == "done"
    assert session.stability.set.status == "idle"  # the set is only for the Bifurcation tab
    view = response_view(session)
    fig = next(iter(view.select(pn.pane.Bokeh))).object
    overlay = [r for r in fig.renderers if r.data_source is session.stability.branch_source]
    assert overlay and all(r.visible for r in overlay)
    np.testing.assert_array_equal(session.stability.branch_source.data["X_stable"],
                                  split_by_stability(diagram.branch.amplitudes["X"], diagram.branch.stable)[0])
    session.response.overlay = False
    assert not any(r.visible for r in overlay)


def test_a_second_session_shares_the_results(session):
    session.show_view("Bifurcation")
    computed = STABILITY_RESULTS.computed
    other = make_session()
    other.show_view("Bifurcation")
    assert STABILITY_RESULTS.computed == computed
    assert other.stability.diagram.result.shared and "computed earlier on this server" in other.stability.status
    np.testing.assert_array_equal(other.stability.branch_source.data["mu_nonplanar"],
                                  session.stability.branch_source.data["mu_nonplanar"])
    other.close()


def test_bad_input_shows_slosh_cores_message(session):
    session.show_view("Bifurcation")
    session.state.E_ex = 0.0
    with pytest.raises(ValueError) as core:
        bifurcation_points(session.state.system_params(), 0.84, 0.88)
    assert session.stability.message == str(core.value)
    view = bifurcation_view(session)
    assert next(a for a in view.select(pn.pane.Alert) if a.alert_type == "danger").visible
    session.state.E_ex = 0.01
    session.analysis.E_to = 0.005  # below E_from
    with pytest.raises(ValueError) as core:
        bifurcation_set(session.state.system_params(), BifurcationSetOptions(0.006, 0.005, 3))
    assert session.stability.message == str(core.value)


def test_cancel_and_stale_results():
    executor = ManualExecutor()
    s = make_session(executor)
    s.show_view("Bifurcation")
    requests = {type(args[1].__self__).__name__ for _, fn, args, _ in executor.queue if fn.__name__ == "_run"}
    assert requests == {"DiagramRequest", "SetRequest", "ShadingRequest", "SweepRequest"}
    assert s.stability.busy
    s.stability.cancel()
    assert not s.stability.busy and "cancelled (stopped by you)" in s.stability.status
    while executor.queue:
        executor.run()
    assert len(s.stability.branch_source.data["nu"]) == 0
    s.analysis.auto = False
    s.stability.compute()
    while executor.queue:
        executor.run()
    assert isinstance(s.stability.diagram.key, DiagramRequest) and isinstance(s.stability.set.key, SetRequest)
    s.analysis.E_to = 0.014
    assert "E_to 0.012 → 0.014" in s.stability.stale and "multipliers" not in s.stability.stale
    s.state.E_ex = 0.011
    assert "multipliers and special points shown are from before this change: E_ex 0.01 → 0.011" in s.stability.stale
    s.close()


def test_closing_the_session_cancels_the_analyses():
    executor = ManualExecutor()
    s = make_session(executor)
    s.show_view("Bifurcation")
    tokens = [job._token for job in s.stability.jobs.values()]
    s.close()
    assert all(t.cancelled for t in tokens)


def test_a_crashing_analysis_is_reported_and_the_others_go_on(session, monkeypatch):
    def crash(self, progress=None, cancel=None):
        raise RuntimeError("continuation exploded")

    with monkeypatch.context() as patch:
        patch.setattr(DiagramRequest, "run", crash)
        session.show_view("Bifurcation")
    assert session.stability.diagram.status == "failed"
    assert "failed unexpectedly" in session.stability.message and "continuation exploded" in session.stability.message
    assert session.stability.set.status == "done" and session.stability.track.status == "done"
    session.stability.compute(["diagram"])
    assert session.stability.message == "" and session.stability.diagram.status == "done"


def test_the_set_is_drawn_before_its_validity_shading_is_computed():
    executor = ManualExecutor()
    s = make_session(executor)
    s.show_view("Bifurcation")

    def run(kind: str) -> None:
        index = next(i for i, (_, fn, args, _) in enumerate(executor.queue)
                     if fn.__name__ == "_run" and type(args[1].__self__).__name__ == kind)
        executor.run(index)

    run("SetRequest")
    assert len(s.stability.boundary_source.data["nu"]) > 0 and "Bifurcation set" in s.stability.summary
    assert len(s.stability.validity_source.data["cls"]) == 0 and "Model validity" not in s.stability.summary
    assert "Model validity over the plane: " in s.stability.status and s.stability.busy
    run("ShadingRequest")
    assert len(s.stability.validity_source.data["cls"]) > 0 and "Model validity" in s.stability.summary
    s.close()

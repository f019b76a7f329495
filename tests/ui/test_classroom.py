"""Classroom bugs that live in the browser: the "Ring baffle" label toggles its box; no tab logs a Bokeh warning,
from the page's load on ("could not set initial ranges" came from figures drawn before any data: the Simulation
tab's before the first run's data came, or after a reset); slider handles announce the value their slider shows
(E_ex 0.0115 was "0.0"); a hidden page pauses the live run, which then waits for Play."""

from __future__ import annotations

import time

import pytest

from tests.ui.conftest import wait_until

pytestmark = pytest.mark.ui

TABS = ("Simulation", "Response", "Bifurcation", "Model & teaching")
HISTORY_READY = """() => [...Bokeh.documents[0]._all_models.values()].some(m => m.type == 'ColumnDataSource'
    && m.data.t !== undefined && m.data.q1 !== undefined && m.data.t.length > 0)"""
SET_VISIBILITY = """(state) => { Object.defineProperty(document, 'visibilityState', {value: state, configurable: true});
    document.dispatchEvent(new Event('visibilitychange')) }"""
"""JS: make the page say it is ``state`` ('hidden' or 'visible'), as the browser does when its tab is switched."""


def open_tab(page, name: str) -> None:
    page.locator(".bk-tab", has_text=name).click()


def test_clicking_the_ring_baffle_label_toggles_it(app_page, console_errors):
    box = app_page.get_by_role("checkbox", name="Ring baffle")
    assert not box.is_checked()
    app_page.get_by_text("Ring baffle", exact=True).click()
    assert box.is_checked()
    app_page.get_by_text("Baffle width w (cm): 0.15").first.wait_for()  # system A gets the default ring
    assert console_errors == []


@pytest.mark.parametrize("tab", ["Bifurcation", "Response"])
def test_opening_an_analysis_tab_logs_no_bokeh_warning(app_page, tab):
    """Counted from the click on (with its sweeps cached, opening Response made the Simulation figures, still
    without data on a busy server, warn 135-171 times)."""
    warnings: list[str] = []
    app_page.on("console", lambda m: warnings.append(m.text) if m.type == "warning" and "[bokeh" in m.text else None)
    open_tab(app_page, tab)
    time.sleep(4)
    assert warnings == []


def test_no_tab_logs_a_bokeh_warning_from_the_load_on(app_page, bokeh_warnings, console_errors):
    """From before the first run's data (the figures then hold the session's placeholder point) to an emptied live
    run, every tab in turn."""
    page = app_page
    page.wait_for_function(HISTORY_READY)
    for tab in (*TABS[1:], TABS[0]):
        open_tab(page, tab)
        time.sleep(3)
        assert bokeh_warnings == [], tab
    page.get_by_role("button", name="run live").click()  # the live run starts again from nothing: empty plots
    page.get_by_text("Live run paused").first.wait_for()
    time.sleep(2)
    assert bokeh_warnings == [] and console_errors == []


def test_the_e_ex_handle_announces_its_value_to_its_steps_decimals(app_page, console_errors):
    handles = app_page.locator(".noUi-handle")
    e_ex = next(h for h in handles.all() if h.get_attribute("aria-valuetext") == "0.0100")
    for _ in range(3):  # 0.010 + 3 × 0.0005
        e_ex.focus()
        e_ex.press("ArrowRight")
    app_page.get_by_text("E_ex: 0.0115").first.wait_for()
    assert (e_ex.get_attribute("aria-valuetext"), e_ex.get_attribute("aria-valuenow")) == ("0.0115", "0.0115")
    nu_x = handles.first
    assert (nu_x.get_attribute("aria-valuetext"), nu_x.get_attribute("aria-valuenow")) == ("0.9000", "0.9")
    assert console_errors == []


def test_a_hidden_page_pauses_the_live_run_until_play(app_page, console_errors):
    page = app_page
    page.get_by_role("button", name="run live").click()
    page.get_by_role("button", name="▶ Play").click()
    page.get_by_text("Running live").first.wait_for()
    page.evaluate(SET_VISIBILITY, "hidden")
    page.get_by_text("Live run paused").first.wait_for()
    page.evaluate(SET_VISIBILITY, "visible")
    time.sleep(1.5)
    paused_at = page.get_by_text("Live run paused").first.inner_text()
    time.sleep(1.5)
    assert page.get_by_text("Live run paused").first.inner_text() == paused_at  # still paused, t does not move
    page.get_by_role("button", name="▶ Play").click()
    wait_until(lambda: page.get_by_text("Running live").count() > 0)
    assert console_errors == []

"""The lesson path, walked in a real browser at 1024×768 as a teacher would on a projector (issue 14's "Done when"):
every guided example of the Model & teaching tab in turn, each landing on its view with its note above the plots
and its result drawn; then a sweep on the Response tab and the Bifurcation view; no console error and no Bokeh
warning at any point. Its run time is printed (it runs the guided runs up to t = 2500 and the Fig. 11 sweeps of
system B, from the server's result cache when it holds them).
"""

from __future__ import annotations

import re
import time

import pytest

from app.examples import EXAMPLES, GuidedExample

pytestmark = pytest.mark.ui

PROJECTOR = {"width": 1024, "height": 768}
ANALYSIS_TIMEOUT_MS = 120_000
"""The Fig. 11 sweeps of system B (five cases) and the first bifurcation set take a while on a cold cache."""
HISTORY_END = """() => { const m = [...Bokeh.documents[0]._all_models.values()].find(m => m.type == 'ColumnDataSource'
    && m.data.t !== undefined && m.data.q1 !== undefined); const t = m ? m.data.t : [];
    return t.length > 0 && Array.from(m.data.q1).every(Number.isFinite) ? t[t.length - 1] : null }"""
"""JS: the last time of the drawn history (null while there is none or it is not finite)."""
SWEEP_CASES = """() => { const m = [...Bokeh.documents[0]._all_models.values()].find(m => m.type == 'ColumnDataSource'
    && m.data.X_up !== undefined && Array.isArray(m.data.nu)); return m ? m.data.X_up.map(a =>
    Array.from(a).filter(Number.isFinite).length) : [] }"""
"""JS: how many finite up-sweep amplitudes of X each drawn case has."""


def open_tab(page, name: str) -> None:
    page.locator(".bk-tab", has_text=name).click()


def assert_clean(console_errors, bokeh_warnings, step: str) -> None:
    assert console_errors == [], step
    assert bokeh_warnings == [], step


def check_landed(page, example: GuidedExample) -> None:
    """The example's view is open, its note is shown above the plots, and its result is drawn."""
    page.locator(".bk-tab.bk-active", has_text=example.view).wait_for()
    page.locator(".alert-info:visible", has_text=example.title).filter(has_text=example.look_for[:40]).first.wait_for()
    if example.view == "Simulation":
        t_end = float(example.settings["t_end"])
        page.get_by_text(re.compile(rf"t = 0 … {t_end:g},")).first.wait_for(timeout=60_000)
        page.wait_for_function(f"() => ({HISTORY_END})() === {t_end}", timeout=60_000)
    else:
        page.get_by_text(re.compile(r"Up and down sweeps of \d+ case")).first.wait_for(timeout=ANALYSIS_TIMEOUT_MS)
        cases = page.evaluate(SWEEP_CASES)
        assert len(cases) > 1 and all(n > 0 for n in cases), cases


def test_the_lesson_path_at_1024_by_768(page, open_app, console_errors, bokeh_warnings, screenshot):
    start = time.perf_counter()
    page.set_viewport_size(PROJECTOR)
    open_app()
    for example in EXAMPLES:
        open_tab(page, "Model & teaching")
        page.get_by_role("button", name=example.title, exact=True).click()
        check_landed(page, example)
        assert_clean(console_errors, bokeh_warnings, example.title)
    page.locator(".bk-tab.bk-active").scroll_into_view_if_needed()
    screenshot("lesson_last_example")
    open_tab(page, "Response")
    page.get_by_text("This system only").click()  # a sweep of its own: the current system alone
    page.get_by_text(re.compile(r"Up and down sweeps of 1 case\(s\)")).wait_for(timeout=ANALYSIS_TIMEOUT_MS)
    assert page.evaluate(SWEEP_CASES)[0] > 0
    assert_clean(console_errors, bokeh_warnings, "a sweep")
    open_tab(page, "Bifurcation")
    for analysis in ("Bifurcation set", "Model validity over the plane"):
        page.get_by_text(re.compile(f"{analysis}: (computed|from the cache)")).wait_for(timeout=ANALYSIS_TIMEOUT_MS)
    screenshot("lesson_bifurcation")
    time.sleep(1)  # the figures repaint once their data has come
    assert_clean(console_errors, bokeh_warnings, "the bifurcation view")
    print(f"lesson walk: {time.perf_counter() - start:.1f} s")

"""The tank view in a real browser: it draws the free surface of the shown sample (the top view's cells hold
``free_surface`` of that state, recomputed here), follows the scrubber and the time input, animates with the live
run, its 3D raster changes with the sample and when dragged (and a double-click turns it back), it refuses a bad grid
or time with the page's message, and logs no error. Screenshots go to each test's tmp folder.

The frames are read from BokehJS's document (``Bokeh.documents[0]``): the surface at the grid's nodes and the counter
of frames drawn, which the renderer keeps on the mode shapes' source (``tank_state``).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.state import AppState
from slosh_core import build_model
from slosh_core.surface import PolarGrid, free_surface

pytestmark = pytest.mark.ui

MODELS = "[...Bokeh.documents[0]._all_models.values()]"
STATE = f"({MODELS}.find(m => m.type == 'ColumnDataSource' && m.data.surface !== undefined) ?? {{}}).tank_state"
LABEL = f"{MODELS}.find(m => m.type == 'ColumnDataSource' && m.data.text !== undefined && m.data.x !== undefined)"
DRAWN = f"() => {{ const s = {STATE}; return s !== undefined && s.frames > 0 }}"
FRAME = (f"() => ({{eta: Array.from(({STATE}).geometry.eta), index: ({STATE}).drawn, frames: ({STATE}).frames, "
         f"label: ({LABEL}).data.text[0]}})")
CHANGED = f"(before) => ({STATE}).drawn != before"
FIGURE_3D = f"{MODELS}.find(m => m.type == 'Figure' && m.name == 'tank-3d')"
RASTER_3D = (f"() => {{ const image = {FIGURE_3D}.renderers.find(r => r.glyph.type == 'ImageRGBA')"
             ".data_source.data.image[0]; "
             "let lit = 0, sum = 0; for (const p of image) if (p !== 0) { lit++; sum = (31 * sum + p) % 1000000007 } "
             "return {lit, sum} }")
"""Of the 3D figure's raster: how many pixels the surface covers and a checksum of them."""
BOX_3D = (f"() => {{ const r = Bokeh.index.find_one({FIGURE_3D}).el.getBoundingClientRect(); "
          "return [r.x, r.y, r.width, r.height] }")


def expected_surface(index: int, n_r: int = 24, n_theta: int = 96) -> np.ndarray:
    """Return ``η`` of sample ``index`` of the page's first run (the app's defaults), flattened as the top view holds it."""
    state = AppState()
    result = state.run_request().simulate()
    return free_surface(build_model(result.params), result.P[index], PolarGrid.build(n_r, n_theta)).ravel()


def test_the_tank_view_draws_the_shown_sample_and_follows_the_scrubber(app_page, console_errors, screenshot):
    page = app_page
    page.wait_for_function(DRAWN, timeout=30_000)
    page.get_by_text("Model validity: ").first.wait_for()
    page.get_by_text("swirl: the crest turns").first.wait_for()
    first = page.evaluate(FRAME)
    assert first["index"] == 6000 and first["label"] == "t = 600.0"
    np.testing.assert_allclose(first["eta"], expected_surface(6000), rtol=0, atol=1e-12)
    screenshot("tank_view")
    scrubber = page.locator(".tank-scrubber input[type=range]")
    scrubber.focus()
    scrubber.press("Home")  # the scrubber to the start
    page.wait_for_function(CHANGED, arg=first["index"])
    start = page.evaluate(FRAME)
    assert start["index"] == 0 and start["label"] == "t = 0.0"
    np.testing.assert_allclose(start["eta"], expected_surface(0), rtol=0, atol=1e-12)
    goto = page.get_by_label("Go to t")
    goto.fill("123.4")
    goto.press("Enter")
    page.wait_for_function(CHANGED, arg=0)
    jumped = page.evaluate(FRAME)
    assert jumped["index"] == 1234 and jumped["label"] == "t = 123.4"
    np.testing.assert_allclose(jumped["eta"], expected_surface(1234), rtol=0, atol=1e-12)
    screenshot("tank_view_scrubbed")
    assert console_errors == []


def test_the_3d_raster_changes_with_the_sample_and_when_dragged(app_page, console_errors, screenshot):
    page = app_page
    page.wait_for_function(DRAWN, timeout=30_000)
    page.get_by_text("Model validity: ").first.wait_for()  # the run's colour scale has come
    page.wait_for_timeout(500)
    first, shown = page.evaluate(RASTER_3D), page.evaluate(FRAME)["index"]
    assert first["lit"] > 20_000  # the surface covers a good part of the 340 × 270 frame
    scrubber = page.locator(".tank-scrubber input[type=range]")
    scrubber.focus()
    scrubber.press("Home")
    page.wait_for_function(CHANGED, arg=shown)
    at_rest = page.evaluate(RASTER_3D)
    assert at_rest["sum"] != first["sum"]  # the sample at t = 0 is another surface
    scrubber.press("End")
    page.wait_for_function(CHANGED, arg=0)
    assert page.evaluate(RASTER_3D) == first  # the same sample, the same picture
    page.evaluate(f"() => Bokeh.index.find_one({FIGURE_3D}).el.scrollIntoView()")
    x, y, width, height = page.evaluate(BOX_3D)
    frames = page.evaluate(FRAME)["frames"]
    page.mouse.move(x + width / 2, y + height / 2)
    page.mouse.down()
    page.mouse.move(x + width / 2 + 60, y + height / 2 + 30, steps=8)
    page.mouse.up()
    page.wait_for_function(f"(n) => ({STATE}).frames > n", arg=frames)
    turned = page.evaluate(RASTER_3D)
    assert turned["sum"] != first["sum"] and page.evaluate(f"() => ({STATE}).azimuth") != -1.25
    screenshot("tank_view_turned")
    frames = page.evaluate(FRAME)["frames"]
    page.mouse.dblclick(x + width / 2, y + height / 2)
    page.wait_for_function(f"(n) => ({STATE}).frames > n", arg=frames)
    assert page.evaluate(RASTER_3D) == first  # turned back
    assert console_errors == []


def test_the_tank_view_animates_with_the_live_run(app_page, console_errors, screenshot):
    page = app_page
    page.wait_for_function(DRAWN, timeout=30_000)
    page.get_by_text("run live").click()
    page.get_by_role("button", name="▶ Play").click()
    page.wait_for_function(f"() => ({LABEL}).data.text[0].endsWith('(live)')", timeout=30_000)
    before, before_raster = page.evaluate(FRAME), page.evaluate(RASTER_3D)
    # frames keep coming while it plays (how many a second is the benchmark's business, not this test's)
    page.wait_for_function(f"(n) => ({STATE}).frames >= n + 5", arg=before["frames"], timeout=15_000)
    after = page.evaluate(FRAME)
    assert after["label"] != before["label"] and not np.allclose(after["eta"], before["eta"])
    assert page.evaluate(RASTER_3D) != before_raster
    screenshot("tank_view_live")
    assert page.locator(".tank-scrubber").is_hidden()  # nothing to scrub in a live run
    assert console_errors == []


def test_bad_grid_or_time_input_gets_the_pages_message(app_page, console_errors):
    page = app_page
    page.wait_for_function(DRAWN, timeout=30_000)
    n_r = page.get_by_label("Grid n_r")
    n_r.fill("1")
    n_r.press("Enter")
    page.get_by_text("Tank view grid: n_r = 1 is not allowed: it must be a whole number from 2 to 64").wait_for()
    n_r.fill("12")
    n_r.press("Enter")
    page.wait_for_function(f"() => ({STATE}).geometry?.eta.length == 12 * 96")
    assert page.locator(".alert-danger").is_hidden()
    goto = page.get_by_label("Go to t")
    goto.fill("700")
    goto.press("Enter")
    page.get_by_text("Tank view: time t = 700 is not allowed: the computed history spans t = 0 … 600").wait_for()
    assert console_errors == []

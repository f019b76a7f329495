"""The page's layout in a real browser, from a 1024×768 projector with the sidebar open to a wide screen: no tab
runs off the main area's right edge, and presentation mode (the header's toggle, or ``?present=1``) collapses the
sidebar and enlarges the text and the figures' fonts. Screenshots of every tab go to each test's tmp folder.
"""

from __future__ import annotations

import time

import pytest

from app.views.presentation import BODY_CLASS, FONTS
from tests.ui.conftest import wait_until

pytestmark = pytest.mark.ui

TABS = {"Simulation": "Download CSV", "Response": "Download sweeps (CSV)", "Bifurcation": "Bifurcation set",
        "Model & teaching": "The current system"}
"""Each tab and a text its view shows once it is built."""
MAIN_WIDTH = "() => { const m = document.querySelector('#main'); return [m.scrollWidth, m.clientWidth] }"
AXIS_FONTS = """() => [...Bokeh.documents[0]._all_models.values()].filter(m => m.type == 'LinearAxis')
    .map(m => m.axis_label_text_font_size)"""
SIDEBAR_SHOWN = "() => document.getElementById('sidebar').classList.contains('show')"
BODY_PRESENT = f"() => document.body.classList.contains('{BODY_CLASS}')"


def open_tab(page, name: str) -> None:
    page.locator(".bk-tab", has_text=name).click()
    page.get_by_text(TABS[name], exact=False).first.wait_for(state="visible")
    time.sleep(1.0)  # BokehJS lays the new view out after it shows


@pytest.mark.parametrize("size", [(1024, 768), (1400, 900)], ids=["1024x768", "1400x900"])
def test_no_tab_overflows_the_main_area(page, open_app, console_errors, screenshot, size):
    width, height = size
    page.set_viewport_size({"width": width, "height": height})
    open_app()
    assert page.evaluate(SIDEBAR_SHOWN)
    widths = {}
    for name in TABS:
        open_tab(page, name)
        widths[name] = page.evaluate(MAIN_WIDTH)
        screenshot(f"{name.split()[0].lower()}_{width}")
    open_tab(page, "Simulation")
    page.get_by_text("run live").click()  # the transport controls show
    page.get_by_text("⟲ Reset").wait_for(state="visible")
    page.mouse.move(width - 10, height - 10)  # no tooltip
    time.sleep(1.0)
    widths["Simulation, run live"] = page.evaluate(MAIN_WIDTH)
    assert {name: scroll for name, (scroll, client) in widths.items() if scroll > client} == {}, widths
    assert console_errors == []


def test_presentation_mode_from_the_url_and_the_header_toggle(page, open_app, console_errors, screenshot):
    page.set_viewport_size({"width": 1024, "height": 768})
    open_app("/app?present=1")
    wait_until(lambda: page.evaluate(BODY_PRESENT), message="?present=1 did not put the page in presentation mode")
    assert not page.evaluate(SIDEBAR_SHOWN)
    assert set(page.evaluate(AXIS_FONTS)) == {FONTS[True]["axis"]}
    main_font = page.evaluate("() => getComputedStyle(document.querySelector('#main')).fontSize")
    screenshot("presentation_simulation")
    open_tab(page, "Response")  # a view built in presentation mode gets its fonts too
    wait_until(lambda: set(page.evaluate(AXIS_FONTS)) == {FONTS[True]["axis"]}, timeout=30,
               message="the Response figures kept their normal fonts")  # the server may be busy with its analyses
    scroll, client = page.evaluate(MAIN_WIDTH)
    assert scroll <= client
    screenshot("presentation_response")
    page.get_by_role("button", name="Presentation").click()
    wait_until(lambda: not page.evaluate(BODY_PRESENT) and page.evaluate(SIDEBAR_SHOWN),
               message="the toggle did not leave presentation mode")
    wait_until(lambda: set(page.evaluate(AXIS_FONTS)) == {FONTS[False]["axis"]}, timeout=30)
    assert page.evaluate("() => getComputedStyle(document.querySelector('#main')).fontSize") != main_font
    assert console_errors == []

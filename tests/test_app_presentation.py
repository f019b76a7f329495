"""Presentation mode, headless: the toggle restyles every figure of the page (fonts, line widths, marker sizes) and
back to exactly what the views built, those a view builds later included; ``?present=1`` asks for it."""

import panel as pn
import pytest
from bokeh.models import GlyphRenderer, LinearAxis

from app.main import build_page
from app.views.presentation import FONTS, LINE_SCALE, Presentation, asked_in_url, present_toggle

pytestmark = pytest.mark.usefixtures("isolated_app")


def figures(viewable):
    return [p.object for p in viewable.select(pn.pane.Bokeh) if p.object is not None]


def styles(viewable):
    """Return the axis fonts and line widths of every figure in ``viewable``."""
    axes = [a.axis_label_text_font_size for fig in figures(viewable) for a in fig.select({"type": LinearAxis})]
    widths = [r.glyph.line_width for fig in figures(viewable) for r in fig.select({"type": GlyphRenderer})
              if "line_width" in r.glyph.properties() and isinstance(r.glyph.line_width, (int, float))]
    return axes, widths


def test_the_toggle_restyles_every_figure_and_back(session):
    page = build_page(session)
    [tabs] = [obj for obj in page.main if isinstance(obj, pn.Tabs)]
    [toggle] = [obj for obj in page.header if isinstance(obj, pn.widgets.Toggle)]
    axes, widths = styles(tabs)
    assert axes and set(axes) == {FONTS[False]["axis"]}
    toggle.value = True
    present_axes, present_widths = styles(tabs)
    assert set(present_axes) == {FONTS[True]["axis"]}
    assert present_widths == [w * LINE_SCALE for w in widths]
    tabs.active = 2  # the Bifurcation view, built now, in presentation mode
    assert set(styles(tabs)[0]) == {FONTS[True]["axis"]}
    toggle.value = False
    assert styles(tabs)[1][:len(widths)] == widths and set(styles(tabs)[0]) == {FONTS[False]["axis"]}


def test_present_in_the_url_starts_in_presentation_mode(session):
    assert asked_in_url({"present": [b"1"]}) and asked_in_url({"present": [b"true"]})
    assert not asked_in_url({}) and not asked_in_url({"present": [b"0"]})
    page = build_page(session, present=True)
    assert page.collapsed_sidebar and set(styles(page.main[0])[0]) == {FONTS[True]["axis"]}
    assert present_toggle(Presentation(present=True)).value is True

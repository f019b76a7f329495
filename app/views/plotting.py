"""The dashboard's Bokeh figures, and the live view's line figures over the session's one history source.

All plots of the live view draw columns of the same source, so a finished run is one data update and a
live piece is one ``stream`` for all of them.

Every page load builds its figures anew (Bokeh models cannot be shared between documents), and each
Bokeh model costs server time twice, to build and to serialize, so a figure is assembled from as few
models as draws the same: see :class:`AxisStyle`, :func:`bare_figure` and :func:`add_glyph`, which the
Response and Bifurcation tabs' figures are built with too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from bokeh.models import (
    AllLabels,
    BasicTicker,
    BasicTickFormatter,
    ColumnDataSource,
    DataRange1d,
    Glyph,
    GlyphRenderer,
    Grid,
    HoverTool,
    Line,
    LinearAxis,
    LinearScale,
    Range,
)
from bokeh.plotting import figure

from ..labels import LABELS, STRUCTURE, is_coordinate

STRUCTURE_COLORS = {"X": "#1f4e79", "eta": "#8c2d04"}
MODE_COLORS = ("#2c7fb8", "#d95f0e", "#41ab5d", "#756bb1", "#e7298a", "#66a61e", "#e6ab02", "#a6761d", "#17becf",
               "#9467bd", "#7f7f7f", "#bcbd22")
"""Line colours of q1, q2 … (the paper's five first, as the dashboard always drew them; repeated beyond twelve)."""


def color(name: str) -> str:
    """Return the line colour of coordinate (or ``'eta'``) ``name``, the same in every plot."""
    if name in STRUCTURE_COLORS:
        return STRUCTURE_COLORS[name]
    if not is_coordinate(name) or name in STRUCTURE:
        raise KeyError(f"no colour for {name!r}: give 'X', 'eta' or a mode's coordinate 'q1', 'q2' …")
    return MODE_COLORS[(int(name[1:]) - 1) % len(MODE_COLORS)]


TOOLS = "pan,wheel_zoom,box_zoom,reset,save"


@dataclass(frozen=True)
class AxisStyle:
    """The ticker, tick format, label policy and scale shared by all axes of a group of figures.

    None of them holds per-plot state in BokehJS (a plot's frame clones its scale; tickers, formatters and
    label policies are pure functions of the range they are given), so one set for a whole grid draws exactly
    what one set per axis draws, with eight fewer models per figure to build and serialize. Use one style
    per document: the models belong to the page that shows them.
    """

    ticker: BasicTicker = field(default_factory=lambda: BasicTicker(desired_num_ticks=5))
    formatter: BasicTickFormatter = field(
        default_factory=lambda: BasicTickFormatter(power_limit_low=-4))  # 0.0015, not 1.500e-3
    labels: AllLabels = field(default_factory=AllLabels)
    scale: LinearScale = field(default_factory=LinearScale)


def add_axis(fig: figure, style: AxisStyle, dimension: int, label: str | None, shown: bool = True) -> LinearAxis | None:
    """Add grid lines drawn in ``style`` along ``dimension`` and, if ``shown``, their linear axis (below for
    ``dimension`` 0, left for 1); return the axis.

    A hidden axis is left out rather than made invisible: the grid then takes its ticks from ``style`` itself and
    draws the same lines. The grid is added before the axis, as ``figure`` does, so the figure is laid out the same.
    """
    if not shown:
        fig.add_layout(Grid(dimension=dimension, ticker=style.ticker), "center")
        return None
    axis = LinearAxis(ticker=style.ticker, formatter=style.formatter, major_label_policy=style.labels)
    if label:
        axis.axis_label = label
    fig.add_layout(Grid(dimension=dimension, axis=axis), "center")
    fig.add_layout(axis, "below" if dimension == 0 else "left")
    return axis


def bare_figure(style: AxisStyle, x_label: str | None, y_label: str | None, x_axis: bool = True,
                **figure_options) -> figure:
    """Return a figure with the dashboard's tools and ``style``'s axes (the x axis only if ``x_axis``; its grid
    lines in any case), and none of the models ``figure`` would add that the page never shows: no title (an
    empty one takes no space) and no per-axis tickers, formatters and scales (``style``'s are shared)."""
    fig = figure(tools=TOOLS, toolbar_location="above", title=None, x_axis_type=None, y_axis_type=None,
                 min_border_left=70, **figure_options)
    fig.x_scale = fig.y_scale = style.scale
    add_axis(fig, style, 0, x_label, shown=x_axis)
    add_axis(fig, style, 1, y_label)
    fig.toolbar.logo = None
    return fig


def add_glyph(fig: figure, source: ColumnDataSource, glyph: Glyph) -> GlyphRenderer:
    """Draw ``glyph`` from ``source`` on ``fig``; return its renderer.

    Unlike ``figure``'s glyph methods, without nonselection and muted copies of the glyph: nothing on the
    dashboard's plots selects or mutes (a legend click hides), and BokehJS derives them itself if it ever needs
    them, so they would only be built and sent for nothing.
    """
    renderer = GlyphRenderer(data_source=source, glyph=glyph)
    fig.renderers.append(renderer)
    return renderer


def line_figure(source: ColumnDataSource, x: str, y: str, color: str, x_range: Range | None = None,
                x_label: str | None = None, x_axis: bool = True, style: AxisStyle | None = None,
                **figure_options) -> figure:
    """Return a :func:`bare_figure` drawing column ``y`` against column ``x`` of ``source``, with a hover readout
    (and an x axis labelled ``x_label`` if ``x_axis``; its grid lines in any case); the y axis names ``y`` and its
    unit."""
    fig = bare_figure(style or AxisStyle(), x_label, LABELS.axis(y), x_axis=x_axis, x_range=x_range or DataRange1d(),
                      **figure_options)
    add_glyph(fig, source, Line(x=x, y=y, line_color=color, line_width=1.3))
    fig.add_tools(HoverTool(tooltips=[(LABELS[x], f"@{{{x}}}{{0.000}}"), (LABELS[y], f"@{{{y}}}{{0.0000}}")]))
    return fig

"""Bokeh line figures over the session's one history ``ColumnDataSource``.

All plots of the live view draw columns of the same source, so a finished run is one data update and a
live piece is one ``stream`` for all nine of them.
"""

from __future__ import annotations

from bokeh.models import BasicTickFormatter, ColumnDataSource, DataRange1d, HoverTool, Range
from bokeh.plotting import figure

LABELS = {
    "t": "t", "X": "X", "eta": "η(a,0)",
    **{f"q{i}": f"q{i}" for i in range(1, 6)},
    "dX": "dX/dt", **{f"dq{i}": f"dq{i}/dt" for i in range(1, 6)},
}
"""Axis labels of the history columns (values in units of d, time in sqrt(M/k))."""

COLORS = {"X": "#1f4e79", "eta": "#8c2d04", "q1": "#2c7fb8", "q2": "#d95f0e", "q3": "#41ab5d",
          "q4": "#756bb1", "q5": "#e7298a"}

TOOLS = "pan,wheel_zoom,box_zoom,reset,save"


def line_figure(source: ColumnDataSource, x: str, y: str, color: str, x_range: Range | None = None,
                **figure_options) -> figure:
    """Return a figure drawing column ``y`` against column ``x`` of ``source``, with a hover readout."""
    fig = figure(x_range=x_range or DataRange1d(), tools=TOOLS, toolbar_location="above",
                 y_axis_label=LABELS[y], min_border_left=70, **figure_options)
    fig.line(x, y, source=source, color=color, line_width=1.3)
    fig.add_tools(HoverTool(tooltips=[(LABELS[x], f"@{{{x}}}{{0.000}}"), (LABELS[y], f"@{{{y}}}{{0.0000}}")]))
    fig.toolbar.logo = None
    for axis in (*fig.xaxis, *fig.yaxis):
        axis.formatter = BasicTickFormatter(power_limit_low=-4)  # 0.0015, not 1.500e-3
        axis.ticker.desired_num_ticks = 5
    return fig

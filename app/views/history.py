"""Time histories of X, q1 … q5 and the wave height η(a, 0), one under another with a linked time axis."""

from __future__ import annotations

from bokeh.layouts import gridplot
from bokeh.models import ColumnDataSource, DataRange1d, GridPlot

from .plotting import COLORS, AxisStyle, line_figure

HISTORY_COLUMNS = ("X", "q1", "q2", "q3", "q4", "q5", "eta")
"""The paper's Fig. 2 a–g, in its order."""

PANEL_HEIGHT = 115
AXIS_HEIGHT = 40
"""Pixels of one history's frame, and of the time axis drawn under the last one only."""


def time_histories(source: ColumnDataSource) -> GridPlot:
    """Return the stacked time histories of ``source``; they share one t range, so they pan and zoom together."""
    t_range, style = DataRange1d(range_padding=0), AxisStyle()
    figures = []
    for name in HISTORY_COLUMNS:
        last = name == HISTORY_COLUMNS[-1]
        fig = line_figure(source, "t", name, COLORS[name], x_range=t_range, style=style,
                          sizing_mode="stretch_width", height=PANEL_HEIGHT + (AXIS_HEIGHT if last else 0),
                          x_label="t", x_axis=last)
        figures.append(fig)
    return gridplot([[f] for f in figures], sizing_mode="stretch_width", toolbar_location="above")

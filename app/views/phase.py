"""Phase portraits (q2, dq2/dt) and (q5, dq5/dt) of the nonplanar modes: a focus or a limit cycle."""

from __future__ import annotations

from bokeh.layouts import gridplot
from bokeh.models import ColumnDataSource, GridPlot

from .plotting import COLORS, AxisStyle, line_figure

PHASE_PAIRS = (("q2", "dq2"), ("q5", "dq5"))


def phase_portraits(source: ColumnDataSource) -> GridPlot:
    """Return the nonplanar modes' phase portraits of ``source``, one above the other."""
    style = AxisStyle()
    figures = [line_figure(source, q, v, COLORS[q], width=330, height=300, x_label=q, style=style)
               for q, v in PHASE_PAIRS]
    return gridplot([[f] for f in figures], toolbar_location="above")

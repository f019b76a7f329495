"""Phase portraits (q, dq/dt) of chosen coordinates: for the nonplanar modes (the paper's q2 and q5), a focus
while the planar response is stable, a limit cycle once the liquid swirls."""

from __future__ import annotations

from bokeh.layouts import gridplot
from bokeh.models import ColumnDataSource, GridPlot

from ..labels import LABELS
from .history import hold_ranges
from .plotting import AxisStyle, color, line_figure

PORTRAIT_WIDTH = 330
PORTRAIT_HEIGHTS = (300, 220)
"""Pixels of a portrait: the larger when there are at most two (the paper's pair), the smaller when more."""


def phase_pairs(coordinates) -> tuple[tuple[str, str], ...]:
    """Return the ``(coordinate, velocity)`` columns of the portraits of ``coordinates``."""
    return tuple((name, f"d{name}") for name in coordinates)


def phase_portraits(source: ColumnDataSource, coordinates, placeholder: ColumnDataSource | None = None) -> GridPlot:
    """Return the phase portraits of ``coordinates`` drawn from ``source``, one above the other, their ranges
    holding ``placeholder`` (:func:`~.history.hold_ranges`)."""
    style = AxisStyle()
    pairs = phase_pairs(coordinates)
    height = PORTRAIT_HEIGHTS[0] if len(pairs) <= 2 else PORTRAIT_HEIGHTS[1]
    figures = [hold_ranges(line_figure(source, q, v, color(q), width=PORTRAIT_WIDTH, height=height,
                                       x_label=LABELS.axis(q), style=style), placeholder) for q, v in pairs]
    return gridplot([[f] for f in figures], toolbar_location="above", toolbar_options={"logo": None})

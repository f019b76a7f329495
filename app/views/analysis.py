"""Pieces the Response and Bifurcation tabs share: settings inputs, job progress, messages, figures over a
frequency axis with the current ``ν_x`` marked (one :class:`~.plotting.AxisStyle` per view), their legends and
special points, and clicks that set ``ν_x`` (and ``E_ex``)."""

from __future__ import annotations

from collections.abc import Callable

import panel as pn
from bokeh.events import Tap
from bokeh.models import BasicTicker, ColumnDataSource, GlyphRenderer, HoverTool, Legend, LegendItem, Range1d, Scatter, Span
from bokeh.plotting import figure

from ..analyses import AnalysisSettings
from ..jobs import BackgroundJob
from ..state import AppState
from ..studies import snap
from .controls import SLIDER_STEPS
from .plotting import AxisStyle, bare_figure

NU_COLOR = "#d62728"
"""Colour of the current-ν_x line (and of the current point in the (ν_x, E_ex) plane)."""

CHECKBOX_WIDTH = 190
"""Pixels of an option's checkbox with its label ("Update automatically"), so that the label is never cut."""
STATUS_MIN_WIDTH = 300
"""Pixels below which the status line goes under the buttons instead of wrapping a word per line."""

INPUT_STEPS = {"nu_from": 0.01, "nu_to": 0.01, "nu_step": 0.001, "t_per": 100.0, "dt": 0.05,
               "E_from": 0.0005, "E_to": 0.0005}


def setting_input(settings: AnalysisSettings, name: str, width: int = 95) -> pn.widgets.Widget:
    """Return a numeric entry for the settings' parameter ``name`` (applied on Enter or when it loses focus)."""
    if name == "E_count":
        return pn.widgets.IntInput.from_param(settings.param.E_count, step=1, width=width)
    return pn.widgets.FloatInput.from_param(settings.param[name], step=INPUT_STEPS[name], width=width)


def frequency_range(settings: AnalysisSettings) -> Range1d:
    """Return an x range spanning the settings' ``ν_x`` range (padded), following its changes."""
    rng = Range1d()

    def update(*_events):
        pad = 0.02 * (settings.nu_to - settings.nu_from) if settings.nu_to > settings.nu_from else 0.05
        lo, hi = settings.nu_from - pad, max(settings.nu_to, settings.nu_from) + pad
        rng.update(start=lo, end=hi, reset_start=lo, reset_end=hi)

    update()
    settings.param.watch(update, ["nu_from", "nu_to"])
    return rng


def frequency_style() -> AxisStyle:
    """Return the axis models that one page's frequency figures share: Bokeh's default ticker (about six ticks,
    as these plots have always had) and the dashboard's tick format. One per view: a view is one page's."""
    return AxisStyle(ticker=BasicTicker())


def frequency_figure(x_range: Range1d, y_label: str, style: AxisStyle, height: int = 230, **options) -> figure:
    """Return an empty :func:`~.plotting.bare_figure` over ``ν_x``, its axes drawn in ``style``, its y axis from 0.

    Every quantity these figures draw is a magnitude (an amplitude, a multiplier's modulus, a radius, E_ex), so
    the y range always holds 0: an invisible point there (:func:`zero_anchor`) gives the automatic range
    bounds before any data has come, where BokehJS would find none and warn "could not set initial ranges" at
    every repaint (150 times on a first visit of the Response tab).
    """
    fig = bare_figure(style, "ν_x", y_label, x_range=x_range, height=height, sizing_mode="stretch_width", **options)
    fig.renderers.append(zero_anchor(x_range.start))
    return fig


def zero_anchor(x: float) -> GlyphRenderer:
    """Return an invisible point at (``x``, 0) that keeps a figure's automatic y range defined while its sources
    are empty (an invisible renderer still counts for an automatic range)."""
    return GlyphRenderer(data_source=ColumnDataSource({"x": [x], "y": [0.0]}), glyph=Scatter(x="x", y="y", size=0),
                         visible=False)


def special_points(y: str) -> Scatter:
    """Return the glyph of the stability study's special points at height column ``y`` of its points source:
    the marker and colour of each point's kind."""
    return Scatter(x="nu", y=y, marker="marker", size=10, fill_color="color", line_color="black")


def points_hover(renderer: GlyphRenderer) -> HoverTool:
    """Return the hover readout of the special points drawn by ``renderer``: what, where, which branch, |μ|."""
    return HoverTool(renderers=[renderer], tooltips=[("", "@name"), ("ν_x", "@nu{0.00000}"),
                                                      ("", "@criticality @branch branch"), ("|μ|", "@mu{0.0000}")])


LEGEND_ROW_HEIGHT = 20
"""Pixels of one row of a legend (its 8 pt labels, no spacing), which a legend below a plot adds to its height."""
LEGEND_CHAR_WIDTH = 5.5
"""Pixels of an average character of an 8 pt label, to size the columns of a legend below a plot."""
LEGEND_COLUMN_WIDTH = 280
"""Widest label (pixels) of a legend below a plot in two columns; a longer one puts the legend in one column."""


def add_legend(fig: figure, items: list[tuple], location: str = "top_right", below: bool = False, **options) -> None:
    """Add a small legend of ``(label, renderers)`` entries to ``fig`` (a ``field`` label: one entry per value of
    that column), with Bokeh's ``Legend`` ``options`` such as its ``click_policy``: at ``location`` inside the
    frame, or ``below`` it in two columns (one if a label is too long for two on a 1024 px screen), the figure
    made taller by the legend's rows so that its frame keeps its height (a legend of many entries hides data)."""
    legend = Legend(items=[LegendItem(label=label, renderers=r) for label, r in items], label_text_font_size="8pt",
                    background_fill_alpha=0.7, spacing=0, padding=4, margin=4, **options)
    if not below:
        legend.location = location
        fig.add_layout(legend)
        return
    width = max(round(LEGEND_CHAR_WIDTH * len(label)) for label, _ in items)
    columns = 2 if width <= LEGEND_COLUMN_WIDTH else 1
    legend.update(ncols=columns, label_width=width, location="top_left")
    fig.add_layout(legend, "below")
    fig.height += -(-len(items) // columns) * LEGEND_ROW_HEIGHT + 2 * (legend.padding + legend.margin)


def mark_frequency(state: AppState, figures) -> list[Span]:
    """Add a vertical line at the state's ``ν_x`` to every figure; the lines follow ``ν_x``."""
    spans = []
    for fig in figures:
        span = Span(location=state.nu_x, dimension="height", line_color=NU_COLOR, line_width=1.5,
                    line_dash="dashdot")
        fig.add_layout(span)
        spans.append(span)

    def follow(event):
        for span in spans:
            span.location = event.new

    state.param.watch(follow, "nu_x")
    return spans


def pick_on_tap(state: AppState, fig: figure, with_amplitude: bool = False) -> Callable:
    """Make a click on ``fig`` set ``ν_x`` to the clicked frequency (and ``E_ex`` to the clicked height when
    ``with_amplitude``), rounded to the sliders' steps; return the handler."""

    def pick(event: Tap) -> None:
        if event.x is None:
            return
        changes = {"nu_x": snap(event.x, SLIDER_STEPS["nu_x"], state.param.nu_x.bounds)}
        if with_amplitude and event.y is not None:
            changes["E_ex"] = snap(event.y, SLIDER_STEPS["E_ex"], state.param.E_ex.bounds)
        state.param.update(**changes)

    fig.on_event(Tap, pick)
    return pick


def job_progress(job: BackgroundJob, width: int = 220) -> pn.indicators.Progress:
    """Return a progress bar of ``job``: its percentage while it runs, full when done, empty otherwise."""

    def value(progress, status):
        if status == "done":
            return 100
        return int(round(progress)) if status == "running" else 0

    return pn.indicators.Progress(value=pn.bind(value, job.param.progress, job.param.status), max=100,
                                  width=width, height=16, bar_color="primary", margin=(12, 10, 0, 10))


def messages(study) -> tuple[pn.pane.Alert, pn.pane.Alert]:
    """Return the study's error (red) and stale-result (yellow) alerts, each shown only when it has text.

    Two panes for the view's own column: a column of their own would draw the same, with one model more."""
    error = pn.pane.Alert(study.param.message, alert_type="danger", sizing_mode="stretch_width",
                          visible=study.param.message.rx.bool())
    stale = pn.pane.Alert(study.param.stale, alert_type="warning", sizing_mode="stretch_width",
                          visible=study.param.stale.rx.bool())
    return error, stale


def run_buttons(compute: Callable[[], object], cancel: Callable[[], object], busy) -> tuple[pn.widgets.Button, ...]:
    """Return *Compute* and *Cancel* buttons (Cancel enabled while ``busy``, a boolean parameter)."""
    run = pn.widgets.Button(label="Compute", color="primary", width=100)
    run.on_click(lambda _event: compute())
    stop = pn.widgets.Button(label="Cancel", color="warning", width=90, disabled=busy.rx.not_())
    stop.on_click(lambda _event: cancel())
    return run, stop

"""The Bifurcation tab: Floquet multipliers against ν_x, the bifurcation track (paper Fig. 9) and the
bifurcation set in the (ν_x, E_ex) plane (paper Fig. 10) with the current point.

The three plots share the ν_x axis. Clicking the multiplier or track plot sets ν_x; clicking the
(ν_x, E_ex) plane sets both, which recomputes the multipliers and the track at the new E_ex. The multiplier
and track plots name and draw the current mode set's coordinates: another mode set builds them again.
"""

from __future__ import annotations

import panel as pn
from bokeh.models import HoverTool, Line, Quad, Range1d, Scatter, Segment, Span, Text
from bokeh.plotting import figure

from ..analyses import SET_FIELDS, SWEEP_FIELDS
from ..curves import radius_column
from ..exports import multipliers_csv, set_csv, track_csv
from ..session import AppSession
from .analysis import (
    CHECKBOX_WIDTH,
    NU_COLOR,
    STATUS_MIN_WIDTH,
    add_legend,
    frequency_figure,
    frequency_range,
    frequency_style,
    job_progress,
    mark_frequency,
    messages,
    pick_on_tap,
    points_hover,
    run_buttons,
    setting_input,
    special_points,
)
from .export import csv_button
from .plotting import AxisStyle, add_glyph, color

PLANAR_COLOR, NONPLANAR_COLOR, SWIRL_COLOR = "#1f4e79", "#d95f0e", "#7b3294"
REGION_COLOR, BOUNDARY_COLOR = "#fdb863", "#b35806"


def multiplier_figure(session: AppSession, x_range, style: AxisStyle) -> figure:
    """Return max |μ| of the planar and nonplanar blocks along the planar branch (and of the swirl branches)."""
    s = session.stability
    fig = frequency_figure(x_range, "max |μ| (Floquet)", style, height=250)
    fig.add_layout(Span(location=1.0, dimension="width", line_color="#888888", line_width=1))
    planar = add_glyph(fig, s.branch_source, Line(x="nu", y="mu_planar", line_color=PLANAR_COLOR, line_width=2))
    nonplanar = add_glyph(fig, s.branch_source, Line(x="nu", y="mu_nonplanar", line_color=NONPLANAR_COLOR,
                                                     line_width=2))
    swirl = add_glyph(fig, s.swirl_source, Line(x="nu", y="mu", line_color=SWIRL_COLOR, line_width=1.5,
                                                line_dash="dashed"))
    points = add_glyph(fig, s.points_source, special_points("mu"))
    fig.add_tools(HoverTool(renderers=[planar, nonplanar], tooltips=[
        ("ν_x", "@nu{0.0000}"), ("planar block", "@mu_planar{0.0000}"), ("nonplanar block", "@mu_nonplanar{0.0000}")]))
    fig.add_tools(points_hover(points))
    series = s.series
    add_legend(fig, [(f"planar orbit: in-plane block ({', '.join(series.in_plane)})", [planar]),
                  (f"planar orbit: nonplanar block ({', '.join(series.radial)})", [nonplanar]),
                  ("swirl orbit", [swirl]), ("special points", [points])], below=True, click_policy="hide")
    return fig


def track_figure(session: AppSession, x_range, style: AxisStyle) -> figure:
    """Return the bifurcation track: the mean polar radii of the nonplanar coordinates (r2 and r5 for the paper's
    q2, q5) along the swirl branches (lines) and from the sweep (markers)."""
    s = session.stability
    fig = frequency_figure(x_range, "mean polar radius (d)", style, height=250)
    items = []
    for coordinate in s.series.radial:
        name, line_color = radius_column(coordinate), color(coordinate)
        stable = add_glyph(fig, s.swirl_source, Line(x="nu", y=f"{name}_stable", line_color=line_color, line_width=2))
        unstable = add_glyph(fig, s.swirl_source, Line(x="nu", y=f"{name}_unstable", line_color=line_color,
                                                       line_width=1.5, line_dash="dotted"))
        up = add_glyph(fig, s.track_source, Scatter(x="nu", y=f"{name}_up", marker="circle", size=5,
                                                    line_color=line_color, fill_color=None))
        down = add_glyph(fig, s.track_source, Scatter(x="nu", y=f"{name}_down", marker="inverted_triangle", size=6,
                                                      line_color=line_color, fill_color=None))
        items += [(f"{name}: periodic swirl (dotted: unstable)", [stable, unstable]),
                  (f"{name}: sweep up ○ / down ▽", [up, down])]
        fig.add_tools(HoverTool(renderers=[up, down], tooltips=[
            ("ν_x", "@nu{0.0000}"), (f"{name} up", f"@{name}_up{{0.00000}} (@motion_up)"),
            (f"{name} down", f"@{name}_down{{0.00000}} (@motion_down)")]))
    points = add_glyph(fig, s.points_source, special_points(s.series.radius_columns[0]))
    fig.add_tools(points_hover(points))
    add_legend(fig, [*items, ("special points", [points])], below=True, click_policy="hide")
    return fig


def set_figure(session: AppSession, x_range, style: AxisStyle) -> figure:
    """Return the (ν_x, E_ex) plane: the region of unstable planar response, its boundary, E_min, the linear
    frequencies and the current point; a click sets ν_x and E_ex."""
    s, settings = session.stability, session.analysis
    E_range = Range1d(start=0.0)

    def follow(*_events):
        top = 1.08 * max(settings.E_to, settings.E_from)
        E_range.update(end=top, reset_start=0.0, reset_end=top)

    follow()
    settings.param.watch(follow, ["E_from", "E_to"])
    fig = frequency_figure(x_range, "E_ex", style, height=300, y_range=E_range)
    shading = add_glyph(fig, s.validity_source, Quad(left="left", right="right", bottom="bottom", top="top",
                                                     fill_color="color", fill_alpha="alpha", line_color=None))
    region = add_glyph(fig, s.region_source, Quad(left="left", right="right", bottom="bottom", top="top",
                                                  fill_color=REGION_COLOR, fill_alpha=0.6, line_color=None))
    ends = add_glyph(fig, s.boundary_source, Scatter(x="nu", y="E", marker="circle", size=4, line_color=BOUNDARY_COLOR,
                                                     fill_color=BOUNDARY_COLOR, hatch_color=BOUNDARY_COLOR))
    minimum = add_glyph(fig, s.minimum_source, Scatter(x="nu", y="E", marker="diamond", size=12,
                                                       fill_color=BOUNDARY_COLOR, line_color="black"))
    linear = add_glyph(fig, s.linear_source, Segment(x0="x", x1="x", y0=0.0, y1=1.0, line_color="#888888",
                                                     line_dash="dotted", line_width=1.2))
    add_glyph(fig, s.linear_source, Text(x="x", y=0.0, text="name", text_font_size="9pt", text_color="#555555",
                                         x_offset=3, y_offset=-3, text_baseline="bottom"))
    current = add_glyph(fig, s.current_source, Scatter(x="nu", y="E", marker="star", size=16, fill_color=NU_COLOR,
                                                       line_color="black"))
    fig.add_tools(HoverTool(renderers=[ends], tooltips=[("boundary ν_x", "@nu{0.00000}"), ("E_ex", "@E{0.00000}")]))
    fig.add_tools(HoverTool(renderers=[current], tooltips=[("current ν_x", "@nu{0.0000}"), ("E_ex", "@E{0.00000}")]))
    fig.add_tools(HoverTool(renderers=[minimum], tooltips=[("E_min", "@E{0.00000}"), ("at ν_x", "@nu{0.00000}")]))
    fig.add_tools(HoverTool(renderers=[shading], tooltips=[("planar response", "@cls the model's range"),
                                                           ("wall wave", "@wall{0.00} a")]))
    add_legend(fig, [("planar response unstable: swirling", [region]),
                     ("model range: marginal / outside (greys)", [shading]),
                     ("boundary (interval ends)", [ends]),
                     ("E_min", [minimum]), ("linear frequencies ν1, ν_a, ν_b", [linear]),
                     ("current point (click to move)", [current])], below=True, click_policy="hide")
    return fig


def branch_figures(session: AppSession, x_range, style: AxisStyle) -> tuple[figure, figure]:
    """Return the multiplier and track figures of the current mode set, marking and taking ν_x."""
    figures = multiplier_figure(session, x_range, style), track_figure(session, x_range, style)
    mark_frequency(session.state, figures)
    for fig in figures:
        pick_on_tap(session.state, fig)
    return figures


def bifurcation_view(session: AppSession) -> pn.Column:
    """Return the Bifurcation tab (see the module docstring)."""
    state, s, settings = session.state, session.stability, session.analysis
    x_range, style = frequency_range(settings), frequency_style()
    multipliers, track = (pn.pane.Bokeh(fig, sizing_mode="stretch_width")
                          for fig in branch_figures(session, x_range, style))

    def rebuild(*_events):
        multipliers.object, track.object = branch_figures(session, x_range, style)

    s.param.watch(rebuild, "series")
    plane = set_figure(session, x_range, style)
    pick_on_tap(state, plane, with_amplitude=True)
    run, stop = run_buttons(s.compute, s.cancel, s.param.busy)
    inputs = pn.FlexBox(*(setting_input(settings, n) for n in (*SWEEP_FIELDS[:2], *SET_FIELDS)),
                        pn.widgets.Checkbox.from_param(settings.param.auto, width=CHECKBOX_WIDTH, margin=(30, 10, 0, 10)),
                        sizing_mode="stretch_width")
    progress = pn.Column(*(pn.Row(pn.pane.Markdown(label, width=150, margin=(8, 10, 0, 10),
                                                   styles={"font-size": "0.85em"}), job_progress(job, width=160))
                           for label, job in (("Multipliers, points", s.diagram), ("Bifurcation set", s.set),
                                              ("Track sweep", s.track))), margin=0)
    status = pn.pane.Markdown(s.param.status, sizing_mode="stretch_width", min_width=STATUS_MIN_WIDTH, margin=(0, 10),
                              styles={"font-size": "0.85em"})
    summary = pn.pane.Markdown(s.param.summary, sizing_mode="stretch_width", margin=(0, 10),
                               styles={"font-size": "0.9em"})
    notes = pn.Card(pn.pane.Markdown(pn.bind(lambda items: "\n".join(f"- {n}" for n in items), s.param.notes),
                                     sizing_mode="stretch_width", styles={"font-size": "0.85em"}),
                    title="Notes from the analyses", collapsed=True, sizing_mode="stretch_width",
                    visible=s.param.notes.rx.bool(), margin=(0, 10))

    def caption(text, export, filename):
        return pn.FlexBox(pn.pane.Markdown(text, margin=(5, 10, 0, 10), styles={"font-size": "0.9em"},
                                           sizing_mode="stretch_width", min_width=STATUS_MIN_WIDTH),
                          csv_button(export, filename, width=130), flex_wrap="nowrap", sizing_mode="stretch_width")

    return pn.Column(
        inputs,
        pn.FlexBox(pn.Row(run, stop, progress), status, sizing_mode="stretch_width"),
        *messages(s),
        summary,
        notes,
        caption("**Floquet multipliers** of the planar periodic response: it is stable while both blocks stay "
                "below 1; the nonplanar block crossing 1 is the synchronous Hopf (pitchfork) point.",
                lambda: multipliers_csv(s.diagram.result), "slosh_multipliers.csv"),
        multipliers,
        caption("**Bifurcation track** (Fig. 9): mean polar radii of the nonplanar modes (r2, r5 of the paper's q2, q5) "
                "in the swirling motion against ν_x, from continuation (lines) and from the up/down sweep (markers).",
                lambda: track_csv(s.diagram.result, s.track.result, s.series), "slosh_track.csv"),
        track,
        caption("**Bifurcation set** (Fig. 10): where the planar response is unstable and the liquid swirls, "
                "for E_ex from the range above; the star is the current (ν_x, E_ex).",
                lambda: set_csv(s.set.result), "slosh_set.csv"),
        pn.pane.Bokeh(plane, sizing_mode="stretch_width"),
        sizing_mode="stretch_width",
    )

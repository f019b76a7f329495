"""The Response tab: amplitude–frequency curves of up and down sweeps (paper Fig. 11), one plot per amplitude.

All plots draw the same sources (one per compared case, plus the stability study's branches and special
points), so a finished sweep is one data update per case. Solid lines and circles: up sweep; dashed lines
and triangles: down sweep; a filled marker is a swirling (nonplanar) response, an open one a planar one.
The red line is the current ``ν_x``; clicking a plot moves it there.
"""

from __future__ import annotations

import panel as pn
from bokeh.models import HoverTool
from bokeh.plotting import figure

from ..analyses import COMPARISONS, SWEEP_FIELDS
from ..curves import COORDINATES
from ..session import AppSession
from ..studies import LABELS
from .analysis import (
    frequency_figure,
    frequency_range,
    job_progress,
    mark_frequency,
    messages,
    pick_on_tap,
    run_buttons,
    setting_input,
)

STABLE_COLOR, SWIRL_COLOR = "#000000", "#7b3294"

KEY = ("Solid line, circles: up sweep; dashed, triangles: down sweep; filled marker: swirling (nonplanar) "
       "response, open: planar. Stability overlay (current system, from continuation): wide grey, the stable planar "
       "periodic response; wide purple, the stable swirling one; dotted where unstable; symbols, the special points "
       "(▲ pitchfork, ■ fold, ◆ Neimark–Sacker; hover for details). The red line is the current ν_x: click a plot "
       "to move it.")


def amplitude_figure(session: AppSession, name: str, x_range) -> figure:
    """Return the figure of amplitude ``name`` against ν_x: every case's up and down sweep, the overlay."""
    study, stability = session.response, session.stability
    fig = frequency_figure(x_range, f"max |{LABELS[name]}| (d)", height=220)
    overlay = [
        fig.line("nu", f"{name}_stable", source=stability.branch_source, color=STABLE_COLOR, line_width=3, alpha=0.35),
        fig.line("nu", f"{name}_unstable", source=stability.branch_source, color=STABLE_COLOR, line_width=1.5,
                 line_dash="dotted"),
        fig.line("nu", f"{name}_stable", source=stability.swirl_source, color=SWIRL_COLOR, line_width=3, alpha=0.35),
        fig.line("nu", f"{name}_unstable", source=stability.swirl_source, color=SWIRL_COLOR, line_width=1.5,
                 line_dash="dotted"),
    ]
    fig.multi_line("nu", f"{name}_up", source=study.lines_source, color="color", line_width=2, legend_field="case")
    fig.multi_line("nu", f"{name}_down", source=study.lines_source, color="color", line_width=1.5,
                   line_dash="dashed")
    up = fig.scatter("nu", f"{name}_up", source=study.points_source, marker="circle", size=5, line_color="color",
                     fill_color="fill_up")
    down = fig.scatter("nu", f"{name}_down", source=study.points_source, marker="inverted_triangle", size=6,
                       line_color="color", fill_color="fill_down")
    points = fig.scatter("nu", name, source=stability.points_source, marker="marker", size=10, fill_color="color",
                         line_color="black")
    overlay.append(points)
    for renderer in overlay:
        renderer.visible = study.overlay
    study.param.watch(lambda event: [setattr(r, "visible", event.new) for r in overlay], "overlay")
    fig.add_tools(HoverTool(renderers=[up, down], tooltips=[
        ("case", "@case"), ("ν_x", "@nu{0.0000}"),
        ("up", f"@{{{name}_up}}{{0.00000}} (@motion_up)"), ("down", f"@{{{name}_down}}{{0.00000}} (@motion_down)")]))
    fig.add_tools(HoverTool(renderers=[points], tooltips=[
        ("", "@name"), ("ν_x", "@nu{0.00000}"), ("", "@criticality @branch branch"), ("|μ|", "@mu{0.0000}")]))
    fig.legend.update(location="top_right", label_text_font_size="8pt", background_fill_alpha=0.7, spacing=0,
                      padding=4, margin=4)
    pick_on_tap(session.state, fig)
    return fig


def settings_row(session: AppSession) -> pn.Row:
    """Return the sweep settings (ν range and step, time per frequency, RK4 step) and the two options."""
    settings, study = session.analysis, session.response
    inputs = [setting_input(settings, name) for name in SWEEP_FIELDS]
    options = pn.Column(pn.widgets.Checkbox.from_param(study.param.overlay, margin=(2, 10)),
                        pn.widgets.Checkbox.from_param(settings.param.auto, margin=(2, 10)), margin=(22, 0, 0, 10))
    return pn.Row(*inputs, options, sizing_mode="stretch_width")


def choices_row(session: AppSession) -> pn.Row:
    """Return the one-click comparisons and which amplitudes are plotted."""
    study = session.response
    compare = pn.widgets.RadioButtonGroup.from_param(study.param.compare, options={v: k for k, v in COMPARISONS.items()},
                                                     color="primary", variant="outline")
    shown = pn.widgets.CheckButtonGroup.from_param(study.param.shown, options={LABELS[c]: c for c in COORDINATES},
                                                   color="primary", variant="outline")
    return pn.Row(pn.pane.Markdown("**Compare**", margin=(12, 0, 0, 10)), compare,
                  pn.pane.Markdown("**Plot**", margin=(12, 0, 0, 20)), shown, sizing_mode="stretch_width")


def response_view(session: AppSession) -> pn.Column:
    """Return the Response tab (see the module docstring). A plot is built when its amplitude is first shown."""
    study, state = session.response, session.state
    x_range = frequency_range(session.analysis)
    figures: dict[str, figure] = {}
    holders = {name: pn.Column(sizing_mode="stretch_width", margin=(0, 5)) for name in COORDINATES}

    def show_amplitudes(*_events):
        for name, holder in holders.items():
            if name in study.shown and name not in figures:
                figures[name] = amplitude_figure(session, name, x_range)
                mark_frequency(state, [figures[name]])
                holder.objects = [pn.pane.Bokeh(figures[name], sizing_mode="stretch_width")]
            holder.visible = name in study.shown

    show_amplitudes()
    study.param.watch(show_amplitudes, "shown")
    run, stop = run_buttons(study.compute, study.cancel, study.param.busy)
    status = pn.pane.Markdown(study.param.status, sizing_mode="stretch_width", margin=(8, 10, 0, 10),
                              styles={"font-size": "0.9em"})
    readout = pn.pane.Markdown(study.param.readout, sizing_mode="stretch_width", margin=(0, 10),
                               styles={"font-size": "0.9em"})
    key = pn.pane.Markdown(KEY, sizing_mode="stretch_width", margin=(0, 10), styles={"font-size": "0.8em",
                                                                                     "color": "#555"})
    return pn.Column(
        settings_row(session),
        choices_row(session),
        pn.Row(run, stop, job_progress(study.job), status, sizing_mode="stretch_width"),
        messages(study),
        readout,
        *holders.values(),
        key,
        sizing_mode="stretch_width",
    )

"""The sidebar: preset, the main knobs, and an advanced section (model, damping, run, initial conditions).

Sliders are linked through ``value_throttled``: the state changes when a slider is released, so dragging
never queues stale work. The baffle sliders' ranges follow the tank (``w < a = d/2``, so the width slider ends a
step below ``a``; ``D ≤ h``), and they are disabled while the baffle is off. Every control carries its help
(:func:`app.help.help_text`: symbol, meaning, unit, allowed range) as its tooltip. The
Advanced card is filled when first opened; its modal damping ratios (one per mode, planar and nonplanar
modes apart) and initial conditions (one per coordinate) follow the chosen mode set.
"""

from __future__ import annotations

from collections.abc import Callable

import panel as pn

from slosh_core.params import MODE_SETS

from ..coordinates import mode_coordinates, mode_set_label
from ..help import help_text
from ..labels import is_planar
from ..state import ALL_INITIAL_FIELDS, ALL_ZETA_FIELDS, AppState, initial_fields, zeta_fields

SLIDER_FIELDS = ("nu_x", "E_ex", "zeta_x", "baffle_w", "baffle_D")
SLIDER_STEPS = {name: AppState.param[name].step for name in SLIDER_FIELDS}
"""The sliders' steps: the state's (:class:`app.state.Stepped` keeps the values to their decimals)."""
INPUT_STEPS = {"mu": 0.01, "nu1": 0.001, "B0": 1.0, "h": 0.05, "d": 0.05, **dict.fromkeys(ALL_ZETA_FIELDS, 0.0005),
               **dict.fromkeys(ALL_INITIAL_FIELDS, 0.001)}
MODE_GROUPS = ((True, "*Planar modes* (cos mθ: in the excitation's plane)"),
               (False, "*Nonplanar modes* (sin mθ: swirling)"))


def slider(state: AppState, name: str, **kw) -> pn.widgets.FloatSlider:
    """Return a throttled slider for the state's parameter ``name``."""
    return pn.widgets.FloatSlider.from_param(state.param[name], throttled=True, step=SLIDER_STEPS[name], **kw)


def number_input(state: AppState, name: str) -> pn.widgets.FloatInput:
    """Return a numeric entry for the state's parameter ``name`` (applied on Enter or when it loses focus)."""
    return pn.widgets.FloatInput.from_param(state.param[name], step=INPUT_STEPS[name], width=110,
                                            description=help_text(state, name))


def select(state: AppState, name: str, **kw) -> pn.widgets.Select:
    """Return a drop-down of the state's parameter ``name``."""
    return pn.widgets.Select.from_param(state.param[name], description=help_text(state, name), **kw)


def checkbox(state: AppState, name: str) -> pn.widgets.CheckBoxGroup:
    """Return a check box of the state's Boolean parameter ``name``, its label part of the box.

    A group of one option, not a ``Checkbox``: Bokeh draws a ``Checkbox``'s label as a text beside the box, so a
    click on the label does nothing and a screen reader announces an unnamed box; a group's option is a
    ``<label>`` around its box.
    """
    parameter = state.param[name]
    box = pn.widgets.CheckBoxGroup(options=[parameter.label], value=[parameter.label] if getattr(state, name) else [],
                                   margin=(5, 10))
    box.param.watch(lambda event: setattr(state, name, bool(event.new)), "value")
    state.param.watch(lambda event: setattr(box, "value", [parameter.label] if event.new else []), name)
    return box


def help_icon(state: AppState, name: str) -> pn.widgets.TooltipIcon:
    """Return the help of field ``name`` as an icon, for a control that has no tooltip of its own (sliders and
    groups of options have no ``description``)."""
    return pn.widgets.TooltipIcon(value=help_text(state, name), margin=(5, 0))


def with_help(state: AppState, name: str, control: pn.viewable.Viewable) -> pn.Row:
    """Return ``control`` (of field ``name``) with its :func:`help_icon` on its right."""
    return pn.Row(control, help_icon(state, name), sizing_mode="stretch_width", margin=0)


def _usable_with_baffle(state: AppState, width: pn.widgets.FloatSlider, depth: pn.widgets.FloatSlider) -> None:
    """Make the baffle sliders usable only with the baffle on. (Their ends follow the tank by themselves: they are
    the state's bounds, which :meth:`app.state.AppState.follow_tank` keeps to what the model admits.)"""
    def update(*_events):
        width.disabled = depth.disabled = not state.baffle

    update()
    state.param.watch(update, "baffle")


def deferred_card(build: Callable[[], list], **card_options) -> pn.Card:
    """Return a collapsed card whose contents ``build()`` makes when the card is first opened.

    A collapsed card's contents are still sent to the browser: for the Advanced card, a dozen inputs with
    their tooltips, about a fifth of what a page load costs the server, for a section most visitors never
    open. Built on opening, the card shows the same widgets, a moment later, and only to those who open it.

    They are built without a design of their own, as the page's first contents are: the template then styles
    them as it styled those. (Built after the page, they would take the template's design as their own and
    keep its stand-alone stylesheets: other input sizes and paragraph spacing than the rest of the sidebar.)
    """
    card = pn.Card(collapsed=True, **card_options)

    def fill(*_events):
        if not card.collapsed and not card.objects:
            card.objects = undesigned(build)

    card.param.watch(fill, "collapsed")
    return card


def undesigned(build: Callable[[], list]) -> list:
    """Return ``build()``'s widgets made without a design of their own (see :func:`deferred_card`)."""
    with pn.config.set(design=None):
        return build()


def damping_inputs(state: AppState) -> list:
    """Return an input per mode of the chosen mode set, the planar and the nonplanar modes apart."""
    modes = mode_coordinates(state.dof_names(), state.modes())
    by_field = dict(zip(zeta_fields(state.mode_set), modes.values()))
    out = []
    for planar, title in MODE_GROUPS:
        fields = [f for f, mode in by_field.items() if is_planar(mode) == planar]
        if fields:
            out += [pn.pane.Markdown(title, margin=(0, 5)), pn.GridBox(*(number_input(state, f) for f in fields), ncols=2)]
    return out


def initial_inputs(state: AppState) -> list:
    """Return an input per coordinate of the chosen mode set."""
    return [pn.GridBox(*(number_input(state, f) for f in initial_fields(state.mode_set)), ncols=2)]


def following_mode_set(state: AppState, build: Callable[[AppState], list]) -> pn.Column:
    """Return a column of ``build(state)``, built again when the mode set changes."""
    column = pn.Column(*build(state), margin=0, sizing_mode="stretch_width")
    state.param.watch(lambda _event: setattr(column, "objects", undesigned(lambda: build(state))), "mode_set")
    return column


def advanced_inputs(state: AppState) -> list:
    """Return the contents of the Advanced card: tank, liquid, model, modal damping, run, initial conditions."""
    grid = pn.GridBox(*(number_input(state, f) for f in ("d", "h", "mu", "nu1", "B0")), ncols=2)
    mode_set = pn.widgets.RadioBoxGroup.from_param(state.param.mode_set, options={
        mode_set_label(name): name for name in MODE_SETS}, inline=False)  # buttons would not fit the sidebar
    run = pn.Row(pn.widgets.IntInput.from_param(state.param.t_end, step=50, width=110,
                                                description=help_text(state, "t_end")),
                 select(state, "dt", width=110))
    return [
        pn.pane.Markdown("**Tank and liquid** (cm; μ, ν1, B0 nondimensional)", margin=(0, 5)), grid,
        pn.pane.Markdown("**Model**: sloshing modes, truncation, baffle formula", margin=(0, 5)),
        with_help(state, "mode_set", mode_set),
        pn.Row(select(state, "truncation", width=110), select(state, "baffle_formula", width=110)),
        pn.pane.Markdown("**Modal damping ratios**", margin=(0, 5)), following_mode_set(state, damping_inputs),
        pn.pane.Markdown("**Run** (recompute mode) and **initial conditions** (units of d)", margin=(0, 5)),
        run, following_mode_set(state, initial_inputs),
    ]


def advanced(state: AppState) -> pn.Card:
    """Return the collapsed Advanced card (see :func:`advanced_inputs`), filled when first opened."""
    return deferred_card(lambda: advanced_inputs(state), title="Advanced", sizing_mode="stretch_width")


def controls(state: AppState) -> pn.Column:
    """Return the sidebar's widgets, all linked to ``state``."""
    width, depth = (slider(state, name, sizing_mode="stretch_width") for name in ("baffle_w", "baffle_D"))
    _usable_with_baffle(state, width, depth)
    return pn.Column(
        select(state, "preset", sizing_mode="stretch_width"),
        with_help(state, "nu_x", slider(state, "nu_x", format="0.0000", sizing_mode="stretch_width")),
        with_help(state, "E_ex", slider(state, "E_ex", format="0.0000", sizing_mode="stretch_width")),
        with_help(state, "zeta_x", slider(state, "zeta_x", format="0.000", sizing_mode="stretch_width")),
        with_help(state, "baffle", checkbox(state, "baffle")),
        with_help(state, "baffle_w", width),
        with_help(state, "baffle_D", depth),
        advanced(state),
        sizing_mode="stretch_width",
    )

"""The classroom bugs of the sidebar, headless: every value a slider offers is one the model admits, the baffle
sliders are usable only with the baffle on, the baffle check box edits the state both ways, and every sidebar
control and Advanced input carries its help (symbol, meaning, unit, allowed range)."""

import panel as pn
import pytest

from app.help import UNITS, help_text
from app.state import PRESETS, AppState
from app.views.controls import advanced_inputs, controls

pytestmark = pytest.mark.usefixtures("panel_state")


def sliders(layout) -> dict[str, pn.widgets.FloatSlider]:
    return {s.name: s for s in layout.select(pn.widgets.FloatSlider)}


@pytest.mark.parametrize("preset", list(PRESETS))
def test_every_value_a_slider_offers_is_admitted_by_the_model(preset):
    state = AppState(preset=preset, baffle=True)
    offered = sliders(controls(state))
    assert len(offered) == 5
    for name, slider in offered.items():
        field = next(f for f in ("nu_x", "E_ex", "zeta_x", "baffle_w", "baffle_D") if state.param[f].label == name)
        for value in (slider.start, slider.end):
            state.param.update(**{field: value})
            assert state.problem() == "", (preset, field, value)
        state.param.update(preset=preset)


def test_the_width_slider_ends_a_step_below_the_radius_when_the_tank_changes():
    state = AppState(preset="B", baffle=True)
    width = sliders(controls(state))["Baffle width w (cm)"]
    state.d = 3.06  # a = 1.53 cm: the last step below it is 1.50
    assert width.end == 1.5
    state.baffle_w = width.end
    assert state.problem() == ""


def test_the_baffle_sliders_are_disabled_while_the_baffle_is_off():
    state = AppState(preset="B")
    offered = sliders(controls(state))
    baffle = [offered["Baffle width w (cm)"], offered["Baffle depth D (cm)"]]
    assert all(s.disabled for s in baffle)
    assert not any(s.disabled for name, s in offered.items() if s not in baffle)
    state.baffle = True
    assert not any(s.disabled for s in baffle)
    state.baffle = False
    assert all(s.disabled for s in baffle)


def test_the_baffle_box_is_a_labelled_option_that_edits_the_state_both_ways():
    state = AppState(preset="B")
    box, = controls(state).select(pn.widgets.CheckBoxGroup)
    assert box.options == ["Ring baffle"] and box.value == []
    box.value = ["Ring baffle"]
    assert state.baffle
    state.baffle = False
    assert box.value == []


def help_of(layout) -> list[tuple[str, str]]:
    """Return ``(control, help)`` of every control in ``layout``: an input's description, else the tooltip icon
    next to it."""
    out = []
    for row in layout.select(pn.Row):
        icons = [o for o in row.objects if isinstance(o, pn.widgets.TooltipIcon)]
        controls_ = [o for o in row.objects if isinstance(o, pn.widgets.Widget) and o not in icons]
        if icons:
            out += [(getattr(c, "name", ""), icons[0].value) for c in controls_]
    for w in layout.select(pn.widgets.Widget):
        if "description" in w.param and not isinstance(w, pn.widgets.TooltipIcon):
            out.append((w.name, w.description))
    return out


def test_every_sidebar_control_and_advanced_input_has_help_with_its_unit_and_range():
    state = AppState()
    layout = pn.Column(controls(state), *advanced_inputs(state))
    widgets = [w for w in layout.select(pn.widgets.Widget) if not isinstance(w, pn.widgets.TooltipIcon)]
    helped = help_of(layout)
    assert len(helped) == len(widgets) > 20
    for name, text in helped:
        assert "Unit:" in text and "Allowed:" in text, name
        assert text and text is not None, name
    assert help_text(state, "baffle_w") == ("Baffle width w (cm): Ring width; must be below the tank radius a = d/2. "
                                            "Unit: cm. Allowed: 0 ≤ w < a = d/2 (the tank radius).")
    assert "0.2 … 2" in help_text(state, "nu_x")


def test_help_is_generated_for_every_field_with_a_unit():
    state = AppState()
    for name in UNITS:
        assert help_text(state, name).startswith(state.param[name].label)
    with pytest.raises(KeyError, match="speed"):
        help_text(state, "speed")

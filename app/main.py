"""`panel serve app` entry point: assembles the dashboard (placeholder until the full app lands)."""

import panel as pn

from slosh_core import PRESETS, linear_frequencies

pn.extension()

preset_select = pn.widgets.Select(name="Preset", options=list(PRESETS), value="A")


def frequencies(name):
    lin = linear_frequencies(PRESETS[name])
    rows = "\n".join(f"| ν{i + 1} | {v:.5f} |" for i, v in enumerate(lin.nu))
    return pn.pane.Markdown(f"| quantity | value |\n|---|---|\n{rows}\n| ν_a | {lin.nu_a:.5f} |\n| ν_b | {lin.nu_b:.5f} |")


pn.Column("# slosh", preset_select, pn.bind(frequencies, preset_select)).servable(title="slosh")

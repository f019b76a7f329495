"""``panel serve app`` entry point: assembles the page from the session and the views, nothing else."""

import panel as pn

from .session import AppSession
from .views.bifurcation import bifurcation_view
from .views.controls import controls
from .views.model import model_view
from .views.response import response_view
from .views.simulation import simulation_view

pn.extension("mathjax")

TITLE = "slosh: liquid-filled tank on a spring–damper mass"


def build_page(session: AppSession) -> pn.template.BootstrapTemplate:
    """Return the page: controls in the sidebar, one tab per view.

    Bootstrap rather than Fast: the Fast design fetches its font from Google, which an offline classroom
    cannot reach. No global busy indicator: every toggle of it re-lays out the page in the browser, which
    takes longer than a run.
    """
    tabs = pn.Tabs(
        ("Simulation", simulation_view(session)),
        ("Response", response_view(session)),
        ("Bifurcation", bifurcation_view(session)),
        ("Model & teaching", model_view(session)),
        sizing_mode="stretch_width",
    )
    return pn.template.BootstrapTemplate(title=TITLE, sidebar=[controls(session.state)], main=[tabs],
                                         sidebar_width=330, header_background="#1f4e79", busy_indicator=None)


if pn.state.served:
    _session = AppSession()
    _session.connect()
    pn.state.onload(_session.start)
    build_page(_session).servable(title=TITLE)

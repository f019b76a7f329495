"""The bifurcation view (Floquet multipliers, the Fig. 9 track, the Fig. 10 set): reserved for the periodic-orbit API."""

from __future__ import annotations

import panel as pn

from ..session import AppSession


def bifurcation_view(session: AppSession) -> pn.Column:
    """Return the placeholder of the bifurcation view until ``slosh_core`` offers periodic orbits."""
    return pn.Column(
        "## Bifurcation",
        pn.pane.Alert(
            "Coming with `slosh_core.periodic`: Floquet multipliers of the planar orbit against ν_x, the "
            "bifurcation track (r2, r5 against ν_x, Fig. 9) and the bifurcation set in the (ν_x, E_ex) plane "
            "(Fig. 10) with the current point.",
            alert_type="info"),
        sizing_mode="stretch_width",
    )

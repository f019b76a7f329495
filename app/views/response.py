"""The response view (amplitude–frequency curves from up- and down-sweeps): reserved for the sweep API."""

from __future__ import annotations

import panel as pn

from ..session import AppSession


def response_view(session: AppSession) -> pn.Column:
    """Return the placeholder of the response view until ``slosh_core`` offers sweeps."""
    return pn.Column(
        "## Response",
        pn.pane.Alert(
            "Coming with `slosh_core.sweep`: up- and down-sweep amplitude–frequency curves of X, q1 and q2 for "
            "the current parameters, computed in the background and cached, with the current ν_x marked. "
            "Until then, the guided examples in *Model & teaching* compare single frequencies of Fig. 11.",
            alert_type="info"),
        sizing_mode="stretch_width",
    )

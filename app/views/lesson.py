"""What the guided example just applied says to watch, shown above the plots of the view it opened."""

from __future__ import annotations

import panel as pn

from ..session import AppSession


def lesson_note(session: AppSession) -> pn.pane.Alert:
    """Return the note of the last guided example (``session.lesson``), hidden while there is none."""
    return pn.pane.Alert(session.param.lesson, alert_type="info", sizing_mode="stretch_width", margin=(5, 10),
                         visible=session.param.lesson.rx.bool())

"""The dashboard's one CSV download button: every view's export goes through :func:`csv_button`."""

from __future__ import annotations

import io
from collections.abc import Callable

import panel as pn

NOTHING_YET = "# nothing computed yet: press Compute (or wait for the automatic update) and download again\n"


def csv_button(text: Callable[[], str], filename: str, label: str = "Download CSV",
               width: int = 150) -> pn.widgets.FileDownload:
    """Return a button that downloads ``text()`` (CSV text, computed on each click) as ``filename``; a note
    saying that nothing is computed yet where ``text()`` is empty."""
    return pn.widgets.FileDownload(callback=lambda: io.StringIO(text() or NOTHING_YET), filename=filename,
                                   label=label, color="primary", width=width)

"""The server's own first visit: the analyses of each preset's opening page, computed once when it starts.

A classroom opens the same pages: each preset as it loads, at the paper's E_ex, with the preset's sweep settings
(the guided examples use them too). Their stability analyses (special points, the bifurcation set, its validity
shading) and their sweep (the Response tab's curves and the Bifurcation tab's track) are computed once, in the
analysis pool at its low priority, as soon as the server has started: a first visitor's Response or Bifurcation
tab then shows them "computed earlier on this server" (sweeps from the disk cache) instead of waiting seconds for
them. Work for other choices is unaffected; a visitor's own run takes the CPU first.

``$SLOSH_PREWARM=0`` turns it off (e.g. on a server whose users never open those pages).
"""

from __future__ import annotations

import logging
import os
import threading
from concurrent.futures import Future

from .analyses import AnalysisSettings, DiagramRequest, SetRequest, ShadingRequest, SweepRequest
from .jobs import analysis_pool
from .state import AppState

log = logging.getLogger(__name__)

PREWARM_PRESETS = ("A", "B")
"""The presets whose opening pages are computed when the server starts."""

_started = threading.Event()


def opening_requests(preset: str) -> list:
    """Return the requests the Bifurcation and Response tabs make first for ``preset``'s opening page."""
    state = AppState()
    state.preset = preset  # a change, so that the preset's values are applied (as the page's select does)
    settings = AnalysisSettings()
    settings.apply_preset(preset)
    params = state.system_params()
    return [make.of(params, settings) for make in (DiagramRequest, SetRequest, SweepRequest, ShadingRequest)]


def prewarm(presets=PREWARM_PRESETS) -> list[Future]:
    """Queue the opening requests of ``presets`` in the analysis pool, once per process (later calls return
    ``[]``); return their futures. A failure is logged, never raised: it only means a first visitor waits."""
    if os.environ.get("SLOSH_PREWARM", "1").strip() == "0" or _started.is_set():
        return []
    _started.set()
    share = analysis_pool().share()
    futures = []
    for preset in presets:
        try:
            requests = opening_requests(preset)
        except ValueError:
            log.exception("could not form the opening requests of preset %s", preset)
            continue
        futures += [share.submit(request.run) for request in requests]
    for future in futures:
        future.add_done_callback(_log_failure)
    return futures


def _log_failure(future: Future) -> None:
    if not future.cancelled() and future.exception() is not None:
        log.warning("prewarming an opening page failed", exc_info=future.exception())

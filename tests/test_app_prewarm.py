"""The server's prewarm computes exactly what a first visitor's Bifurcation and Response tabs ask for."""

from __future__ import annotations

import pytest

import app.prewarm as prewarm_module
from app.analyses import STABILITY_RESULTS
from app.runner import run_inline
from app.session import AppSession
from app.testing import ImmediateExecutor, ManualClock

pytestmark = pytest.mark.usefixtures("isolated_app")


def test_the_opening_requests_are_the_ones_a_new_session_makes():
    s = AppSession(executor=ImmediateExecutor(), dispatch=run_inline, clock=ManualClock())
    s.state.preset = "B"
    requests = s.stability.requests()
    assert prewarm_module.opening_requests("B") == [requests[n] for n in ("diagram", "set", "track", "shading")]
    s.close()


def test_prewarm_runs_once_and_can_be_turned_off(monkeypatch):
    monkeypatch.setattr(prewarm_module, "_started", prewarm_module.threading.Event())
    monkeypatch.setenv("SLOSH_PREWARM", "0")
    assert prewarm_module.prewarm() == []
    monkeypatch.setenv("SLOSH_PREWARM", "1")
    submitted = []

    class Share:
        def submit(self, fn):
            submitted.append(fn.__self__)
            from concurrent.futures import Future
            future = Future()
            future.set_result(None)
            return future

    monkeypatch.setattr(prewarm_module, "analysis_pool", lambda: type("Pool", (), {"share": lambda self: Share()})())
    assert len(prewarm_module.prewarm(("A",))) == 4 and prewarm_module.prewarm(("A",)) == []
    assert [type(r).__name__ for r in submitted] == ["DiagramRequest", "SetRequest", "SweepRequest", "ShadingRequest"]


def test_a_prewarmed_analysis_is_shown_as_computed_earlier(tmp_path, monkeypatch):
    monkeypatch.setenv("SLOSH_CACHE_DIR", str(tmp_path))
    s = AppSession(executor=ImmediateExecutor(), dispatch=run_inline, clock=ManualClock())
    s.analysis.param.update(nu_from=0.84, nu_to=0.86)  # a narrow band: the same path, fast
    s.start()
    s.stability.requests()["diagram"].run()  # what the prewarm does with the opening page's request
    computed = STABILITY_RESULTS.computed
    s.stability.compute(["diagram"])
    assert s.stability.diagram.result.shared and "computed earlier on this server" in s.stability.status
    assert STABILITY_RESULTS.computed == computed
    s.close()

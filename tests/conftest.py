"""Shared fixtures: small, fast parameter variants of the paper's systems."""

import pytest

from slosh_core import preset


@pytest.fixture
def panel_state():
    """Forget Panel's global state after a dashboard test (use with ``pytest.mark.usefixtures``)."""
    yield
    from app.testing import reset_panel_state  # only the dashboard's tests import the app

    reset_panel_state()


@pytest.fixture
def system_a():
    return preset("A")


@pytest.fixture
def system_b():
    return preset("B")


def conservative(params):
    """Return ``params`` without damping and excitation (energy must be conserved)."""
    return params.replace(zeta=(0.0,) * len(params.zeta), zeta_x=0.0, zeta_y=0.0, E_ex=0.0, E_ey=0.0, baffle=False)


@pytest.fixture
def isolated_app(tmp_path, monkeypatch):
    """A fresh result cache per dashboard test, no Dask scheduler; Panel's state and the stability memo
    forgotten afterwards (use with ``pytestmark = pytest.mark.usefixtures("isolated_app")``)."""
    from app.analyses import STABILITY_RESULTS  # only the dashboard's tests import the app
    from app.testing import reset_panel_state

    monkeypatch.setenv("SLOSH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("SLOSH_SCHEDULER", raising=False)
    STABILITY_RESULTS.clear()
    yield
    STABILITY_RESULTS.clear()
    reset_panel_state()


@pytest.fixture
def clock():
    """A manual clock for the live runner (``clock.tick()`` advances it)."""
    from app.testing import ManualClock

    return ManualClock()


@pytest.fixture
def session(clock):
    """A started dashboard session running its work inline, with short runs (t = 0 … 50, dt 0.1); modules that
    need another session define their own ``session`` fixture."""
    from app.runner import run_inline
    from app.session import AppSession
    from app.testing import ImmediateExecutor

    s = AppSession(executor=ImmediateExecutor(), dispatch=run_inline, clock=clock)
    s.state.param.update(t_end=50, dt=0.1)
    s.start()
    yield s
    s.close()

"""The dashboard's model-validity shading, headless: the Response strips and the set plane's cells equal what
slosh_core.validity says of the same results."""

import numpy as np
import pytest

from app.curves import validity_cells, validity_strips
from app.runner import run_inline
from app.session import AppSession
from app.testing import ImmediateExecutor, ManualClock
from slosh_core import SweepSettings, preset, sweep
from slosh_core.bifurcation.plane_validity import planar_validity_map
from slosh_core.validity import of_sweep

pytestmark = pytest.mark.usefixtures("isolated_app")


def test_strips_cover_exactly_the_rows_beyond_the_range():
    grid = np.round(np.arange(0.70, 1.101, 0.05), 2)
    results = sweep(preset("A", E_ex=0.004), grid, SweepSettings(t_per=300, dt=0.1), cache=False)
    strips = validity_strips(results)
    rank = {"inside": 0, "marginal": 1, "outside": 2}
    for k, nu in enumerate(grid):
        worst = max(rank[v[k].cls] for v in (of_sweep(results["up"]), of_sweep(results["down"])[::-1]))
        covering = [c for x0, x1, c in zip(strips["x0"], strips["x1"], strips["cls"]) if x0 < nu < x1]
        assert covering == ([] if worst == 0 else [("inside", "marginal", "outside")[worst]]), nu
    assert "outside" in strips["cls"] and min(strips["x0"]) > 0.70  # the resonance is out, the flanks are not


def test_cells_are_the_marginal_and_outside_points_of_the_map():
    vmap = planar_validity_map(preset("A"), np.linspace(0.8, 1.0, 5), [0.001, 0.003, 0.006])
    cells = validity_cells(vmap)
    expected = sum(c in ("marginal", "outside") for row in vmap.cls for c in row)
    assert len(cells["cls"]) == expected > 0
    assert np.allclose(np.diff(sorted(set(cells["left"]) | set(cells["right"]))), 0.05)  # halfway between points


def test_the_set_plane_and_the_sweep_are_shaded_in_a_session():
    s = AppSession(executor=ImmediateExecutor(), dispatch=run_inline, clock=ManualClock())
    s.state.param.update(t_end=50)
    s.analysis.param.update(nu_from=0.84, nu_to=0.92, nu_step=0.02, t_per=200.0, dt=0.1, E_from=0.002, E_to=0.01,
                            E_count=3)
    s.start()
    try:
        s.show_view("Bifurcation")
        assert len(s.stability.validity_source.data["cls"]) > 0
        assert "Model validity" in s.stability.summary
        s.show_view("Response")
        assert set(s.response.validity_source.data["cls"]) <= {"marginal", "outside"}
        assert len(s.response.validity_source.data["cls"]) > 0  # E_ex = 0.010 at resonance: outside
    finally:
        s.close()

"""CSV exports, headless: each view's download holds the numbers of the result it draws, under a header naming
the parameters and units, with the columns documented in app.exports; the time history's download goes
through the same function.

System A over the narrow band of tests/test_app_bifurcation.py (ν_x 0.84–0.88, three values of E_ex), work inline.
"""

import io
import json

import numpy as np
import pandas as pd
import panel as pn
import pytest

from app.exports import multipliers_csv, set_csv, sweeps_csv, track_csv
from app.runner import run_inline
from app.session import AppSession
from app.testing import ImmediateExecutor, ManualClock
from app.views.bifurcation import bifurcation_view
from app.views.export import NOTHING_YET
from app.views.response import response_view
from app.views.simulation import simulation_view
from slosh_core import MODEL_VERSION

SETTINGS = {"nu_from": 0.84, "nu_to": 0.88, "nu_step": 0.01, "t_per": 100.0, "dt": 0.1,
            "E_from": 0.006, "E_to": 0.012, "E_count": 3}

pytestmark = pytest.mark.usefixtures("isolated_app")


@pytest.fixture
def session():
    s = AppSession(executor=ImmediateExecutor(), dispatch=run_inline, clock=ManualClock())
    s.state.param.update(t_end=50)
    s.analysis.param.update(**SETTINGS)
    s.start()
    yield s
    s.close()


def split(text: str) -> tuple[list[str], pd.DataFrame]:
    """Return the ``#`` header lines (without ``# ``) and the table of a CSV export."""
    header = [line[2:] for line in text.splitlines() if line.startswith("#")]
    return header, pd.read_csv(io.StringIO(text), comment="#")


def parameters_in(header: list[str], prefix: str = "parameters: ") -> dict:
    [line] = [line for line in header if line.startswith(prefix)]
    return json.loads(line.removeprefix(prefix))


def downloads(view) -> dict[str, pn.widgets.FileDownload]:
    return {w.filename: w for w in view.select(pn.widgets.FileDownload)}


def test_the_sweeps_csv_holds_every_case_with_its_parameters(session):
    session.show_view("Response")
    study = session.response
    study.compare = "fig11"
    outcome = study.job.result
    header, table = split(sweeps_csv(outcome, study.series))
    assert header[0] == f"slosh amplitude-frequency sweeps (Response tab), model version {MODEL_VERSION}"
    for case in outcome.request.cases:
        assert parameters_in(header, f"parameters of case '{case.label}': ") == case.params.to_dict()
    assert any(line.startswith("units: nu_x over sqrt(k/M)") for line in header)
    assert "sweeps: nu_x 0.84 to 0.88 step 0.01, 100 time units per frequency, RK4 step 0.1" in header
    names = [*study.series.amplitudes, *study.series.radius_columns]
    assert list(table.columns) == ["case", "nu_x", *(f"{n}_{d}" for d in ("up", "down") for n in names),
                                   "motion_up", "motion_down"]
    assert list(table["case"].unique()) == [case.label for case in outcome.request.cases]
    first = outcome.results[0]
    rows = table[table["case"] == outcome.request.cases[0].label]
    np.testing.assert_allclose(rows["nu_x"], first["up"].nu_x, rtol=1e-9)
    np.testing.assert_allclose(rows["q1_up"], first["up"].amplitude["q1"], rtol=1e-9)
    np.testing.assert_allclose(rows["eta_down"], first["down"].amplitude["eta"][::-1], rtol=1e-9)
    assert set(rows["motion_up"]) <= {"planar", "swirling", "stopped"}
    [button] = downloads(response_view(session)).values()
    assert button.filename == "slosh_sweeps.csv" and button.callback().getvalue() == sweeps_csv(outcome, study.series)


def test_the_multipliers_csv_is_the_planar_branch(session):
    session.show_view("Bifurcation")
    outcome = session.stability.diagram.result
    header, table = split(multipliers_csv(outcome))
    assert header[0].startswith("slosh Floquet multipliers of the planar periodic response at E_ex = 0.01")
    assert parameters_in(header) == outcome.request.params.to_dict()
    assert list(table.columns) == ["nu_x", "stable", "mu_planar", "mu_nonplanar"]
    b = outcome.value.branch
    np.testing.assert_allclose(table["mu_nonplanar"], b.max_multiplier_nonplanar, rtol=1e-9)
    assert list(table["stable"]) == [int(s) for s in b.stable]
    pitchfork = outcome.value.points[0]
    assert f"special point: pitchfork at nu_x = {pitchfork.nu_x:.6g} ({pitchfork.criticality})" in header


def test_the_track_csv_has_the_swirl_branches_and_the_sweep(session):
    session.show_view("Bifurcation")
    s = session.stability
    header, table = split(track_csv(s.diagram.result, s.track.result, s.series))
    assert header[0].startswith("slosh bifurcation track") and "r2, r5" in next(h for h in header if "units" in h)
    assert list(table.columns) == ["curve", "nu_x", "stable", "r2", "r5"]
    (sw,) = s.diagram.result.value.swirl_branches
    branch = table[table["curve"] == "swirl branch 1"]
    np.testing.assert_allclose(branch["r2"], sw.radii["q2"], rtol=1e-9)
    runs = s.track.result.results[0]
    np.testing.assert_allclose(table[table["curve"] == "sweep down"]["r5"], runs["down"].radii["q5"][::-1],
                               rtol=1e-9)
    assert table[table["curve"] == "sweep up"]["stable"].isna().all()


def test_the_set_csv_has_one_row_per_interval_and_e_min(session):
    session.show_view("Bifurcation")
    outcome = session.stability.set.result
    found = outcome.value.set
    header, table = split(set_csv(outcome))
    assert header[0].startswith("slosh bifurcation set") and parameters_in(header) == outcome.request.params.to_dict()
    assert list(table.columns) == ["E_ex", "nu_lo", "nu_hi"]
    expected = [(e, lo, hi) for e, ivs in zip(found.E_ex, found.intervals) for lo, hi in (ivs or [(np.nan, np.nan)])]
    np.testing.assert_allclose(table.to_numpy(dtype=float), np.array(expected, dtype=float), rtol=1e-9)
    assert any(line.startswith("E_min = ") or line.startswith("E_min: not located") for line in header)
    assert any(line.startswith("linear frequencies: nu1 = ") for line in header)


def test_every_view_downloads_through_one_button_and_says_when_nothing_is_computed(session):
    assert sweeps_csv(None, session.response.series) == multipliers_csv(None) == set_csv(None) == ""
    assert track_csv(None, None, session.stability.series) == ""
    buttons = downloads(bifurcation_view(session))
    assert set(buttons) == {"slosh_multipliers.csv", "slosh_track.csv", "slosh_set.csv"}
    assert all(b.callback().getvalue() == NOTHING_YET for b in buttons.values())  # the tab was never opened
    [history] = downloads(simulation_view(session)).values()
    header, table = split(history.callback().getvalue())
    assert header[0] == f"slosh time history, model version {MODEL_VERSION}"
    assert parameters_in(header) == session.state.system_params().to_dict() and table.columns[0] == "t"

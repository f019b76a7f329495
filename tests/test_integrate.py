"""simulate(): energy conservation, convergence with step size, tail amplitudes, errors (docs/model.md §8.3, §14.1)."""

import numpy as np
import pytest

from slosh_core import IntegrationError, ModelError, build_model, energy, preset, simulate
from slosh_core.integrate import ENGINES, METHODS

from .conftest import conservative


def _energies(res):
    m = build_model(res.params)
    return np.array([energy(m, P, V) for P, V in zip(res.P, res.V)])


def test_energy_conserved_without_damping_and_excitation():
    """Issue 2: drift < 1e-8 with dt = 0.01, t = 200, q1(0) = 0.05."""
    p = conservative(preset("A"))
    res = simulate(p, t_end=200.0, dt=0.01, initial={"q1": 0.05, "q2": 0.01, "q5": 0.001}, record_every=100)
    E = _energies(res)
    drift = np.max(np.abs(E - E[0])) / E[0]
    assert drift < 1e-8
    # and the motion is genuinely nonlinear (secondary modes driven by the primary ones)
    assert np.max(np.abs(res.coordinate("q3"))) > 1e-4


def test_energy_decays_with_damping():
    p = preset("A", E_ex=0.0)
    res = simulate(p, t_end=100.0, dt=0.05, initial={"q1": 0.05})
    E = _energies(res)
    assert E[-1] < 0.5 * E[0]
    assert np.all(np.diff(E) <= 1e-12)


def test_rk4_converges_at_fourth_order_towards_dop853():
    p = preset("A", nu_x=0.9)
    init = {"q2": 0.01, "q5": 0.001}
    ref = simulate(p, t_end=40.0, dt=0.4, initial=init, method="dop853", rtol=1e-12, atol=1e-14)
    errs = []
    for dt in (0.2, 0.1, 0.05):
        res = simulate(p, t_end=40.0, dt=dt, initial=init, record_every=int(round(0.4 / dt)))
        np.testing.assert_allclose(res.t, ref.t, atol=1e-12)
        errs.append(np.max(np.abs(res.final_state - ref.final_state)))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7) and np.all(orders < 4.4), (errs, orders)


def test_result_carries_histories_and_tail_max():
    p = preset("A", nu_x=0.8)
    res = simulate(p, t_end=50.0, dt=0.1, initial={"q2": 0.01, "dq1": 0.002})
    assert res.P.shape == (501, 6) and res.V.shape == (501, 6) and res.t[-1] == pytest.approx(50.0)
    assert res.dof_names == ("X", "q1", "q2", "q3", "q4", "q5")
    assert res.V[0, 1] == 0.002
    np.testing.assert_allclose(res.eta, res.P @ build_model(p).wall)
    tail = res.tail_max()
    sel = res.t >= 45.0
    assert tail["q1"] == pytest.approx(np.max(np.abs(res.coordinate("q1")[sel])))
    assert set(tail) == {"X", "q1", "q2", "q3", "q4", "q5", "eta"}


def test_excitation_phase_continuous_across_restarts():
    p = preset("A", nu_x=0.9)
    whole = simulate(p, t_end=20.0, dt=0.1)
    first = simulate(p, t_end=10.0, dt=0.1)
    second = simulate(p, t_end=20.0, dt=0.1, t_start=10.0, initial=first.final_state)
    np.testing.assert_allclose(second.final_state, whole.final_state, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(dt=0.0), "dt"),
        (dict(dt=-0.1), "dt"),
        (dict(t_end=-1.0), "t_end"),
        (dict(dt=float("nan")), "dt"),
        (dict(method="euler"), "method"),
        (dict(initial={"q9": 0.1}), "q9"),
        (dict(initial={"q1": float("nan")}), "not finite"),
        (dict(initial=np.zeros(3)), "shape"),
        (dict(dt=0.3, t_end=1.0), "whole steps"),
    ],
)
def test_bad_arguments_raise_clear_errors(kwargs, fragment):
    args = dict(t_end=1.0, dt=0.1) | kwargs
    with pytest.raises(ValueError, match=fragment):
        simulate(preset("A"), **args)


def test_full_truncation_stops_when_mass_matrix_loses_definiteness():
    p = preset("A", truncation="full", zeta=(0.0,) * 5, zeta_x=0.0, E_ex=0.02)
    with pytest.raises(IntegrationError, match="positive definite") as info:
        simulate(p, t_end=300.0, dt=0.1, initial={"q2": 0.01})
    err = info.value
    assert 0 < err.t < 300 and "t = " in str(err)
    assert err.partial is not None and err.partial.t[-1] < err.t
    assert np.all(np.isfinite(err.partial.P))


def test_error_reported_without_raising_on_request():
    p = preset("A", truncation="full", zeta=(0.0,) * 5, zeta_x=0.0, E_ex=0.02)
    res = simulate(p, t_end=300.0, dt=0.1, initial={"q2": 0.01}, raise_on_error=False, method="dop853")
    assert "positive definite" in res.info["error"] and res.t[-1] < 300


def test_diverging_response_is_reported():
    with pytest.raises(IntegrationError, match="diverged"):
        simulate(preset("A"), t_end=5.0, dt=0.1, initial={"X": 3.0})


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_reports_a_diverging_forced_response(method):
    # issue 16: DOP853 used to end in scipy's "f(a) and f(b) must have different signs" (a stop event whose
    # sign came from a side effect); every method must stop with IntegrationError and the history so far
    with pytest.raises(IntegrationError, match="positive definite|diverged") as info:
        simulate(preset("A", E_ex=0.5, nu_x=0.9), t_end=50.0, dt=0.1, method=method)
    err = info.value
    assert 0 < err.t < 50 and "t = " in str(err)
    assert err.partial is not None and len(err.partial.t) > 1 and err.partial.t[-1] <= err.t
    assert np.all(np.isfinite(err.partial.P))


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_reports_a_coordinate_beyond_the_bound(method):
    with pytest.raises(IntegrationError, match="diverged") as info:
        simulate(preset("A"), t_end=5.0, dt=0.1, initial={"X": 3.0}, method=method)
    assert info.value.t <= 0.1 + 1e-12


def test_a_diverged_response_is_not_bad_input():
    # "the state left the model's domain" is a runtime outcome (CLI exit 3), not a ValueError (exit 2)
    assert not issubclass(ModelError, ValueError) and issubclass(ModelError, RuntimeError)
    assert issubclass(IntegrationError, ModelError) and not issubclass(IntegrationError, ValueError)


@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("engine", ENGINES)
def test_every_registered_method_and_engine_runs(method, engine):
    res = simulate(preset("A"), t_end=4.0, dt=0.1, initial={"q2": 0.01}, method=method, engine=engine)
    assert res.method == method and res.info["engine"] == (engine if engine in METHODS[method].engines else "numpy")
    assert len(res.t) == 41 and np.all(np.isfinite(res.P))

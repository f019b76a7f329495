"""Compiled kernels against the reference equations, for every model variant; lane guards."""

import numpy as np
import pytest

from slosh_core import build_model, preset, simulate
from slosh_core.engine import integrate_lanes
from slosh_core.equations import acceleration
from slosh_core.kernels import kernel_for, pack, structure_key

from .test_equations import VARIANTS, _ids


@pytest.mark.parametrize("variant", VARIANTS, ids=_ids)
def test_kernel_rhs_matches_reference(variant):
    p = preset("A", **variant, baffle_w=0.3, baffle_D=0.2, E_ey=0.004 if variant["y_free"] else 0.0)
    m = build_model(p)
    k = kernel_for(p)
    c = pack(p)
    rng = np.random.default_rng(7)
    dy = np.empty(2 * m.ndof)
    for _ in range(5):
        y = 0.03 * rng.normal(size=2 * m.ndof)
        t = rng.uniform(0, 50)
        assert k.rhs(y, t, c, dy) == 0
        ref = acceleration(m, y[: m.ndof], y[m.ndof:], t)
        np.testing.assert_allclose(dy[m.ndof:], ref, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(dy[: m.ndof], y[m.ndof:])


@pytest.mark.parametrize("variant", VARIANTS, ids=_ids)
def test_compiled_rk4_matches_reference_rk4(variant):
    p = preset("A", nu_x=0.9, E_ex=0.004, **variant, baffle_w=0.3, baffle_D=0.2)
    init = {"q2": 0.01, "q5": 0.001}
    fast = simulate(p, t_end=30.0, dt=0.1, initial=init)
    slow = simulate(p, t_end=30.0, dt=0.1, initial=init, engine="numpy")
    np.testing.assert_allclose(fast.P, slow.P, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.V, slow.V, rtol=0, atol=1e-12)
    assert fast.info["engine"] == "numba"


def test_structure_shared_across_values_and_lanes_with_own_parameters():
    a, b = preset("A"), preset("B", baffle=True)
    assert structure_key(a) == structure_key(b) and kernel_for(a) is kernel_for(b)
    y0 = np.zeros((2, 12))
    y0[:, 2] = 0.01
    lanes = integrate_lanes([a.replace(nu_x=0.8), b.replace(nu_x=0.7)], y0, 0.0, 200, 0.1, record_every=10)
    for lane, p in enumerate([a.replace(nu_x=0.8), b.replace(nu_x=0.7)]):
        ref = simulate(p, t_end=20.0, dt=0.1, initial=y0[lane], record_every=10)
        np.testing.assert_allclose(lanes.record[lane], np.column_stack([ref.P, ref.V]), atol=1e-12)
        tail = ref.tail_max()
        # the kernel's tail covers the last 10 % of steps (20 steps), the reference's the last 10 % of samples
        assert lanes.amp_max[lane, 1] == pytest.approx(tail["q1"], rel=0.05)


def test_bad_lane_stops_alone_with_time_and_reason():
    p = preset("A", truncation="full", zeta=(0.0,) * 5, zeta_x=0.0, E_ex=0.02)
    y0 = np.zeros((3, 12))
    y0[:, 2] = 0.01
    y0[2, 0] = 1.9  # X near the bound, grows past it
    lanes = integrate_lanes([p, p.replace(truncation="full", E_ex=0.001), p], y0, 0.0, 3000, 0.1)
    assert lanes.status[0] == 2 and 0 < lanes.t_stop[0] < 300
    assert "positive definite" in lanes.message(0) and "t = " in lanes.message(0)
    assert lanes.status[1] == 0 and lanes.t[1] == pytest.approx(300.0)
    assert lanes.status[2] in (2, 3) and np.all(np.isfinite(lanes.y))


def test_lanes_reject_mixed_structures():
    with pytest.raises(ValueError, match="share"):
        integrate_lanes([preset("A"), preset("A", truncation="full")], np.zeros((2, 12)), 0.0, 10, 0.1)


def test_phase_continuity_across_calls():
    p = preset("A", nu_x=0.93)
    y0 = np.zeros(12)
    y0[2] = 0.01
    whole = integrate_lanes(p, y0, 0.0, 1000, 0.1)
    first = integrate_lanes(p, y0, 0.0, 437, 0.1)
    second = integrate_lanes(p, first.y, first.t, 563, 0.1)
    np.testing.assert_allclose(second.y, whole.y, atol=1e-12)
    assert second.t[0] == pytest.approx(100.0)


def test_with_frequency_equals_repacking():
    from slosh_core.engine import coefficient_matrix, with_frequency

    p = preset("B", baffle=True, nu_x=0.7)
    rows = coefficient_matrix([p, p.replace(E_ex=0.0)])
    changed = with_frequency(p, rows, 0.95)
    np.testing.assert_array_equal(changed[0], pack(p.replace(nu_x=0.95)))
    np.testing.assert_array_equal(changed[1], pack(p.replace(nu_x=0.95, E_ex=0.0)))
    with pytest.raises(ValueError, match="nu_x"):
        with_frequency(p, rows, 0.0)
    # an unexcited lane keeps ν1 as the estimator's reference even when ν_x equals ν1
    free = p.replace(E_ex=0.0, nu_x=p.nu1)
    np.testing.assert_array_equal(with_frequency(p, coefficient_matrix([free]), 0.95)[0],
                                  pack(free.replace(nu_x=0.95)))

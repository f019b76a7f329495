"""Shooting and Floquet multipliers: the scaled period map, exact block structure, linear limit, attractors."""

import math

import numpy as np
import pytest

from slosh_core import preset, simulate
from slosh_core.engine import integrate_lanes
from slosh_core.periodic import (
    ConvergenceError,
    PeriodMap,
    ShootingOptions,
    critical_multipliers,
    linear_multipliers,
    periodic_orbit,
    sort_multipliers,
)


def test_scaled_period_map_is_the_physical_rk4_map():
    p = preset("A", nu_x=0.93, E_ex=0.007)
    pm = PeriodMap(p)
    y = np.array([0.01, 0.05, 0.02, -0.01, 0.003, 0.001, 0.0, 0.04, -0.03, 0.0, 0.01, 0.002])
    scaled = pm.run(pm.to_scaled(y, 0.93), 0.93, 0.007).y[0]
    N = pm.steps
    physical = integrate_lanes(p, y, 0.0, N, 2 * math.pi / 0.93 / N).y[0]
    np.testing.assert_allclose(pm.to_physical(scaled, 0.93), physical, rtol=0, atol=1e-14)


def test_orbit_is_a_fixed_point_of_the_physical_map_and_the_planar_attractor():
    p = preset("A", nu_x=0.9, E_ex=0.005)
    orbit = periodic_orbit(p)
    assert orbit.planar and orbit.residual < 1e-10
    T, N = orbit.period, orbit.steps_per_period
    back = integrate_lanes(p, orbit.y0, 0.0, N, T / N).y[0]
    np.testing.assert_allclose(back, orbit.y0, atol=1e-10)
    # from rest, with no nonplanar seed, the (invariant) planar motion settles on this orbit
    sim = simulate(p, t_end=80 * T, dt=T / N, record_every=1)
    tail = sim.t >= sim.t[-1] - T
    assert np.max(np.abs(sim.coordinate("q1")[tail])) == pytest.approx(orbit.amplitudes["q1"], abs=2e-6)
    assert np.max(np.abs(sim.eta[tail])) == pytest.approx(orbit.amplitudes["eta"], abs=5e-6)
    assert set(orbit.amplitudes) == {"X", "q1", "q2", "q3", "q4", "q5", "eta"}
    # planar response unstable to nonplanar motion here (a real multiplier beyond +1), stable in-plane
    assert orbit.stable_planar and not orbit.stable_nonplanar and not orbit.stable
    assert abs(orbit.multipliers_nonplanar[0].imag) < 1e-12 and orbit.multipliers_nonplanar[0].real > 1


def test_monodromy_of_a_planar_orbit_is_exactly_block_diagonal():
    p = preset("A", nu_x=0.95, E_ex=0.01)
    orbit = periodic_orbit(p)
    pm = PeriodMap(p)
    M = orbit.monodromy
    assert np.all(M[np.ix_(pm.planar, pm.nonplanar)] == 0.0)
    assert np.all(M[np.ix_(pm.nonplanar, pm.planar)] == 0.0)
    assert np.count_nonzero(M[np.ix_(pm.nonplanar, pm.nonplanar)]) > 10
    both = sort_multipliers(np.concatenate([orbit.multipliers_planar, orbit.multipliers_nonplanar]))
    np.testing.assert_allclose(both, orbit.multipliers, atol=1e-9)
    assert orbit.multipliers_planar.size == 8 and orbit.multipliers_nonplanar.size == 4


def test_seven_dof_block_includes_Y_in_the_nonplanar_set():
    p = preset("A", nu_x=0.95, E_ex=0.004, y_free=True)
    pm = PeriodMap(p)
    assert [pm.dof_names[i] for i in pm.nonplanar[:3]] == ["Y", "q2", "q5"]
    orbit = periodic_orbit(p)
    M = orbit.monodromy
    assert np.all(M[np.ix_(pm.planar, pm.nonplanar)] == 0.0) and orbit.multipliers_nonplanar.size == 6
    with pytest.raises(ValueError, match="E_ey"):
        PeriodMap(p.replace(E_ey=0.001))


@pytest.mark.parametrize("nu_x", [0.85, 1.0])
def test_multipliers_at_small_excitation_are_the_damped_linear_ones(nu_x):
    p = preset("A", nu_x=nu_x, E_ex=1e-7)
    orbit = periodic_orbit(p)
    lin_p, lin_n = linear_multipliers(p)
    # exp(λT) of the ODE, up to RK4's error at 128 steps per period (~3e-6)
    np.testing.assert_allclose(orbit.multipliers_planar, lin_p, atol=1e-5)
    np.testing.assert_allclose(orbit.multipliers_nonplanar, lin_n, atol=1e-5)
    # and exactly (to the finite differences) the RK4 map of the linear system: R(λΔt)^N
    pm = PeriodMap(p)
    m = pm.model
    for block, ref in ((pm.planar, orbit.multipliers_planar), (pm.nonplanar, orbit.multipliers_nonplanar)):
        idx = block[: block.size // 2]
        k = idx.size
        C = np.diag(m.damping[idx])
        M0, K = m.M0[np.ix_(idx, idx)], m.K[np.ix_(idx, idx)]
        A = np.block([[np.zeros((k, k)), np.eye(k)], [-np.linalg.solve(M0, K), -np.linalg.solve(M0, C)]])
        z = np.linalg.eigvals(A) * orbit.period / orbit.steps_per_period
        R = (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24) ** orbit.steps_per_period
        np.testing.assert_allclose(ref, sort_multipliers(R), atol=2e-9)


def test_swirl_orbit_from_a_simulation_is_periodic_and_stable():
    p = preset("A", nu_x=0.9, E_ex=0.01)
    T, N = 2 * math.pi / 0.9, 128
    sim = simulate(p, t_end=300 * T, dt=T / N, initial={"q2": 0.01, "q5": 0.001}, record_every=N)
    orbit = periodic_orbit(p, guess=sim.final_state, steps_per_period=N)
    assert not orbit.planar and orbit.stable and orbit.residual < 1e-10
    assert orbit.radii["q2"] == pytest.approx(0.2166, abs=2e-3)
    np.testing.assert_array_equal(orbit.multipliers_planar, orbit.multipliers)
    planar = periodic_orbit(p, steps_per_period=N)
    assert planar.planar and not planar.stable_nonplanar and planar.amplitudes["q2"] == 0.0


def test_bad_inputs_name_the_problem():
    p = preset("A", nu_x=0.9, E_ex=0.005)
    with pytest.raises(ValueError, match="guess"):
        periodic_orbit(p, guess=np.zeros(5))
    with pytest.raises(ValueError, match="steps_per_period"):
        ShootingOptions(steps_per_period=3)
    with pytest.raises(ValueError, match="fd_step"):
        ShootingOptions(fd_step=-1.0)
    with pytest.raises(ConvergenceError):
        periodic_orbit(p, guess=np.full(12, 0.5), planar=False, options=ShootingOptions(max_iter=2))


def test_cancelled_stability_is_a_cancelled_job():
    from slosh_core import Cancelled, CancelToken, bifurcation_points, preset

    token = CancelToken()
    token.cancel()
    with pytest.raises(Cancelled):
        bifurcation_points(preset("A"), 0.8, 1.0, cancel=token)


@pytest.mark.parametrize("variant", [{}, {"y_free": True}])
def test_compiled_broyden_finds_the_newton_orbit_for_every_lane_and_reports_failures(variant):
    p = preset("A", **variant)
    pm = PeriodMap(p)
    f = pm.planar
    nus, Es = np.array([0.85, 0.9, 0.95, 1.0, 0.9, 0.9]), np.array([0.004, 0.005, 0.008, 0.006, 0.005, 0.005])
    Y = np.array([pm.linear_guess(nu, E) for nu, E in zip(nus, Es)])
    A = np.array([lin.jac[f] - np.eye(f.size) for lin in pm.linearize(list(zip(Y, nus, Es)), cols=f)])
    Y[4] += 50.0  # diverges within the period: given up
    A[5] = 0.0  # singular start matrix: given up
    before = pm.lane_steps
    out, jac, state, maps = pm.broyden(Y, pm.rows(nus, Es), A, f, 1e-11, 30)
    assert list(state) == [1, 1, 1, 1, 2, 2]
    assert maps[5] == 1 and maps[4] == 1 and np.all(maps[:4] >= 3)
    assert pm.lane_steps - before == maps.sum() * pm.steps
    for i in range(4):
        ref = periodic_orbit(p.replace(nu_x=float(nus[i]), E_ex=float(Es[i])), planar=True)
        np.testing.assert_allclose(pm.to_physical(out[i], nus[i]), ref.y0, atol=1e-9)
        assert np.all(out[i, pm.nonplanar] == 0.0)
    # out of iterations: state 0, the guess moved but not converged
    _, _, state, maps = pm.broyden(Y[:1], pm.rows(nus[:1], Es[:1]), A[:1], f, 1e-11, 2)
    assert state[0] == 0 and maps[0] == 2


def test_critical_multipliers_of_rows_match_the_sorted_first():
    rng = np.random.default_rng(3)
    W = np.linalg.eigvals(rng.normal(size=(50, 4, 4)))
    W[0] = [0.5 + 0.5j, 0.5 - 0.5j, -0.7, 0.1]  # a conjugate pair of equal modulus first
    got = critical_multipliers(W)
    want = [sort_multipliers(w)[0] for w in W]
    assert np.array_equal(got, want)
    assert got[0] == 0.5 - 0.5j
    assert critical_multipliers(np.zeros((3, 0))).shape == (3,)


def test_compiled_solvers_refuse_arrays_they_would_read_out_of_bounds():
    pm = PeriodMap(preset("A"))
    f = pm.planar
    y = pm.linear_guess(0.9, 0.005)[None]
    rows = pm.rows([0.9], 0.005)
    A = -np.eye(f.size)[None]
    with pytest.raises(ValueError, match="jac has shape"):
        pm.broyden(y, rows, A[:, :-1], f, 1e-9, 3)
    with pytest.raises(ValueError, match="rows has shape"):
        pm.broyden(y, rows[:, :-1], A, f, 1e-9, 3)
    with pytest.raises(ValueError, match="distinct state indices"):
        pm.broyden(y, rows, A, np.append(f[:-1], 99), 1e-9, 3)
    m = f.size
    u, J, c, memory = np.append(y[0, f], 0.9), -np.eye(m + 1), np.eye(m + 1)[-1], np.zeros(2 * m + 4)
    with pytest.raises(ValueError, match="memory has shape"):
        pm.corrector(u, f, True, 0.005, J, c, 0.9, 1e-9, 3, memory[:-1])
    with pytest.raises(ValueError, match="u must be a writeable"):
        pm.corrector(u[::-1], f, True, 0.005, J, c, 0.9, 1e-9, 3, memory)
    assert pm.corrector(u, f, True, 0.005, J, c, 0.9, 1e-9, 3, memory)[1] >= 1  # the right shapes run

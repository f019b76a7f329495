import numpy as np
import pytest
from scipy.special import jv, jvp

from slosh_core.modes import DiscQuadrature, bessel_prime_zero, mode_fields, sampled_modes, wall_value
from slosh_core.params import DEFAULT_MODES


def test_wave_numbers_are_zeros_of_bessel_derivative():
    for (m, n), expected in {(1, 1): 1.841183781, (0, 1): 3.831705970, (2, 1): 3.054236928}.items():
        root = bessel_prime_zero(m, n)
        assert root == pytest.approx(expected, abs=1e-8)
        assert abs(jvp(m, root)) < 1e-12


def test_modes_are_orthonormal_and_satisfy_wall_condition():
    quad, (psi, gx, gy) = sampled_modes(DEFAULT_MODES)
    gram = psi @ (psi * quad.w).T / (np.pi * 0.25)
    np.testing.assert_allclose(gram, np.eye(5), atol=1e-13)
    # radial derivative at the wall vanishes
    theta = np.linspace(0, 2 * np.pi, 13)
    for mode in DEFAULT_MODES:
        _, dx, dy = mode_fields(mode, np.full_like(theta, 0.5), theta)
        assert np.max(np.abs(dx * np.cos(theta) + dy * np.sin(theta))) < 1e-12


def test_gradient_matches_finite_differences():
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-0.3, 0.3, 2)
    h = 1e-6
    for mode in DEFAULT_MODES:
        def f(x, y, mode=mode):
            return mode_fields(mode, np.array([np.hypot(x, y)]), np.array([np.arctan2(y, x)]))[0][0]

        _, dx, dy = mode_fields(mode, np.array([np.hypot(x, y)]), np.array([np.arctan2(y, x)]))
        assert dx[0] == pytest.approx((f(x + h, y) - f(x - h, y)) / (2 * h), rel=1e-6, abs=1e-8)
        assert dy[0] == pytest.approx((f(x, y + h) - f(x, y - h)) / (2 * h), rel=1e-6, abs=1e-8)


def test_quadrature_exact_for_polynomials_and_fields_finite_at_centre():
    q = DiscQuadrature.build(12, 8)
    assert q.w.sum() == pytest.approx(np.pi * 0.25, rel=1e-14)
    assert np.sum(q.w * q.r**4) == pytest.approx(2 * np.pi * 0.5**6 / 6, rel=1e-13)
    for mode in DEFAULT_MODES:
        assert np.all(np.isfinite(mode_fields(mode, np.array([0.0]), np.array([0.3]))))


def test_wall_value_of_planar_primary():
    a1 = wall_value((1, 1, "cos"))
    ka = bessel_prime_zero(1, 1)
    # normalization: (1/S)∫ψ² = 1 with ∫J1² r dr = a²/2 (1 - 1/ka²) J1(ka)²
    assert a1 == pytest.approx(1 / np.sqrt(0.5 * (1 - 1 / ka**2)) * np.sign(jv(1, ka)), rel=1e-12)

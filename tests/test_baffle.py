"""Miles ring-baffle damping and the η_max estimator (docs/model.md §10)."""

import math

import numpy as np
import pytest

from slosh_core import build_model, preset
from slosh_core.baffle import BAFFLE_FORMULAS, log_decrement, miles_gain, primary_envelope
from slosh_core.equations import damping_coefficients, eta_max
from slosh_core.params import BAFFLE_FORMULA_NAMES


def test_paper_formula_value():
    p = preset("B", baffle=True)
    alpha = 1 - (1 - 1.35 / 14.6) ** 2
    expected = 6 * math.sqrt(2 * math.pi) * alpha**1.5 * math.exp(-4.6 * 1.5 / 14.6) * math.sqrt(0.01)
    assert log_decrement(p, 0.01) == pytest.approx(expected, rel=1e-14)


def test_handbook_formula_value():
    p = preset("B", baffle=True, baffle_formula="handbook")
    alpha = 1 - (1 - 1.35 / 14.6) ** 2
    zeta = 2.83 * math.exp(-4.6 * 1.5 / 14.6) * alpha**1.5 * math.sqrt(0.01 / 0.5)
    assert miles_gain(p) * math.sqrt(0.01) == pytest.approx(zeta, rel=1e-14)


def test_baffle_off_or_zero_width_gives_no_damping():
    assert miles_gain(preset("B")) == 0.0
    assert miles_gain(preset("B", baffle=True, baffle_w=0.0)) == 0.0
    assert miles_gain(preset("B", baffle=True, baffle_D=3.0)) < miles_gain(preset("B", baffle=True))
    assert miles_gain(preset("B", baffle=True, baffle_w=3.0)) > miles_gain(preset("B", baffle=True))


@pytest.mark.parametrize("kind", ["planar", "swirl", "elliptic"])
def test_estimator_is_exact_for_single_harmonic_waves(kind):
    """A steady wave at the forcing frequency gets exactly the Miles δ at every instant."""
    p = preset("B", baffle=True, nu_x=0.8)
    m = build_model(p)
    A, B = 0.03, {"planar": 0.0, "swirl": 0.03, "elliptic": 0.01}[kind]
    t = np.linspace(0, 20, 57)
    w = p.nu_x
    P = np.zeros((len(t), m.ndof))
    V = np.zeros_like(P)
    P[:, 1], V[:, 1] = A * np.cos(w * t), -A * w * np.sin(w * t)
    P[:, 2], V[:, 2] = B * np.sin(w * t), B * w * np.cos(w * t)
    eta = eta_max(m, P, V)
    np.testing.assert_allclose(eta, abs(m.wall_primary) * max(A, B), rtol=1e-12)
    delta = log_decrement(p, float(eta[0]))
    zeta_b = damping_coefficients(m, P[5], V[5])[1:] / (2 * m.slosh.nu * np.diag(m.slosh.M0)) - np.array(p.zeta)
    np.testing.assert_allclose(zeta_b, delta / (2 * math.pi), rtol=1e-12)


def test_envelope_is_rotation_invariant():
    rng = np.random.default_rng(2)
    q1, q2, v1, v2 = rng.normal(size=4)
    c, s = math.cos(0.7), math.sin(0.7)
    rot = primary_envelope(c * q1 - s * q2, s * q1 + c * q2, c * v1 - s * v2, s * v1 + c * v2, 0.9)
    assert rot == pytest.approx(primary_envelope(q1, q2, v1, v2, 0.9), rel=1e-13)


def test_formula_registry_names_the_parameter_choices():
    assert tuple(BAFFLE_FORMULAS) == BAFFLE_FORMULA_NAMES
    p = preset("B", baffle=True)
    for name, gain in BAFFLE_FORMULAS.items():
        alpha = 1.0 - (1.0 - p.baffle_w / p.a) ** 2
        assert miles_gain(p.replace(baffle_formula=name)) == gain(alpha, math.exp(-4.6 * p.baffle_D / p.a))
    with pytest.raises(ValueError, match="baffle_formula = 'linear'.*paper"):
        p.replace(baffle_formula="linear")

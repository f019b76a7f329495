import numpy as np
import pytest

import slosh_core.coefficients as coefficients
from slosh_core import build_model, preset
from slosh_core.coefficients import (
    TRUNCATIONS,
    classical_sloshing_mass_ratio,
    geometric_integrals,
    mode_order,
    slosh_coefficients,
    truncation_masks,
)
from slosh_core.modes import sampled_modes, wave_number
from slosh_core.params import DEFAULT_MODES, MODE_SETS, TRUNCATION_NAMES


def test_quadrature_converged():
    coarse = geometric_integrals(0.6, DEFAULT_MODES, (48, 40))
    fine = geometric_integrals(0.6, DEFAULT_MODES, (72, 56))
    for name in ("M0", "M1", "M2", "quartic_grad", "grad_gram", "moment_x"):
        a, b = getattr(coarse, name), getattr(fine, name)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), name


def test_sloshing_mass_equals_classical_formula():
    """docs/model.md §13: (ρc)²/𝕄⁰_11 = m_L · 2 tanh(k1 h)/(k1 h ((k1 a)² − 1))."""
    for name in ("A", "A-h/a=2", "B"):
        p = preset(name)
        c = slosh_coefficients(p)
        m1 = c.coupling_x[0] ** 2 / c.M0[0, 0]
        assert m1 == pytest.approx(p.mu * classical_sloshing_mass_ratio(p.h_over_a), rel=1e-12)


def test_linear_sloshing_frequencies_follow_dispersion_relation():
    p = preset("A")
    c = slosh_coefficients(p)
    k = np.array([wave_number(m) for m in p.modes])
    omega2 = c.g * k * np.tanh(k * p.h / p.d) * (1 + (k * 0.5) ** 2 / p.B0)
    np.testing.assert_allclose(c.nu, np.sqrt(omega2), rtol=1e-12)
    assert c.nu[0] == pytest.approx(p.nu1, rel=1e-14)


def _mass_by_direct_inversion(p, q):
    """𝕄(q) = ρ Gᵀ A(q)⁻¹ G(q) evaluated at q without expanding the inverse (docs/model.md §6.3)."""
    quad, (psi, gx, gy) = sampled_modes(p.modes, 48, 40)
    w = quad.w
    h = p.h / p.d
    k = np.array([wave_number(m) for m in p.modes])
    kap = k * np.tanh(k * h)
    eta = q @ psi
    G = np.einsum("iq,nq,q->ni", psi, psi * (1 + kap[:, None] * eta + 0.5 * k[:, None] ** 2 * eta**2), w)
    grad = np.einsum("iq,jq->ijq", gx, gx) + np.einsum("iq,jq->ijq", gy, gy)
    pp = np.einsum("iq,jq->ijq", psi, psi)
    F0 = grad + np.einsum("n,k,nkq->nkq", kap, kap, pp)
    F1 = (kap[:, None] + kap[None, :])[:, :, None] * grad + (np.outer(k**2, kap) + np.outer(kap, k**2))[:, :, None] * pp
    A = np.diag(kap) * np.pi / 4 + np.einsum("q,nkq,q->nk", eta, F0, w) + 0.5 * np.einsum("q,nkq,q->nk", eta**2, F1, w)
    return slosh_coefficients(p).rho * G.T @ np.linalg.solve(A, G)


def test_mass_expansion_is_second_order_accurate():
    """The stored M0 + M1 q + M2 q q differs from the direct inverse by O(|q|³) (ratio 8 per halving)."""
    p = preset("A", truncation="full")
    c = slosh_coefficients(p)
    d = np.random.default_rng(0).normal(size=5)
    errs = []
    for s in (0.04, 0.02, 0.01):
        q = s * d
        poly = c.M0 + c.M1 @ q + (c.M2 @ q) @ q
        errs.append(np.max(np.abs(_mass_by_direct_inversion(p, q) - poly)))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all(ratios > 7.0) and np.all(ratios < 9.0), ratios


def test_tensors_are_symmetric():
    c = slosh_coefficients(preset("B", truncation="full"))
    np.testing.assert_allclose(c.M1, c.M1.transpose(1, 0, 2), atol=1e-15)
    np.testing.assert_allclose(c.M2, c.M2.transpose(1, 0, 2, 3), atol=1e-15)
    np.testing.assert_allclose(c.M2, c.M2.transpose(0, 1, 3, 2), atol=1e-15)
    np.testing.assert_allclose(c.U4, c.U4.transpose(1, 0, 3, 2), atol=1e-18)


def test_nm_truncation_keeps_only_fourth_order_terms():
    p = preset("A")
    c = slosh_coefficients(p)
    m1, m2, m4 = truncation_masks(p.modes, "nm")
    assert not np.any(c.M1[~m1]) and not np.any(c.M2[~m2]) and not np.any(c.U4[~m4])
    # the secondary-secondary block of M(q) is constant in the nm truncation
    assert not np.any(c.M1[2:, 2:, :])
    full = slosh_coefficients(p.replace(truncation="full"))
    assert np.count_nonzero(full.M1) > np.count_nonzero(c.M1)
    # the kept terms are the same numbers
    np.testing.assert_array_equal(c.M1[m1], full.M1[m1])


def test_no_surface_tension_means_no_quartic_potential():
    c = slosh_coefficients(preset("A", B0=float("inf")))
    assert c.sigma == 0 and not np.any(c.U4)


def test_coefficients_are_cached_per_geometry():
    p = preset("A", h=2.345)
    c1 = slosh_coefficients(p)
    assert slosh_coefficients(p.replace(nu_x=0.5, E_ex=0.0)) is c1
    assert slosh_coefficients(p.replace(h=2.4)) is not c1


def test_truncation_registry_names_the_parameter_choices():
    assert tuple(TRUNCATIONS) == TRUNCATION_NAMES
    for name in TRUNCATIONS:
        m1, m2, m4 = truncation_masks(DEFAULT_MODES, name)
        assert m1.shape == (5,) * 3 and m2.shape == m4.shape == (5,) * 4
    assert truncation_masks(DEFAULT_MODES, "full")[1].all()
    with pytest.raises(ValueError, match="truncation = 'third'.*nm"):
        truncation_masks(DEFAULT_MODES, "third")
    with pytest.raises(ValueError, match="truncation = 'third'"):
        preset("A", truncation="third")


def test_mode_order_follows_the_azimuthal_rule():
    """Primary (1, 1) first order; the m = 0 and m = 2 families (any n) second; everything else third."""
    orders = {(1, 1): 1, (0, 1): 2, (0, 3): 2, (2, 1): 2, (2, 2): 2, (1, 2): 3, (1, 3): 3, (3, 1): 3, (4, 1): 3}
    for (m, n), order in orders.items():
        for kind in ("cos", "sin"):
            assert mode_order((m, n, kind)) == order


def _hand_order(mode):
    """The rule before the theory assigned the orders: 1 for the (1, 1) pair, 2 for every other mode."""
    return 1 if mode[:2] == (1, 1) else 2


def _model_tensors(params):
    m = build_model(params)
    return {name: np.array(getattr(m, name)) for name in ("M0", "M1", "M2", "K", "U4", "gamma0", "gamma1")}


@pytest.mark.filterwarnings("ignore::slosh_core.SloshWarning")  # B with 8 and 12 modes: (0, 2) near 2 ω1
@pytest.mark.parametrize("name", ["A", "A-h/a=2", "B"])
def test_the_ordering_rule_reproduces_the_paper_model_exactly(name, monkeypatch):
    """5 modes: the masks and every tensor of the Model are bitwise those of the hand-assigned orders, for
    both truncations. 8 and 12 modes: the masks drop more M1 entries, all of them zero by the angular rule."""
    cases = [(modes, truncation) for modes in MODE_SETS.values() for truncation in TRUNCATIONS]
    params = [preset(name, modes=modes, truncation=truncation, zeta=(0.001,) * len(modes)) for modes, truncation in cases]
    new = [(truncation_masks(modes, truncation), _model_tensors(p)) for (modes, truncation), p in zip(cases, params)]
    coefficients._coefficients_cached.cache_clear()
    monkeypatch.setattr(coefficients, "mode_order", _hand_order)
    try:
        old = [(truncation_masks(modes, truncation), _model_tensors(p)) for (modes, truncation), p in zip(cases, params)]
    finally:
        coefficients._coefficients_cached.cache_clear()
    for (modes, truncation), (new_masks, new_model), (old_masks, old_model) in zip(cases, new, old):
        if modes == DEFAULT_MODES or truncation == "full":
            for a, b in zip(new_masks, old_masks):
                np.testing.assert_array_equal(a, b)
        for tensor in new_model:
            np.testing.assert_array_equal(new_model[tensor], old_model[tensor], err_msg=f"{len(modes)} modes {tensor}")


def test_third_order_modes_keep_only_linear_terms():
    """(1, 2) and (3, 1) enter L only through M0, K and the coupling; the masks stay symmetric in the two
    velocity indices, so the truncated L is a Lagrangian and conserves its energy."""
    modes = MODE_SETS["12"]
    remote = np.array([mode_order(m) == 3 for m in modes])
    m1, m2, m4 = truncation_masks(modes, "nm")
    assert remote.sum() == 4
    assert not m1[remote].any() and not m1[:, remote].any() and not m1[:, :, remote].any()
    assert not m2[remote].any() and not m4[remote].any()
    np.testing.assert_array_equal(m1, m1.transpose(1, 0, 2))
    np.testing.assert_array_equal(m2, m2.transpose(1, 0, 2, 3))
    c = slosh_coefficients(preset("A", modes=modes, zeta=(0.001,) * len(modes)))
    assert c.coupling_x[modes.index((1, 2, "cos"))] != 0

"""Invariants of the equations of motion: energy, symmetries, structure (docs/model.md §8.3, §9, §12)."""

import numpy as np
import pytest

from slosh_core import build_model, preset
from slosh_core.equations import acceleration, energy, forces, mass_matrix, potential_energy

from .conftest import conservative

VARIANTS = [
    dict(y_free=y, truncation=tr, baffle=b)
    for y in (False, True)
    for tr in ("nm", "full")
    for b in (False, True)
]


def _ids(v):
    return f"{'7' if v['y_free'] else '6'}dof-{v['truncation']}-{'baffle' if v['baffle'] else 'plain'}"


def _random_state(model, scale=0.05, seed=0):
    rng = np.random.default_rng(seed)
    return scale * rng.normal(size=model.ndof), scale * rng.normal(size=model.ndof)


def _reflection(model):
    s = np.ones(model.ndof)
    for name in ("Y", "q2", "q5"):
        if name in model.dof_names:
            s[model.index(name)] = -1
    return np.diag(s)


def _rotation(model):
    """90° rotation: (X, Y) → (−Y, X), (q1, q2) → (−q2, q1), q3 → q3, q4 → −q4, q5 → −q5."""
    n = model.ndof
    R = np.zeros((n, n))
    i = model.index
    R[i("X"), i("Y")] = -1
    R[i("Y"), i("X")] = 1
    R[i("q1"), i("q2")] = -1
    R[i("q2"), i("q1")] = 1
    R[i("q3"), i("q3")] = 1
    R[i("q4"), i("q4")] = -1
    R[i("q5"), i("q5")] = -1
    return R


@pytest.mark.parametrize("variant", VARIANTS, ids=_ids)
def test_conformance(variant):
    """Every model variant: symmetric PD mass matrix at rest, exact power balance of the Lagrangian form,
    reflection symmetry, linear frequency of q1."""
    p = preset("A", **variant, baffle_w=0.3, baffle_D=0.2)
    m = build_model(p)
    P, V = _random_state(m)
    M = mass_matrix(m, P)
    np.testing.assert_allclose(M, M.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(mass_matrix(m, 0 * P)) > 0)

    # d/dt E = Ṗ·Q along any motion: check with the exact acceleration and a centred difference.
    t, h = 0.3, 1e-5
    A = acceleration(m, P, V, t)
    dE = (energy(m, P + h * V + h**2 / 2 * A, V + h * A) - energy(m, P - h * V + h**2 / 2 * A, V - h * A)) / (2 * h)
    Mconst = mass_matrix(m, P)
    conservative_force = forces(build_model(conservative(p)), P, V, t)
    power = V @ (Mconst @ A - conservative_force)
    assert dE == pytest.approx(power, rel=1e-6, abs=1e-12)

    S = _reflection(m)
    np.testing.assert_allclose(acceleration(m, S @ P, S @ V, t), S @ A, atol=1e-13)

    k11 = m.K[m.index("q1"), m.index("q1")]
    assert np.sqrt(k11 / m.M0[m.index("q1"), m.index("q1")]) == pytest.approx(p.nu1, rel=1e-13)


@pytest.mark.parametrize("truncation", ["nm", "full"])
@pytest.mark.parametrize("baffle", [False, True])
def test_rotation_by_90_degrees_maps_solutions(truncation, baffle):
    base = preset("A", y_free=True, truncation=truncation, baffle=baffle, baffle_w=0.3, zeta_y=0.05)
    m = build_model(base.replace(E_ex=0.01, E_ey=0.0))
    m_rot = build_model(base.replace(E_ex=0.0, E_ey=0.01))
    R = _rotation(m)
    P, V = _random_state(m, seed=3)
    for t in (0.0, 1.7):
        np.testing.assert_allclose(acceleration(m_rot, R @ P, R @ V, t), R @ acceleration(m, P, V, t), atol=1e-13)


def test_planar_subspace_is_invariant():
    m = build_model(preset("A"))
    P, V = _random_state(m)
    for name in ("q2", "q5"):
        P[m.index(name)] = V[m.index(name)] = 0.0
    A = acceleration(m, P, V, 0.4)
    assert A[m.index("q2")] == 0.0 and A[m.index("q5")] == 0.0


def test_structure_couples_linearly_to_planar_primary_only():
    m = build_model(preset("B", y_free=True))
    row = m.M0[m.index("X")]
    nonzero = {m.dof_names[i] for i in np.nonzero(row)[0]}
    assert nonzero == {"X", "q1"}
    assert not np.any(m.M1[m.index("X")]) and not np.any(m.M2[m.index("X")])


def test_potential_is_quadratic_without_surface_tension():
    m = build_model(preset("A", B0=float("inf"), truncation="full"))
    P = np.random.default_rng(5).normal(size=m.ndof)
    assert potential_energy(m, 2 * P) == pytest.approx(4 * potential_energy(m, P), rel=1e-13)

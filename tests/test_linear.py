"""Linear and coupled frequencies against the paper (docs/model.md §13)."""

import numpy as np
import pytest
from scipy.linalg import eigh

from slosh_core import linear_frequencies, preset
from slosh_core.coefficients import slosh_coefficients
from slosh_core.params import MODE_SETS


def test_system_b_coupled_frequencies():
    lin = linear_frequencies(preset("B"))
    assert lin.nu_a == pytest.approx(0.6617, abs=5e-5)
    # paper prints 1.0384; the model gives 1.03847 (difference 7e-5, see the reproduction report)
    assert lin.nu_b == pytest.approx(1.0384, abs=1e-4)


def test_system_a_printed_depth_within_0p3_percent():
    lin = linear_frequencies(preset("A"))
    assert lin.nu_a == pytest.approx(0.8428, rel=3e-3)
    assert lin.nu_b == pytest.approx(1.0101, rel=3e-3)


def test_system_a_with_h_equal_d_within_0p05_percent():
    lin = linear_frequencies(preset("A-h/a=2"))
    assert lin.nu_a == pytest.approx(0.8428, rel=5e-4)
    assert lin.nu_b == pytest.approx(1.0101, rel=5e-4)


def test_frequencies_bracket_first_sloshing_frequency_and_ordering():
    for name in ("A", "A-h/a=2", "B"):
        p = preset(name)
        lin = linear_frequencies(p)
        assert lin.nu_a < min(p.nu1, lin.nu_structure) <= max(p.nu1, lin.nu_structure) < lin.nu_b
        assert lin.nu[0] == pytest.approx(p.nu1) and lin.nu[1] == pytest.approx(p.nu1)
        assert lin.nu[3] == pytest.approx(lin.nu[4])


@pytest.mark.parametrize("name", ["A", "A-h/a=2", "B"])
def test_paper_modes_pair_is_the_two_by_two_problem_bitwise(name):
    """Only q1 couples to X among the paper's modes: the full problem's pair is the (X, q1) problem's."""
    p = preset(name)
    c = slosh_coefficients(p)
    mass = np.array([[1 + p.mu, c.coupling_x[0]], [c.coupling_x[0], c.M0[0, 0]]])
    low, high = np.sqrt(eigh(np.diag([1.0, c.K[0, 0]]), mass, eigvals_only=True))
    lin = linear_frequencies(p)
    assert (lin.nu_a, lin.nu_b) == (low, high)
    # the full list: the pair, and the four modes that do not couple at their own frequencies
    expected = np.sort([low, high, *lin.nu[1:]])
    np.testing.assert_allclose(lin.coupled, expected, rtol=1e-13)


def test_eight_modes_couple_the_second_radial_mode_to_x():
    """With (1, 2, cos) the X block is 3×3: the pair moves a little and a third coupled frequency appears
    above ν(1, 2); with Y free the (Y, q2, (1, 2, sin)) block repeats the same three."""
    modes = MODE_SETS["8"]
    p = preset("A", modes=modes, zeta=(0.001,) * 8)
    lin, paper = linear_frequencies(p), linear_frequencies(preset("A"))
    assert len(lin.coupled) == 9
    assert 0 < paper.nu_a - lin.nu_a < 1e-4 and 0 < paper.nu_b - lin.nu_b < 1e-3
    i12 = modes.index((1, 2, "cos"))
    uncoupled = [nu for i, nu in enumerate(lin.nu) if i not in (0, i12)]
    rest = list(lin.coupled)
    for nu in (lin.nu_a, lin.nu_b, *uncoupled):
        rest.remove(min(rest, key=lambda v: abs(v - nu)))
    assert rest[0] == pytest.approx(lin.nu[i12], rel=2e-3) and rest[0] > lin.nu[i12]
    np.testing.assert_allclose(sorted([lin.nu_a, lin.nu_b, *uncoupled, rest[0]]), lin.coupled, rtol=1e-12)
    free = linear_frequencies(p.replace(y_free=True))
    assert (free.nu_a, free.nu_b) == pytest.approx((lin.nu_a, lin.nu_b), rel=1e-12) and len(free.coupled) == 10
    x_block = [lin.nu_a, lin.nu_b, rest[0]]  # the (Y, q2, (1, 2, sin)) block replaces ν(1, 1) and ν(1, 2)
    sin_modes = [lin.nu[modes.index((1, 1, "sin"))], lin.nu[modes.index((1, 2, "sin"))]]
    others = [nu for nu in lin.coupled if min(abs(nu - v) for v in x_block + sin_modes) > 1e-9]
    np.testing.assert_allclose(sorted(others + 2 * x_block), free.coupled, rtol=1e-12)

"""Linear and coupled frequencies against the paper (docs/model.md §13)."""

import pytest

from slosh_core import linear_frequencies, preset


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

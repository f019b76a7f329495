"""Internal resonances that the Narimanov–Moiseev ordering assumes away, and their warning (docs/model.md §8.1)."""

import math
import warnings

import pytest

from slosh_core import SloshWarning, build_model, internal_resonances, linear_frequencies, preset
from slosh_core.params import MODE_SETS


def with_modes(params, name):
    modes = MODE_SETS[name]
    return params.replace(modes=modes, zeta=(params.zeta + (params.zeta[-1],) * len(modes))[: len(modes)])


def test_eight_modes_at_h_over_a_one_warn_of_the_two_to_one_resonance():
    """(0, 2) sits at 2.018 ω1 in system B at h/a = 1 (2.0018 without surface tension): a 2:1 resonance."""
    p = with_modes(preset("B", h=14.6), "8")
    assert p.h_over_a == pytest.approx(1.0)
    (found,) = internal_resonances(p)
    assert found.mode == (0, 2, "cos") and found.near == 2 and found.ratio == pytest.approx(2.0177, abs=1e-4)
    for run in (build_model, linear_frequencies):
        with pytest.warns(SloshWarning, match=r"ω\(0, 2, cos\)/ω\(1, 1\) = 2\.0177, near 2:1"):
            run(p)
    (capillary_free,) = internal_resonances(p.replace(B0=math.inf))
    assert capillary_free.ratio == pytest.approx(2.0018, abs=1e-4)


@pytest.mark.parametrize("name", ["A", "A-h/a=2", "B"])
def test_the_paper_presets_do_not_warn(name):
    assert internal_resonances(preset(name)) == ()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SloshWarning)
        build_model(preset(name))
        linear_frequencies(preset(name))


def test_larger_mode_sets_at_the_presets_depths():
    """System A's strong surface tension (B0 = 66) keeps (0, 2) at 2.52 ω1; system B's (h/a = 1.236) has it
    at 1.988 ω1 with 8 and 12 modes; (2, 2) at 1.943 ω1 is outside 2 %, and inside at h/a = 1 (1.971)."""
    for name in ("A", "A-h/a=2"):
        for modes in ("8", "12"):
            assert internal_resonances(with_modes(preset(name), modes)) == ()
    for modes in ("8", "12"):
        (found,) = internal_resonances(with_modes(preset("B"), modes))
        assert found.mode == (0, 2, "cos") and found.ratio == pytest.approx(1.9884, abs=1e-4)
    at_one = internal_resonances(with_modes(preset("B", h=14.6), "12"))
    assert [r.mode for r in at_one] == [(0, 2, "cos"), (2, 2, "cos"), (2, 2, "sin")]
    assert internal_resonances(with_modes(preset("B"), "12"), tol=0.03)[1].ratio == pytest.approx(1.9426, abs=1e-4)


def test_third_order_modes_are_checked_against_three_to_one_only():
    """(1, 2) near 2 ω1 in system A (1.987) is no resonance: q1² drives m = 0, 2 only. (1, 5) near 3 ω1 is one:
    the cubic products of the primary modes hold m = 1 at 3 ω1."""
    p = with_modes(preset("A"), "8")
    assert linear_frequencies(p).nu[5] / p.nu1 == pytest.approx(1.9866, abs=1e-4)
    assert internal_resonances(p) == ()
    modes = (*MODE_SETS["paper-5"], (1, 5, "cos"))
    shallow = preset("B", h=11.55, B0=math.inf, modes=modes, zeta=(0.001,) * 6)
    (found,) = internal_resonances(shallow)
    assert found.mode == (1, 5, "cos") and found.near == 3 and abs(found.ratio / 3 - 1) < 0.02

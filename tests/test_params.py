import math

import pytest

from slosh_core import PRESETS, SystemParams, preset


def test_presets_match_model_md():
    a, a2, b = preset("A"), preset("A-h/a=2"), preset("B")
    assert (a.d, a.h, a.B0, a.mu, a.nu1) == (3.1, 3.0, 66.0, 0.16, 0.9024)
    assert a2.h == a2.d == 3.1
    assert (b.d, b.h, b.B0, b.mu, b.nu1, b.zeta_x) == (29.2, 18.05, 2870.0, 0.8253, 0.8495, 0.098)
    assert (b.baffle_w, b.baffle_D) == (1.35, 1.50)
    assert set(PRESETS) == {"A", "A-h/a=2", "B"}


def test_params_are_immutable_and_replace_validates():
    p = preset("A")
    with pytest.raises(AttributeError):
        p.mu = 0.2
    assert p.replace(mu=0.2).mu == 0.2
    with pytest.raises(ValueError, match="mu"):
        p.replace(mu=-0.1)


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"h": -1.0}, "h = -1.0"),
        ({"d": 0.0}, "d = 0.0"),
        ({"nu_x": 0.0}, "nu_x = 0.0"),
        ({"nu_x": math.nan}, "nu_x = nan"),
        ({"E_ex": math.inf}, "E_ex = inf"),
        ({"baffle_w": 1.55}, r"baffle_w = 1.55 .*\[0, 1.55\)"),
        ({"baffle_D": -0.1}, "baffle_D"),
        ({"zeta": (0.1, 0.1, 0.1, 0.1, -0.1)}, "zeta5"),
        ({"zeta": (0.1,)}, "one per mode"),
        ({"truncation": "third"}, "truncation"),
        ({"baffle_formula": "x"}, "baffle_formula"),
        ({"B0": 0.0}, "B0"),
        ({"modes": ((1, 1, "sin"),), "zeta": (0.0,)}, r"\(1, 1, 'cos'\)"),
        ({"mu": "0.1"}, "mu"),
    ],
)
def test_bad_values_name_parameter_and_range(changes, fragment):
    with pytest.raises(ValueError, match=fragment):
        preset("A", **changes)


def test_round_trip_dict():
    p = preset("B", baffle=True, B0=math.inf)
    assert SystemParams.from_dict(p.to_dict()) == p
    with pytest.raises(ValueError, match="unknown"):
        SystemParams.from_dict({"nope": 1})


def test_unknown_preset():
    with pytest.raises(ValueError, match="preset"):
        preset("C")


@pytest.mark.parametrize("changes, fragment", [
    ({"d": 1e308}, r"d = 1e\+308 is not allowed: it must be a finite number in \[0.001, 100000\]"),
    ({"h": 1e-300}, r"h = 1e-300 is not allowed: .*\[0.001, 100000\]"),
    ({"h": 0.005, "d": 3.1}, r"h/a = 0.00322581 .* \[0.01, 1000\]"),
    ({"mu": 1e308}, r"mu = 1e\+308 .*\[0.0001, 100\]"),
    ({"nu1": 1e308}, r"nu1 = 1e\+308 .*\[0.01, 20\]"),
    ({"nu1": 1e-300}, r"nu1 = 1e-300"),
    ({"nu_x": 1e-300}, r"nu_x = 1e-300 .*\[0.01, 20\]"),
    ({"B0": 1e-300}, r"B0 = 1e-300 .*\[0.1, 1e\+12\]"),
    ({"B0": float("nan")}, r"B0 = nan"),
    ({"modes": tuple((1, n, "cos") for n in range(1, 11)) + tuple((1, n, "sin") for n in range(1, 11))
      + ((0, 1, "cos"), (0, 2, "cos"), (0, 3, "cos"), (0, 4, "cos"), (0, 5, "cos")), "zeta": (0.03,) * 25},
     "at most 24"),
    ({"modes": ((1, 1, "cos"), (99, 1, "cos")), "zeta": (0.03, 0.03)}, r"m <= 10"),
])
def test_physical_bounds_name_parameter_value_and_range(changes, fragment):
    """Issue 16: 1e308 or 1e-300 used to overflow in the coefficients, or pass with RuntimeWarnings."""
    with pytest.raises(ValueError, match=fragment):
        preset("A").replace(**changes)


def test_every_bound_has_a_reason_and_the_presets_are_inside():
    from slosh_core.params import BOUNDS, PRESETS

    assert all(b.reason for b in BOUNDS.values())
    for p in PRESETS.values():
        assert BOUNDS["h_over_a"].contains(p.h_over_a) and BOUNDS["mu"].contains(p.mu)
    assert preset("A", B0=math.inf).B0 == math.inf, "inf still turns surface tension off"

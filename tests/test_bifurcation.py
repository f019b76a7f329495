"""Bifurcation points and set of the planar response, cross-checked against brute-force chained sweeps."""

import json

import numpy as np
import pytest

from slosh_core import MODE_SETS, preset
from slosh_core.bifurcation import BifurcationSetOptions, bifurcation_points, bifurcation_set
from slosh_core.cli import main
from slosh_core.engine import coefficient_matrix, integrate_lanes, with_frequency
from slosh_core.periodic import periodic_orbit
from slosh_core.progress import Cancelled


@pytest.fixture(scope="module")
def diagram_a():
    return bifurcation_points(preset("A", E_ex=0.01), 0.8, 1.05)


def chained_sweeps(params, sweeps, t_per=600.0, dt=0.1, seed=1e-4):
    """Brute force (the paper's experiment-simulating algorithm), one lane per sweep: each frequency starts from
    the previous one's final state and time (continuous excitation phase); a tiny q2 is re-seeded where it has
    died out. Return the tail mean polar radius r2 per sweep and frequency."""
    rows0 = coefficient_matrix([params])[0]
    L, n_freq = len(sweeps), len(sweeps[0])
    y, t = np.zeros((L, 12)), np.zeros(L)
    steps = int(round(t_per / dt))
    r2 = np.zeros((L, n_freq))
    for k in range(n_freq):
        rows = with_frequency(params, np.repeat(rows0[None], L, 0), np.array([s[k] for s in sweeps]))
        y[:, 2] = np.where(np.abs(y[:, 2]) < seed, seed, y[:, 2])
        res = integrate_lanes(params, y, t, steps, dt, tail_steps=steps // 5, coefficients=rows)
        assert np.all(res.status == 0)
        y, t = res.y, res.t
        r2[:, k] = res.radius_mean[:, 2]
    return r2


def test_system_a_pitchforks_intervals_and_swirl(diagram_a):
    d = diagram_a
    kinds = [(sp.kind, sp.block) for sp in d.points]
    assert kinds == [("pitchfork", "nonplanar"), ("pitchfork", "nonplanar")]
    lo, hi = d.points
    assert 0.85 < lo.nu_x < 0.86 and 1.02 < hi.nu_x < 1.04
    for sp in d.points:
        assert sp.interval[0] <= sp.nu_x <= sp.interval[1] and sp.interval[1] - sp.interval[0] < 1e-5
        assert abs(sp.multiplier - 1.0) < 1e-5
    assert lo.criticality == "supercritical"
    (iv,) = d.unstable_intervals
    assert iv == pytest.approx((lo.nu_x, hi.nu_x), abs=1e-9)
    # planar response: nonplanar-unstable exactly inside the interval, stable in-plane everywhere
    inside = (d.branch.nu_x > lo.nu_x) & (d.branch.nu_x < hi.nu_x)
    assert np.all(d.branch.stable_nonplanar == ~inside) and np.all(d.branch.stable_planar)
    assert np.all(d.branch.max_multiplier_nonplanar[inside] > 1)
    # one swirl branch joins the two pitchforks; it folds beyond the upper one: hysteresis there
    (sw,) = d.swirl_branches
    assert sw.end == "reconnected" and sw.end_nu == pytest.approx(hi.nu_x, abs=1e-9)
    assert sw.radii["q2"].max() > 0.2 and np.all(sw.radii["q2"] > 0) and np.all(sw.radii["q5"] > 0)
    folds = [p.nu_x for p in sw.points if p.kind == "fold"]
    assert max(folds) > hi.nu_x + 1e-3
    (hyst,) = d.hysteresis_intervals
    assert hyst == pytest.approx((hi.nu_x, max(folds)), abs=1e-9)
    assert "hysteresis" in hi.note
    if any(p.kind == "neimark_sacker" for p in sw.points):
        assert not sw.periodic and "quasi-periodic" in sw.note


def test_floquet_interval_and_hysteresis_agree_with_brute_force_sweeps(diagram_a):
    lo, hi = (sp.nu_x for sp in diagram_a.points)
    step = 0.005
    up = np.round(np.arange(0.840, 0.8751, step), 4)  # up-sweep through the lower boundary
    down = np.round(np.arange(1.050, 1.0149, -step), 4)  # down-sweep through the upper one
    (sw,) = diagram_a.swirl_branches
    fold = max(p.nu_x for p in sw.points if p.kind == "fold")
    hyst = np.round(np.arange(1.010, 1.0451, step), 4)  # up-sweep from inside, swirling past the upper one
    r2 = chained_sweeps(preset("A", E_ex=0.01), [up, down, hyst])
    swirling = r2 > 0.01
    first_up = up[np.argmax(swirling[0])]
    first_down = down[np.argmax(swirling[1])]
    assert not swirling[0, 0] and 0 < first_up - lo <= step
    assert not swirling[1, 0] and 0 < hi - first_down <= step
    last_hyst = hyst[swirling[2]].max()
    assert last_hyst > hi  # the swirl outlives the planar instability on the way up ...
    # ... until the swirl branch folds; next to the fold the swirl's basin vanishes, so the sweep may drop one
    # frequency early (here it jumps between 1.030 and 1.035, the fold is at 1.0353)
    assert fold - 2 * step <= last_hyst <= fold
    # the sweep's settled swirl is the continued periodic swirl
    k = int(np.argmin(np.abs(down - 1.02)))
    j = int(np.argmin(np.abs(sw.nu_x - 1.02) + 10 * (~sw.stable)))
    assert r2[1, k] == pytest.approx(np.interp(1.02, np.sort(sw.nu_x[j - 2:j + 3]),
                                               sw.radii["q2"][j - 2:j + 3][np.argsort(sw.nu_x[j - 2:j + 3])]),
                                     abs=2e-3)


def test_located_frequency_converges_with_steps_per_period():
    p = preset("A", E_ex=0.01)
    nus = [bifurcation_points(p, 0.85, 0.86, swirl=False, steps_per_period=N).points[0].nu_x for N in (64, 128, 256)]
    e1, e2 = abs(nus[0] - nus[1]), abs(nus[1] - nus[2])
    assert e2 < e1 / 8  # fourth order: ~16x per halving
    assert e2 < 1e-6 and e1 < 2e-5


def test_bifurcation_set_matches_the_single_amplitude_diagrams_and_finds_e_min():
    p = preset("A")
    E = (0.0035, 0.0065, 0.0095)
    seen = []
    s = bifurcation_set(p, BifurcationSetOptions(E[0], E[-1], 3, nu_from=0.84, nu_to=1.04),
                        progress=lambda *a: seen.append(a))
    assert seen[-1][0] == seen[-1][1] and all(a[0] <= a[1] for a in seen)
    assert s.intervals[0] == () and np.isnan(s.nu_lo[0])
    for k in (1, 2):
        d = bifurcation_points(p.replace(E_ex=float(s.E_ex[k])), 0.84, 1.04, swirl=False)
        assert len(s.intervals[k]) == 1
        np.testing.assert_allclose(s.intervals[k][0], d.unstable_intervals[0], atol=2e-6)
        assert s.nu_lo[k] == s.intervals[k][0][0] and s.nu_hi[k] == s.intervals[k][0][1]
    assert E[0] < s.E_min < E[1] and s.intervals[1][0][0] < s.nu_min < s.intervals[1][0][1]
    # E_min is where the instability begins: just above it the planar orbit at nu_min is unstable, just below
    # it the planar orbit is stable there and nearby
    above = periodic_orbit(p.replace(E_ex=s.E_min * 1.002, nu_x=s.nu_min))
    assert not above.stable_nonplanar
    for dnu in (-0.004, 0.0, 0.004):
        below = periodic_orbit(p.replace(E_ex=s.E_min * 0.998, nu_x=s.nu_min + dnu))
        assert below.stable_nonplanar


def test_cancel_and_bad_input():
    class Token:
        cancelled = False

    token = Token()

    def progress(done, total, message):
        token.cancelled = done > 5

    with pytest.raises(Cancelled):
        bifurcation_points(preset("A", E_ex=0.01), 0.8, 1.05, progress=progress, cancel=token)
    token.cancelled = True
    with pytest.raises(Cancelled):
        bifurcation_set(preset("A"), BifurcationSetOptions(0.005, 0.01, 3), cancel=token)
    with pytest.raises(ValueError, match="nu_to"):
        bifurcation_points(preset("A"), 1.0, 0.9)
    with pytest.raises(ValueError, match="E_ex"):
        bifurcation_points(preset("A", E_ex=0.0), 0.8, 0.9)
    with pytest.raises(ValueError, match="n = 1"):
        BifurcationSetOptions(0.005, 0.01, 1)


def test_cli_json(capsys, tmp_path):
    assert main(["periodic", "--preset", "A", "--nu-x", "0.9", "--E-ex", "0.005", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["amplitudes"]) == {"X", "q1", "q2", "q3", "q4", "q5", "eta"}
    assert len(out["multipliers_planar"]) == 8 and len(out["multipliers_nonplanar"]) == 4
    assert all(len(z) == 2 for z in out["multipliers_nonplanar"]) and out["stable_nonplanar"] is False
    assert main(["bifurcation", "--preset", "A", "--E-ex", "0.010", "--nu-from", "0.85", "--nu-to", "0.87",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (pt,) = out["points"]
    assert {"kind", "nu_x", "interval", "criticality"} <= set(pt) and pt["kind"] == "pitchfork"
    assert pt["criticality"] == "supercritical" and out["unstable_intervals"][0][0] == pytest.approx(pt["nu_x"])
    csv_path = tmp_path / "set.csv"
    assert main(["bifurcation-set", "--preset", "A", "--E-from", "0.006", "--E-to", "0.008", "--n", "2",
                 "--nu-from", "0.84", "--nu-to", "1.03", "--csv", str(csv_path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["E_ex"]) == 2 and len(out["nu_lo"]) == 2 and "E_min" in out
    assert csv_path.read_text().splitlines()[0] == "E_ex,nu_lo,nu_hi,n_intervals,intervals"


@pytest.mark.parametrize("argv, fragment", [
    (["bifurcation", "--nu-from", "1.0", "--nu-to", "0.9"], "nu_to"),
    (["bifurcation-set", "--E-from", "0.01", "--E-to", "0.005"], "E_to"),
    (["periodic", "--E-ex", "-1"], "E_ex"),
])
def test_cli_bad_input_exits_2_with_one_line(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_an_eight_mode_model_gives_its_set_and_the_new_coordinates_of_its_diagram():
    """MODE_SETS['8'] (q6, q7, q8 added): the bifurcation set runs and stays near the paper's five modes'; the
    diagram's branches carry amplitudes and radii of the new coordinates, and the track names the new sin mode."""
    eight = preset("A", modes=MODE_SETS["8"], zeta=(0.0348, 0.0348) + (0.035,) * 6)
    options = BifurcationSetOptions(0.006, 0.010, 2, nu_from=0.84, nu_to=0.92)
    s8, s5 = bifurcation_set(eight, options), bifurcation_set(preset("A"), options)
    assert [len(ivs) for ivs in s8.intervals] == [1, 1]
    np.testing.assert_allclose(s8.nu_lo, s5.nu_lo, atol=2e-3)
    d = bifurcation_points(eight.replace(E_ex=0.01), 0.84, 0.88)
    assert [sp.kind for sp in d.points] == ["pitchfork"]
    assert set(d.branch.amplitudes) == {"X", *(f"q{i}" for i in range(1, 9)), "eta"}
    assert np.all(d.branch.amplitudes["q6"] > 0) and np.all(d.branch.amplitudes["q8"] > 0)
    (sw,) = d.swirl_branches
    assert sw.track == ("q2", "q5", "q7") and set(sw.radii) == {"X", *(f"q{i}" for i in range(1, 9))}
    assert np.all(np.isfinite(sw.radii["q7"])) and sw.radii["q2"].max() > 0.1
    assert {"r2", "r5", "r7"} <= set(d.to_dict()["swirl_branches"][0])

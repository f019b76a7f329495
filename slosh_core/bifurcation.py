"""Bifurcations of the planar response: special points at one ``E_ex`` and the bifurcation set in ``(ν_x, E_ex)``.

:func:`bifurcation_points` continues the planar periodic response in ``ν_x`` (pseudo-arclength, through
folds), locates its special points — folds, and the points where the nonplanar block loses stability
(the paper's "synchronous Hopf bifurcation": q2 and q5 share one critical Floquet multiplier) — and
follows the swirling branch born at each symmetry-breaking pitchfork, whose mean polar radii ``r2``,
``r5`` are the paper's bifurcation track (Fig. 9).

:func:`bifurcation_set` gives the boundary of the region of unstable planar response in the
``(ν_x, E_ex)`` plane (paper Fig. 10) by root-finding on the critical nonplanar multiplier at each
``E_ex``, continuing the boundary points from one ``E_ex`` to the next, and the smallest ``E_ex`` with an
unstable planar response, ``E_min``, as ``min over ν_x`` of the ``E_ex`` at which ``|μ|max = 1``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from .arrays import read_only
from .continuation import (
    BranchPoint,
    Continuation,
    ContinuationOptions,
    SpecialPoint,
    branch_switch,
    classify,
    critical,
)
from .linear import linear_frequencies
from .params import SystemParams
from .periodic import (
    ConvergenceError,
    PeriodMap,
    ShootingOptions,
    critical_multipliers,
    find_orbit,
    linear_multipliers,
)
from .progress import check_cancel

Progress = Callable[[int, int, str], None]


@dataclass(frozen=True)
class PlanarBranch:
    """The planar periodic response along the continuation, in branch order (``ν_x`` may turn at folds).

    ``nu_x`` (k,); ``amplitudes``: max ``|·|`` over a period of ``'X'``, ``'q1'`` … ``'eta'`` (units of d),
    arrays (k,); ``stable_planar``/``stable_nonplanar``: every multiplier of that block inside the unit
    circle; ``stable``: both; ``max_multiplier_planar``/``max_multiplier_nonplanar``: largest ``|μ|`` per
    block.
    """

    E_ex: float
    nu_x: np.ndarray
    amplitudes: dict
    stable_planar: np.ndarray
    stable_nonplanar: np.ndarray
    stable: np.ndarray
    max_multiplier_planar: np.ndarray
    max_multiplier_nonplanar: np.ndarray


@dataclass(frozen=True)
class SwirlBranch:
    """A nonplanar (swirling) periodic branch, continued in ``ν_x`` from the pitchfork at ``origin``.

    ``nu_x``, ``r2``, ``r5`` (mean polar radius of ``(q, q̇/ν_x)`` over one period, units of d; paper
    Fig. 9), ``stable`` (all Floquet multipliers inside the unit circle), ``max_multiplier``,
    ``amplitudes`` (max ``|·|`` per coordinate and ``'eta'``), arrays in branch order. ``points``: its
    special points (folds: jumps; Neimark–Sacker: the swirl stops being periodic beyond). ``end``: why
    the continuation stopped — ``'reconnected'`` (back on the planar branch at ``end_nu``, another
    pitchfork), ``'range'`` (left the ``ν_x`` range), ``'corrector_failed'`` (no periodic swirl found
    beyond ``end_nu``), ``'max_steps'``. ``periodic``: False when a Neimark–Sacker or period-doubling point
    or a Newton failure was met — then ``note`` says where the attracting swirl is not periodic and
    sweep data should be used.
    """

    origin: float
    nu_x: np.ndarray
    r2: np.ndarray
    r5: np.ndarray
    stable: np.ndarray
    max_multiplier: np.ndarray
    amplitudes: dict
    points: list
    end: str
    end_nu: float
    periodic: bool
    note: str = ""

    def to_dict(self) -> dict:
        """Return a JSON-ready dict."""
        return {"origin": self.origin, "nu_x": self.nu_x, "r2": self.r2, "r5": self.r5, "stable": self.stable,
                "max_multiplier": self.max_multiplier, "end": self.end, "end_nu": self.end_nu,
                "periodic": self.periodic, "note": self.note, "points": [p.to_dict() for p in self.points]}


@dataclass(frozen=True)
class BifurcationDiagram:
    """Result of :func:`bifurcation_points` at one ``E_ex`` over ``[nu_from, nu_to]``.

    ``branch``: the planar response (:class:`PlanarBranch`); ``points``: special points of the planar
    branch (:class:`~slosh_core.continuation.SpecialPoint`, in branch order); ``unstable_intervals``:
    ``(nu_lo, nu_hi)`` intervals where the planar response is unstable to nonplanar perturbations (the
    region of nonplanar motion); ``swirl_branches``: :class:`SwirlBranch` es; ``hysteresis_intervals``:
    ``(nu_lo, nu_hi)`` next to a pitchfork where a stable swirl coexists with the stable planar response
    (between the pitchfork and a fold of the swirl: up and down sweeps jump at different ``ν_x``);
    ``notes``: caveats;
    ``evaluations``: compiled calls used (batched period maps, or runs of corrector iterations);
    ``lane_steps``: RK4 steps summed over all lanes (the work, independent of the machine).
    """

    params: SystemParams
    E_ex: float
    nu_from: float
    nu_to: float
    branch: PlanarBranch
    points: list
    unstable_intervals: list
    swirl_branches: list
    hysteresis_intervals: list
    steps_per_period: int
    evaluations: int
    lane_steps: int = 0
    notes: tuple = ()
    planar_points: list = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        """Return a JSON-ready dict (special points as dicts, intervals as lists)."""
        b = self.branch
        return {
            "E_ex": self.E_ex, "nu_from": self.nu_from, "nu_to": self.nu_to,
            "points": [p.to_dict() for p in self.points],
            "unstable_intervals": [list(iv) for iv in self.unstable_intervals],
            "branch": {"nu_x": b.nu_x, "amplitudes": b.amplitudes, "stable_planar": b.stable_planar,
                       "stable_nonplanar": b.stable_nonplanar, "max_multiplier_planar": b.max_multiplier_planar,
                       "max_multiplier_nonplanar": b.max_multiplier_nonplanar},
            "swirl_branches": [s.to_dict() for s in self.swirl_branches],
            "hysteresis_intervals": [list(iv) for iv in self.hysteresis_intervals],
            "steps_per_period": self.steps_per_period, "notes": list(self.notes),
        }


def _validate_range(nu_from, nu_to) -> tuple[float, float]:
    for name, v in (("nu_from", nu_from), ("nu_to", nu_to)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 20):
            raise ValueError(f"{name} = {v!r} is not allowed: it must be a finite number in (0, 20]")
    if not nu_to > nu_from:
        raise ValueError(f"nu_to = {nu_to!r} must be greater than nu_from = {nu_from!r}")
    return float(nu_from), float(nu_to)


def _options(steps_per_period, shooting, continuation):
    shooting = ShootingOptions() if shooting is None else shooting
    if steps_per_period is not None:
        shooting = shooting.replace(steps_per_period=int(steps_per_period))
    return shooting, ContinuationOptions() if continuation is None else continuation


def _report(progress, done, total, message):
    if progress is not None:
        progress(int(done), int(total), message)


def _amplitudes(pmap: PeriodMap, pts: list[BranchPoint]) -> dict:
    names = list(pmap.dof_names)
    amp = np.array([p.lin.amp_max for p in pts])
    out = {name: read_only(amp[:, i]) for i, name in enumerate(names)}
    out["eta"] = read_only(amp[:, len(names)])
    return out


def _crossings(cont: Continuation, pts: list[BranchPoint], test: str) -> list[int]:
    return [k for k in range(len(pts) - 1) if (pts[k].tests[test] > 0) != (pts[k + 1].tests[test] > 0)]


def _special(cont: Continuation, pts: list[BranchPoint], branch: str, skip=()) -> list[SpecialPoint]:
    """Locate and classify the special points between consecutive points of ``pts``."""
    out = []
    folds = set(_crossings(cont, pts, "fold"))
    tests = ["nonplanar", "planar"] if cont.planar else ["all"]
    for k in sorted(folds):
        if k in skip:
            continue
        best, interval, est = cont.locate(pts[k], pts[k + 1], "fold")
        mu = best.mu_planar if cont.planar else best.mu
        crit = complex(mu[int(np.argmin(np.abs(mu - 1.0)))])
        out.append(SpecialPoint("fold", est, interval, None, crit, branch, best.E_ex, k,
                                block="planar" if cont.planar else "all", point=best))
    for test in tests:
        for k in _crossings(cont, pts, test):
            if k in skip or (test != "nonplanar" and k in folds):
                continue
            best, interval, est = cont.locate(pts[k], pts[k + 1], test)
            mu = {"nonplanar": best.mu_nonplanar, "planar": best.mu_planar, "all": best.mu}[test]
            crit = critical(mu)
            kind = classify(crit, symmetric=test == "nonplanar")
            out.append(SpecialPoint(kind, est, interval, None, crit, branch, best.E_ex, k, block=test, point=best))
    out.sort(key=lambda sp: (sp.index, sp.nu_x))
    return out


def _unstable_intervals(pts: list[BranchPoint], points: list[SpecialPoint], nu_from, nu_to) -> list[tuple]:
    """Intervals (in branch order) where the nonplanar test is positive, as ``(min ν, max ν)`` of each section."""
    cross = sorted((sp for sp in points if sp.block == "nonplanar" and sp.branch == "planar"),
                   key=lambda sp: (sp.index, sp.nu_x))
    state = pts[0].tests["nonplanar"] > 0
    start_nu, start_k = (pts[0].nu_x, 0) if state else (None, None)
    out = []
    for sp in cross:
        if not state:
            start_nu, start_k, state = sp.nu_x, sp.index + 1, True
        else:
            nus = [start_nu, sp.nu_x] + [p.nu_x for p in pts[start_k:sp.index + 1]]
            out.append((float(min(nus)), float(max(nus))))
            state = False
    if state:
        nus = [start_nu] + [p.nu_x for p in pts[start_k:]]
        out.append((float(min(nus)), float(max(nus))))
    return out


def _fine_step(reference: float):
    """Return ``fine(point)``: true near a crossing (the nonplanar test within a quarter of its linear value
    ``reference`` < 0 from zero) or near a collision of a complex nonplanar pair on the real axis — there
    the step is refined so that narrow instability intervals are not stepped over."""

    def fine(pt: BranchPoint) -> bool:
        mu = critical(pt.mu_nonplanar)
        if abs(abs(mu) - 1.0) < 0.25 * abs(reference):
            return True
        return abs(mu) > 0.5 and abs(mu.imag) > 1e-9 and abs(np.angle(mu)) < 0.35

    return fine


def _linear_test(params: SystemParams, nu: float) -> float:
    """Return ``max |μ| - 1`` of the damped linear nonplanar block at ``ν_x = nu`` (negative)."""
    _, mu_n = linear_multipliers(params.replace(nu_x=nu))
    return float(abs(mu_n[0]) - 1.0) if mu_n.size else -1.0


def bifurcation_points(params: SystemParams, nu_from: float, nu_to: float, progress: Progress | None = None,
                       cancel=None, swirl: bool = True, steps_per_period: int | None = None,
                       shooting: ShootingOptions | None = None,
                       continuation: ContinuationOptions | None = None) -> BifurcationDiagram:
    """Return the :class:`BifurcationDiagram` of the planar response of ``params`` at its ``E_ex`` for
    ``ν_x`` in ``[nu_from, nu_to]`` (nondimensional frequencies, units of ``√(k/M)``).

    Special points are bracketed to ``continuation.locate_tol`` (default 1e-6) in ``ν_x``. With ``swirl``
    the swirling branch of every symmetry-breaking pitchfork is followed, which gives the pitchforks'
    criticality (supercritical: the swirl exists where the planar response is unstable). ``progress(done,
    total, message)`` is called as the work proceeds; ``cancel`` is a token whose ``cancelled`` attribute,
    when true, stops the work with :class:`~slosh_core.progress.Cancelled`.
    """
    nu_from, nu_to = _validate_range(nu_from, nu_to)
    if not params.E_ex > 0:
        raise ValueError(f"E_ex = {params.E_ex!r} is not allowed here: the forced response needs E_ex > 0")
    shooting, copts = _options(steps_per_period, shooting, continuation)
    pmap = PeriodMap(params, shooting)
    E = params.E_ex
    planar = Continuation(pmap, planar=True, par="nu", fixed=E, options=copts, cancel=cancel)
    total = 100
    _report(progress, 0, total, f"planar response at nu_x = {nu_from:.4g}")
    first = planar.start(None, nu_from)
    width = nu_to - nu_from

    def on_point(p):
        _report(progress, 60 * min(max((p - nu_from) / width, 0.0), 1.0), total, f"planar branch, nu_x = {p:.4f}")

    fine = _fine_step(_linear_test(params, 0.5 * (nu_from + nu_to)))
    pts = planar.run(first, nu_from, nu_to, progress=on_point, fine=fine)
    notes = []
    if planar.end_reason != "range":
        notes.append(f"the planar branch stopped at nu_x = {pts[-1].nu_x:.6g} ({planar.end_reason})")
    _report(progress, 60, total, "locating special points")
    points = _special(planar, pts, "planar")
    intervals = _unstable_intervals(pts, points, nu_from, nu_to)
    swirls: list[SwirlBranch] = []
    if swirl:
        points, swirls = _swirl_branches(planar, pts, points, nu_from, nu_to, progress, total, notes)
    else:
        notes.append("swirl branches not computed: pitchfork criticality not determined")
    points, hysteresis = _hysteresis(points, swirls, intervals)
    mu_p = np.array([abs(critical(p.mu_planar)) for p in pts])
    mu_n = np.array([abs(critical(p.mu_nonplanar)) for p in pts])
    branch = PlanarBranch(
        E_ex=E,
        nu_x=read_only([p.nu_x for p in pts]),
        amplitudes=_amplitudes(pmap, pts),
        stable_planar=read_only(mu_p < 1),
        stable_nonplanar=read_only(mu_n < 1),
        stable=read_only((mu_p < 1) & (mu_n < 1)),
        max_multiplier_planar=read_only(mu_p),
        max_multiplier_nonplanar=read_only(mu_n),
    )
    _report(progress, total, total, "done")
    return BifurcationDiagram(params, E, nu_from, nu_to, branch, points, intervals, swirls, hysteresis, pmap.steps,
                              planar.evaluations, pmap.lane_steps, tuple(notes), planar_points=pts)


def _side(planar_pts: list[BranchPoint], sp: SpecialPoint) -> float:
    """Return +1 if the planar response is unstable for ``ν_x > ν_b`` near the point, else -1."""
    a, b = planar_pts[sp.index], planar_pts[sp.index + 1]
    slope = (b.tests["nonplanar"] - a.tests["nonplanar"]) / (b.nu_x - a.nu_x)
    return 1.0 if slope > 0 else -1.0


def _swirl_branches(planar: Continuation, pts, points, nu_from, nu_to, progress, total, notes):
    """Follow the swirl from each pitchfork; return the points with criticality set, and the branches."""
    pmap = planar.pmap
    q = pmap.nonplanar
    eps = planar.options.switch_amplitude
    points = list(points)
    pitchforks = [i for i, sp in enumerate(points) if sp.kind == "pitchfork"]
    done: set[int] = set()
    swirls = []
    for n_done, i in enumerate(pitchforks):
        if i in done:
            continue
        sp = points[i]
        done.add(i)
        _report(progress, 70 + 30 * n_done / max(len(pitchforks), 1), total, f"swirl branch from nu_x = {sp.nu_x:.4f}")
        try:
            full, first, _ = branch_switch(planar, sp.point)
        except ConvergenceError:
            points[i] = _with(sp, note="branch switching failed: criticality not determined")
            continue
        side = _side(pts, sp)
        crit = "supercritical" if (first.nu_x - sp.nu_x) * side > 0 else "subcritical"
        points[i] = _with(sp, criticality=crit)

        def stop(branch_pts):
            y_now, y_prev = branch_pts[-1].y[q], branch_pts[-2].y[q]
            peak = max(np.linalg.norm(p.y[q]) for p in branch_pts)
            if peak > 3 * eps and (np.linalg.norm(y_now) < 0.7 * eps or y_now @ y_prev < 0):
                return "reconnected"
            return None

        spts = full.run(first, nu_from, nu_to, stop=stop)
        end = full.end_reason
        end_nu = spts[-1].nu_x
        if end == "reconnected":
            spts = spts[:-1] if spts[-1].y[q] @ spts[-2].y[q] < 0 else spts
            others = [j for j in pitchforks if j not in done]
            if others:
                j = min(others, key=lambda j: abs(points[j].nu_x - end_nu))
                if abs(points[j].nu_x - end_nu) < 0.02:
                    done.add(j)
                    spj = points[j]
                    crit_j = "supercritical" if (spts[-1].nu_x - spj.nu_x) * _side(pts, spj) > 0 else "subcritical"
                    points[j] = _with(spj, criticality=crit_j)
                    end_nu = spj.nu_x
        near = {k for k in range(len(spts) - 1)
                if min(np.linalg.norm(spts[k].y[q]), np.linalg.norm(spts[k + 1].y[q])) < 2 * eps}
        special = _special(full, spts, "swirl", skip=near)
        periodic = True
        note = ""
        lost = [s for s in special if s.kind in ("neimark_sacker", "period_doubling")]
        if lost:
            periodic = False
            where = ", ".join(f"{s.nu_x:.5f} ({s.kind.replace('_', '-')})" for s in lost)
            note = (f"the periodic swirl changes stability at nu_x = {where}; where it is unstable between such points "
                    "the attracting nonplanar motion is not this periodic orbit (quasi-periodic after a Neimark-Sacker "
                    "point, period-2 after a period doubling): use sweep data there")
        if end == "corrector_failed":
            periodic = False
            note = (note + "; " if note else "") + (
                f"no periodic swirl found beyond nu_x = {end_nu:.5f} (Newton failed): the swirl may not be periodic "
                "there; use sweep data")
        amps = _amplitudes(pmap, spts)
        i2 = pmap.dof_names.index("q2") if "q2" in pmap.dof_names else None
        i5 = pmap.dof_names.index("q5") if "q5" in pmap.dof_names else None
        rad = np.array([p.lin.radius for p in spts])
        nanv = np.full(len(spts), np.nan)
        swirls.append(SwirlBranch(
            origin=sp.nu_x,
            nu_x=read_only([p.nu_x for p in spts]),
            r2=read_only(rad[:, i2] if i2 is not None else nanv),
            r5=read_only(rad[:, i5] if i5 is not None else nanv),
            stable=read_only([p.tests["all"] < 0 for p in spts]),
            max_multiplier=read_only([abs(critical(p.mu)) for p in spts]),
            amplitudes=amps,
            points=special,
            end=end,
            end_nu=float(end_nu),
            periodic=periodic,
            note=note,
        ))
        planar.evaluations += full.evaluations
    return points, swirls


def _hysteresis(points, swirls, intervals):
    """Return the points with hysteresis notes, and the hysteresis intervals: for each pitchfork, the range
    from it to the farthest fold of its swirl branch that lies where the planar response is stable."""
    points = list(points)
    out = []

    def unstable(nu):
        return any(lo < nu < hi for lo, hi in intervals)

    for i, sp in enumerate(points):
        if sp.kind != "pitchfork":
            continue
        folds, outside = [], []
        for sw in swirls:
            if abs(sw.origin - sp.nu_x) < 1e-12 or (sw.end == "reconnected" and abs(sw.end_nu - sp.nu_x) < 1e-12):
                folds += [f.nu_x for f in sw.points if f.kind == "fold"]
        outside = [nu for nu in folds if not unstable(nu)]
        if not outside:
            continue
        far = max(outside, key=lambda nu: abs(nu - sp.nu_x))
        if abs(far - sp.nu_x) < 1e-9 or unstable(0.5 * (far + sp.nu_x)):
            continue
        lo, hi = sorted((sp.nu_x, far))
        out.append((float(lo), float(hi)))
        note = (f"hysteresis: a stable swirl coexists with the stable planar response on ({lo:.5f}, {hi:.5f}); "
                f"it ends at the swirl fold at nu_x = {far:.5f}")
        if sp.criticality == "supercritical":
            near = min(folds, key=lambda nu: abs(nu - sp.nu_x))
            note = (f"locally supercritical, but the swirl folds back at nu_x = {near:.5f} (|dnu| = "
                    f"{abs(near - sp.nu_x):.1e}): effectively subcritical; " + note)
        points[i] = _with(sp, note=(sp.note + "; " if sp.note else "") + note)
    return points, sorted(out)


def _with(sp: SpecialPoint, **changes) -> SpecialPoint:
    from dataclasses import replace

    return replace(sp, **changes)


# ---------------------------------------------------------------------------------------------- the bifurcation set
@dataclass(frozen=True)
class BifurcationSet:
    """Result of :func:`bifurcation_set`: the region of unstable planar response in ``(ν_x, E_ex)``.

    ``E_ex`` (n,) the excitation amplitudes (``F/(k d)``); ``intervals``: per ``E_ex`` a list of
    ``(nu_lo, nu_hi)`` where the planar response is unstable to nonplanar perturbations; ``nu_lo``,
    ``nu_hi`` (n,): the outermost boundary at each ``E_ex`` (NaN where the planar response is stable —
    the boundary curve of paper Fig. 10); ``E_min``: the smallest ``E_ex`` with an unstable planar
    response (where the interval shrinks to a point, at ``nu_min``; NaN if none up to ``E_to``);
    ``notes``: caveats; ``evaluations``: batched compiled calls (period maps, or whole Broyden solves of
    many lanes); ``lane_steps``: RK4 steps summed over all lanes.
    """

    params: SystemParams
    E_ex: np.ndarray
    intervals: tuple
    nu_lo: np.ndarray
    nu_hi: np.ndarray
    E_min: float
    nu_min: float
    nu_from: float
    nu_to: float
    steps_per_period: int
    evaluations: int
    lane_steps: int = 0
    notes: tuple = ()

    def to_dict(self) -> dict:
        """Return a JSON-ready dict (NaN boundaries as None)."""

        def clean(a):
            return [None if not math.isfinite(v) else float(v) for v in a]

        return {"E_ex": clean(self.E_ex), "nu_lo": clean(self.nu_lo), "nu_hi": clean(self.nu_hi),
                "intervals": [[list(iv) for iv in ivs] for ivs in self.intervals],
                "E_min": None if not math.isfinite(self.E_min) else self.E_min,
                "nu_min": None if not math.isfinite(self.nu_min) else self.nu_min,
                "nu_from": self.nu_from, "nu_to": self.nu_to, "steps_per_period": self.steps_per_period,
                "notes": list(self.notes)}



_COARSE = 2
"""The grid scan runs the period map with 1/_COARSE of the steps per period (4 changes which cells fold)."""
_SLOW = 5
"""A grid orbit whose Broyden solve took more maps than this gets a fresh Jacobian for the next cell."""
_SCAN_TOL = 1e-7
"""Residual tolerance of the set's grid and refinement orbits (they only give signs and seeds)."""


class _PlanarBatch:
    """Planar periodic orbits and the nonplanar test ``g = max|μ_np| - 1`` for many ``(ν_x, E_ex)`` at once.

    Every operation is one batched period-map call over all its lanes (scaled state of
    :class:`~slosh_core.periodic.PeriodMap`), with the per-lane algebra vectorized.
    """

    def __init__(self, pmap: PeriodMap, cancel):
        self.pmap = pmap
        self.cancel = cancel
        self.evaluations = 0
        self.free = pmap.planar

    def jacobians(self, Y, nus, Es):
        """Return ``(r, J, ok)``: residuals and ``∂G/∂y`` over the planar coordinates, (K, m), (K, m, m)."""
        check_cancel(self.cancel)
        self.evaluations += 1
        f = self.free
        lins = self.pmap.linearize(list(zip(Y, nus, Es)), cols=f)
        J = np.array([lin.jac[f] - np.eye(f.size) for lin in lins])
        r = np.array([(lin.yT - y)[f] for lin, y in zip(lins, Y)])
        return r, J, np.array([lin.ok for lin in lins])

    def solve(self, Y, nus, Es, A, max_iter: int = 20, tol: float | None = None, newton: bool = True):
        """Return ``(Y, A, ok)``: planar orbits from guesses ``Y`` (K, 2n) by Broyden from Jacobians ``A``
        (K, m, m; None: computed), then (``newton``) Newton with fresh Jacobians for the lanes that did not
        converge; ``tol`` defaults to the shooting tolerance. The Broyden iterations of all lanes are one
        compiled call (:meth:`~slosh_core.periodic.PeriodMap.broyden`)."""
        check_cancel(self.cancel)
        pm = self.pmap
        f = self.free
        tol = pm.options.tol if tol is None else tol
        Y = np.array(Y, dtype=float)
        Y[:, pm.nonplanar] = 0.0
        Y_guess = Y.copy()
        nus, Es = np.asarray(nus, float), np.asarray(Es, float)
        K = Y.shape[0]
        A = self.jacobians(Y, nus, Es)[1] if A is None else np.array(A, dtype=float)
        self.evaluations += 1
        Y, A, state, maps = pm.broyden(Y, pm.rows(nus, Es), A, f, tol, max_iter)
        ok = state == 1
        dead = state == 2
        self.iterations = maps - 1
        redo = np.flatnonzero(~ok)
        if redo.size and newton:
            # Newton with fresh Jacobians; a lane whose residual does not halve per iteration gives up
            Y[redo[dead[redo]]] = Y_guess[redo[dead[redo]]]
            dead[:] = False
            last = np.full(K, np.inf)
            for _ in range(6):
                act = redo[~ok[redo] & ~dead[redo]]
                if act.size == 0:
                    break
                r, J, good = self.jacobians(Y[act], nus[act], Es[act])
                err = np.max(np.abs(r), axis=1)
                fine = good & np.isfinite(err) & (err <= 1.0) & (err < 0.5 * last[act])
                last[act] = err
                dead[act[~fine]] = True
                A[act[fine]] = J[fine]
                ok[act[fine & (err < tol)]] = True
                step = fine & (err >= tol)
                idx = act[step]
                if idx.size:
                    Y[idx[:, None], f[None, :]] -= np.linalg.solve(J[step], r[step][..., None])[..., 0]
        return Y, A, ok

    def tests_and_jacobians(self, Y, nus, Es, refresh=None):
        """Return ``(g, mu, J)`` at planar orbits ``Y``: the nonplanar test as in :meth:`tests` and, where
        ``refresh`` (default everywhere), one-sided difference Jacobians over the planar coordinates
        (accurate to O(h), a start for quasi-Newton; None elsewhere), in one call of 4 (+ 9) lanes per orbit."""
        Y = np.asarray(Y, dtype=float)
        nus, Es = np.asarray(nus, float), np.asarray(Es, float)
        K = Y.shape[0]
        refresh = np.ones(K, dtype=bool) if refresh is None else np.asarray(refresh, dtype=bool)
        f, h = self.free, self.pmap.options.fd_step
        R = np.flatnonzero(refresh)
        # the refreshed orbits' lanes: the base, then +h along each planar coordinate
        jac_lanes = np.repeat(Y[R], 1 + f.size, axis=0).reshape(R.size, 1 + f.size, Y.shape[1])
        jac_lanes[:, 1 + np.arange(f.size), f] += h
        extra = (jac_lanes.reshape(-1, Y.shape[1]), np.repeat(nus[R], 1 + f.size), np.repeat(Es[R], 1 + f.size))
        g, mus, out = self._nonplanar_test(Y, nus, Es, extra)
        out = out.reshape(R.size, 1 + f.size, Y.shape[1])
        J = ((out[:, 1:][:, :, f] - out[:, :1, f]) / h).transpose(0, 2, 1) - np.eye(f.size)
        Js = [None] * K
        for i, Ji in zip(R, J):
            Js[i] = Ji
        return g, mus, Js

    def tests(self, Y, nus, Es):
        """Return ``(g, mu)``: the nonplanar test and critical multiplier at planar orbits ``Y``.

        The nonplanar block of the monodromy from one-sided differences: at a planar orbit the nonplanar
        part of the map is odd in a nonplanar perturbation, so ``y_q(2π; y + h e_j) / h`` is second-order
        accurate like a central difference (4 lanes per orbit instead of 8).
        """
        g, mus, _ = self._nonplanar_test(np.asarray(Y, dtype=float), np.asarray(nus, float), np.asarray(Es, float))
        return g, mus

    def _nonplanar_test(self, Y, nus, Es, extra=None):
        """Return ``(g, mu, y_extra)``: the test at orbits ``Y`` (see :meth:`tests`), run in one batched call
        with the ``extra`` lanes ``(y, ν, E)`` if given, whose final states are ``y_extra``."""
        check_cancel(self.cancel)
        self.evaluations += 1
        q = self.pmap.nonplanar
        h = self.pmap.options.fd_step
        K, nq = Y.shape[0], q.size
        lanes = np.repeat(Y, nq, axis=0)
        lanes[np.arange(K * nq), np.tile(q, K)] += h
        lane_nu, lane_E = np.repeat(nus, nq), np.repeat(Es, nq)
        if extra is not None:
            lanes = np.vstack([lanes, extra[0]])
            lane_nu, lane_E = np.concatenate([lane_nu, extra[1]]), np.concatenate([lane_E, extra[2]])
        res = self.pmap.run(lanes, lane_nu, lane_E)
        blocks = (res.y[:K * nq, q] / h).reshape(K, nq, nq).transpose(0, 2, 1)
        mus = critical_multipliers(np.linalg.eigvals(blocks))
        return np.abs(mus) - 1.0, mus, res.y[K * nq:]


def bifurcation_set(params: SystemParams, E_from: float, E_to: float, n: int, progress: Progress | None = None,
                    cancel=None, nu_from: float | None = None, nu_to: float | None = None, grid_step: float = 0.01,
                    steps_per_period: int | None = None, shooting: ShootingOptions | None = None,
                    continuation: ContinuationOptions | None = None, locate_tol: float = 1e-6) -> BifurcationSet:
    """Return the :class:`BifurcationSet` of ``params`` for ``n`` values of ``E_ex`` from ``E_from`` to ``E_to``.

    The frequency range defaults to ``[ν_a - 0.05, ν_b + 0.05]`` around the coupled linear frequencies.
    Method (root-finding on the critical multiplier at each ``E_ex``): the planar orbits of all ``E_ex``
    values are continued together along a ``ν_x`` grid of spacing ``grid_step`` (natural continuation
    with the predictor ``y(E_k, ν_j-1) + y(E_k-1, ν_j) - y(E_k-1, ν_j-1)``, in wavefronts, one batched call
    per quasi-Newton iteration); where that fails or ``det`` of the planar Jacobian changes sign (a fold
    of the planar response) the cell is bridged by pseudo-arclength continuation. The nonplanar
    test ``g = max|μ_np| - 1`` is evaluated at every node, cells near a multiplier collision or crossing
    are refined, and every sign change is located to ``locate_tol`` in ``ν_x`` (Illinois; all crossings
    in lockstep). ``E_min = min over ν_x of E*(ν_x)``, ``E*`` the root of ``g`` in ``E_ex`` at fixed
    ``ν_x`` (bounded Brent over the lowest interval found). The grid is scanned with half the steps per
    period (signs and seeds only); every reported number comes from the full map. A pair of planar folds
    narrower than the cell that the grid continuation steps over is not resolved (its width bounds the
    error of a boundary there; :func:`bifurcation_points` resolves it). ``progress(done, total, message)``;
    ``cancel.cancelled`` stops with :class:`~slosh_core.progress.Cancelled`.
    """
    for name, v in (("E_from", E_from), ("E_to", E_to)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 < v <= 1):
            raise ValueError(f"{name} = {v!r} is not allowed: it must be a finite number in (0, 1]")
    if not E_to > E_from:
        raise ValueError(f"E_to = {E_to!r} must be greater than E_from = {E_from!r}")
    if not (isinstance(n, int) and 2 <= n <= 1000):
        raise ValueError(f"n = {n!r} is not allowed: use an integer in [2, 1000]")
    if not (isinstance(grid_step, (int, float)) and 1e-4 <= grid_step <= 0.1):
        raise ValueError(f"grid_step = {grid_step!r} is not allowed: use a number in [1e-4, 0.1]")
    if nu_from is None or nu_to is None:
        lin = linear_frequencies(params)
        nu_from = lin.nu_a - 0.05 if nu_from is None else nu_from
        nu_to = lin.nu_b + 0.05 if nu_to is None else nu_to
    nu_from, nu_to = _validate_range(nu_from, nu_to)
    shooting, copts = _options(steps_per_period, shooting, continuation)
    pmap = PeriodMap(params, shooting)
    batch = _PlanarBatch(pmap, cancel)
    # the scan (signs of g on the grid, seeds) uses half the steps per period; every root is then located
    # with the full map
    coarse_map = PeriodMap(params, shooting.replace(steps_per_period=max(16, shooting.steps_per_period // _COARSE)))
    scan = _PlanarBatch(coarse_map, cancel)
    E_values = np.linspace(E_from, E_to, n)
    grid = np.linspace(nu_from, nu_to, int(math.ceil((nu_to - nu_from) / grid_step - 1e-9)) + 1)
    m = grid.size
    total = m + 3
    notes: list[str] = []
    reference = _linear_test(params, 0.5 * (nu_from + nu_to))
    fine = _fine_step(reference)
    free = pmap.planar
    nodes: list[dict] = [{} for _ in range(n)]
    bridges: list[dict] = [{} for _ in range(n)]
    fine_keys: list[set] = [set() for _ in range(n)]
    conts = []
    # ---- planar orbits on the (E_ex, ν_x) grid, solved in wavefronts j + k = const (one batched call per
    # quasi-Newton iteration per wave). Node (k, j) continues (k, j-1) in ν_x with the parallelogram
    # predictor y(k, j-1) + y(k-1, j) - y(k-1, j-1), whose error is O(ΔE Δν).
    _report(progress, 0, total, f"planar orbits at nu_x = {nu_from:.4g}")
    Y0 = np.array([pmap.linear_guess(nu_from, E) for E in E_values])
    Y, A, ok = scan.solve(Y0, np.full(n, nu_from), E_values, None, tol=_SCAN_TOL)
    for k in np.flatnonzero(~ok):
        try:
            Y[k] = find_orbit(coarse_map, nu_from, float(E_values[k]))[0]
            A[k] = scan.jacobians(Y[k:k + 1], [nu_from], [E_values[k]])[1][0]
            ok[k] = True
        except ConvergenceError:
            notes.append(f"E_ex = {E_values[k]:.5g}: no planar orbit found at nu_x = {nu_from:.4g}")
    state = {}  # (k, j) -> (y, A)
    for k in np.flatnonzero(ok):
        state[(k, 0)] = (Y[k], A[k])
        nodes[k][0] = [grid[0], Y[k], A[k], math.nan, complex(math.nan)]
    kk = np.flatnonzero(ok)
    if kk.size:
        g0, m0, _ = scan.tests_and_jacobians(Y[kk], np.full(kk.size, nu_from), E_values[kk])
        for k, gi, mi in zip(kk, g0, m0):
            nodes[k][0][3], nodes[k][0][4] = float(gi), complex(mi)
    dead = set(int(k) for k in np.flatnonzero(~ok))
    for w in range(1, m + n - 1):
        _report(progress, min(w * m // (m + n - 1), m - 1), total, f"planar orbits, wave {w} of {m + n - 2}")
        wave = [(k, w - k) for k in range(n) if 0 < w - k < m and k not in dead and (k, w - k - 1) in state]
        if not wave:
            continue
        guess, jac = [], []
        for k, j in wave:
            y_prev, a_prev = state[(k, j - 1)]
            if (k - 1, j) in state and (k - 1, j - 1) in state:
                guess.append(y_prev + state[(k - 1, j)][0] - state[(k - 1, j - 1)][0])
            elif (k, j - 2) in state:
                guess.append(2 * y_prev - state[(k, j - 2)][0])
            else:
                guess.append(y_prev)
            jac.append(a_prev)
        ks = np.array([k for k, _ in wave])
        nus_w = np.array([grid[j] for _, j in wave])
        Yw, Aw, okw = scan.solve(np.array(guess), nus_w, E_values[ks], np.array(jac), tol=_SCAN_TOL, newton=False)
        slow = scan.iterations > _SLOW
        bad = np.flatnonzero(~okw)
        if bad.size:
            # steep cells: four quarter steps in ν_x (quasi-Newton only) before falling back to arclength
            Yh = np.array([state[(wave[i][0], wave[i][1] - 1)][0] for i in bad])
            Ah = np.array([state[(wave[i][0], wave[i][1] - 1)][1] for i in bad])
            incr = 0.25 * (np.array(guess)[bad] - Yh)
            good_h = np.ones(bad.size, dtype=bool)
            for frac in (0.25, 0.5, 0.75, 1.0):
                nus_h = np.array([grid[wave[i][1] - 1] + frac * (grid[wave[i][1]] - grid[wave[i][1] - 1]) for i in bad])
                Yh, Ah, okh = scan.solve(Yh + incr, nus_h, E_values[ks[bad]], Ah, tol=_SCAN_TOL, newton=False)
                good_h &= okh
            Yw[bad[good_h]], Aw[bad[good_h]], okw[bad[good_h]] = Yh[good_h], Ah[good_h], True
        good_w = np.flatnonzero(okw)
        if good_w.size:
            # fresh Jacobians where the quasi-Newton iteration was slow (its matrix has drifted)
            slow[bad] = True
            gw, mw, Jw = scan.tests_and_jacobians(Yw[good_w], nus_w[good_w], E_values[ks[good_w]], refresh=slow[good_w])
            for i, gi, mi, Ji in zip(good_w, gw, mw, Jw):
                if Ji is not None:
                    Aw[i] = Ji
                k, j = wave[i]
                nodes[k][j] = [grid[j], Yw[i], Aw[i], float(gi), complex(mi)]
        for (k, j), y, a, good in zip(wave, Yw, Aw, okw):
            if good:
                state[(k, j)] = (y, a)
                continue
            bridged = _bridge(pmap, copts, cancel, state[(k, j - 1)][0], grid[j - 1], grid[j], float(E_values[k]),
                              nu_from, fine)
            if bridged is None:
                dead.add(k)
                notes.append(f"E_ex = {E_values[k]:.5g}: the planar branch was lost near nu_x = {grid[j]:.4f}; "
                             "the set is not resolved beyond it")
                continue
            cont, bpts, special = bridged
            conts.append(cont)
            bridges[k][j - 1] = (bpts, special)
            fine_keys[k].update((j - 1, j))
            nodes[k][j - 1] = _node(bpts[0], free)
            nodes[k][j] = _node(bpts[-1], free)
            state[(k, j)] = (nodes[k][j][1], nodes[k][j][2])
            for sp in special:
                if sp.kind == "fold":
                    notes.append(f"E_ex = {E_values[k]:.5g}: fold of the planar response at nu_x = {sp.nu_x:.5f}")
    # folds between grid nodes: an odd number flips the sign of det J (planar block) — bridge those cells by
    # arclength (a pair of folds narrower than the cell that the quasi-Newton steps jumped is not seen)
    for k in range(n):
        keys = sorted(nodes[k])
        for a, b in zip(keys, keys[1:]):
            if a in bridges[k] or b != a + 1:
                continue
            if np.sign(np.linalg.det(nodes[k][a][2])) != np.sign(np.linalg.det(nodes[k][b][2])):
                bridged = _bridge(pmap, copts, cancel, nodes[k][a][1], grid[a], grid[b], float(E_values[k]), nu_from,
                                  fine)
                if bridged is not None:
                    conts.append(bridged[0])
                    bridges[k][a] = bridged[1:]
                    fine_keys[k].update((a, b))
                    nodes[k][a], nodes[k][b] = _node(bridged[1][0], free), _node(bridged[1][-1], free)
                    notes += [f"E_ex = {E_values[k]:.5g}: fold of the planar response at nu_x = {sp.nu_x:.5f}"
                              for sp in bridged[2] if sp.kind == "fold"]
    kj = [(k, j) for k in range(n) for j in nodes[k] if math.isnan(nodes[k][j][3])]
    if kj:
        gv, mv = scan.tests(np.array([nodes[k][j][1] for k, j in kj]), np.array([grid[j] for _, j in kj]),
                             E_values[[k for k, _ in kj]])
        for (k, j), gi, mi in zip(kj, gv, mv):
            nodes[k][j][3], nodes[k][j][4] = float(gi), complex(mi)
    nodes = [{key: tuple(v) for key, v in nk.items()} for nk in nodes]
    # ---- refine cells near a collision of a nonplanar pair or a crossing, by their midpoints (twice)
    _report(progress, m, total, "refining cells")
    for _ in range(2):
        req = []
        for k in range(n):
            keys = sorted(nodes[k])
            for a, b in zip(keys, keys[1:]):
                na, nb = nodes[k][a], nodes[k][b]
                if a in bridges[k] or (na[3] > 0) != (nb[3] > 0):
                    continue
                if _suspicious(na[4], reference) or _suspicious(nb[4], reference):
                    req.append((k, a, b))
        if not req:
            break
        nus_r = np.array([0.5 * (nodes[k][a][0] + nodes[k][b][0]) for k, a, b in req])
        Yg = np.array([0.5 * (nodes[k][a][1] + nodes[k][b][1]) for k, a, b in req])
        Ag = np.array([nodes[k][a][2] for k, a, b in req])
        ks = [k for k, _, _ in req]
        Yr, Ar, okr = scan.solve(Yg, nus_r, E_values[ks], Ag, tol=_SCAN_TOL)
        good = np.flatnonzero(okr)
        if good.size:
            gr, mr = scan.tests(Yr[good], nus_r[good], E_values[[ks[i] for i in good]])
            for i, gi, mi in zip(good, gr, mr):
                k, a, b = req[i]
                nodes[k][0.5 * (a + b)] = (nus_r[i], Yr[i], Ar[i], float(gi), complex(mi))
    # ---- locate every sign change between nodes (Illinois in ν_x, all crossings in lockstep)
    _report(progress, m + 1, total, "locating the boundaries")
    # nodes next to a sign change with |g| small are recomputed with the full map first, so that every bracket
    # is one of the full map (the coarse and full maps agree to ~1e-5 in g)
    redo = []
    for k in range(n):
        keys = sorted(nodes[k])
        for i, a in enumerate(keys):
            near = [keys[i + d] for d in (-1, 1) if 0 <= i + d < len(keys)]
            if a not in fine_keys[k] and abs(nodes[k][a][3]) < 1e-3 and any(
                    (nodes[k][a][3] > 0) != (nodes[k][b][3] > 0) for b in near):
                redo.append((k, a))
    if redo:
        ks = [k for k, _ in redo]
        nus_f = np.array([nodes[k][a][0] for k, a in redo])
        Yf, Af, okf = batch.solve(np.array([nodes[k][a][1] for k, a in redo]), nus_f, E_values[ks],
                                  np.array([nodes[k][a][2] for k, a in redo]))
        good = np.flatnonzero(okf)
        gf, mf = batch.tests(Yf[good], nus_f[good], E_values[[ks[i] for i in good]]) if good.size else ([], [])
        for i, gi, mi in zip(good, gf, mf):
            k, a = redo[i]
            nodes[k][a] = (nus_f[i], Yf[i], Af[i], float(gi), complex(mi))
    brackets = []
    for k in range(n):
        keys = sorted(nodes[k])
        for a, b in zip(keys, keys[1:]):
            if a not in bridges[k] and (nodes[k][a][3] > 0) != (nodes[k][b][3] > 0):
                brackets.append([k, nodes[k][a], nodes[k][b], 0, a])
    located = _illinois(batch, [br[:4] for br in brackets], E_values, locate_tol)
    roots = {(br[0], br[4]): nu for br, (_, nu) in zip(brackets, located)}
    intervals = [_walk(nodes[k], bridges[k], {a: nu for (kk, a), nu in roots.items() if kk == k}) for k in range(n)]
    # ---- E_min: minimum over ν_x of E*(ν_x) over the lowest interval found
    _report(progress, m + 2, total, "locating E_min")
    E_min, nu_min = math.nan, math.nan
    found = [k for k in range(n) if intervals[k]]
    if found:
        k0 = found[0]
        tips = []
        for lo, hi in intervals[k0]:
            if lo <= nu_from or hi >= nu_to:
                continue
            tip = _tip(batch, nodes[k0], lo, hi, float(E_values[k0]), float(E_values[k0 - 1]) if k0 else None,
                       locate_tol)
            if tip is not None:
                tips.append(tip)
            else:
                notes.append(f"E_min search failed in ({lo:.4f}, {hi:.4f})")
        if tips:
            E_min, nu_min = min(tips)
            for k in range(k0):
                if E_values[k] > E_min:
                    intervals[k] = _around(batch, nodes[k0], nu_min, float(E_values[k]), locate_tol)
        if k0 == 0:
            notes.append(f"the planar response is already unstable at E_from = {E_from:g}: E_min is below the range")
    else:
        notes.append(f"the planar response is stable up to E_ex = {E_to:g} in [{nu_from:.4g}, {nu_to:.4g}]: "
                     "E_min is above the range")
    nu_lo = np.array([min(iv[0] for iv in ivs) if ivs else np.nan for ivs in intervals])
    nu_hi = np.array([max(iv[1] for iv in ivs) if ivs else np.nan for ivs in intervals])
    _report(progress, total, total, "done")
    evaluations = batch.evaluations + scan.evaluations + sum(c.evaluations for c in conts)
    return BifurcationSet(params, read_only(E_values), tuple(tuple(ivs) for ivs in intervals), read_only(nu_lo),
                          read_only(nu_hi), float(E_min), float(nu_min), nu_from, nu_to, pmap.steps, evaluations,
                          pmap.lane_steps + coarse_map.lane_steps, tuple(notes))


def _node(pt: BranchPoint, free: np.ndarray) -> list:
    """Return the node ``[ν, y, J, g, μ]`` of a continuation point (``J`` over the planar coordinates)."""
    J = pt.lin.jac[np.ix_(free, free)] - np.eye(free.size)
    return [pt.nu_x, pt.y, J, pt.tests["nonplanar"], critical(pt.mu_nonplanar)]


def _bridge(pmap, copts, cancel, y, nu_a, nu_b, E, nu_min, fine):
    """Continue the planar branch by arclength from the orbit ``y`` at ``nu_a`` until it reaches ``nu_b``
    (through folds); return ``(continuation, points, special points)`` or None."""
    cont = Continuation(pmap, planar=True, par="nu", fixed=E, options=copts, cancel=cancel)
    try:
        first = cont.start(y, nu_a)
        pts = cont.run(first, nu_min, nu_b, fine=fine)
    except ConvergenceError:
        return None
    if cont.end_reason != "range" or abs(pts[-1].nu_x - nu_b) > 1e-9:
        return None
    return cont, pts, _special(cont, pts, "planar")


def _walk(nodes_k: dict, bridges_k: dict, roots_k: dict) -> list:
    """Return the unstable intervals of one ``E_ex`` from its nodes (in ``ν_x`` order), the located roots
    between them and the arclength bridges (branch order; an interval is the ``ν_x`` extent of a section)."""
    keys = sorted(nodes_k)
    if not keys:
        return []
    seq = []  # ('pt', ν) samples and ('x', ν) crossings, in branch order
    for i, a in enumerate(keys):
        seq.append(("pt", nodes_k[a][0]))
        if i + 1 == len(keys):
            break
        if a in bridges_k:
            bpts, special = bridges_k[a]
            cross = [sp for sp in special if sp.block == "nonplanar"]
            for idx, bp in enumerate(bpts):
                if 0 < idx < len(bpts) - 1:
                    seq.append(("pt", bp.nu_x))
                seq += [("x", sp.nu_x) for sp in sorted(cross, key=lambda sp: sp.nu_x * (1 if bp.tangent[-1] > 0 else -1))
                        if sp.index == idx]
        elif a in roots_k:
            seq.append(("x", roots_k[a]))
    out = []
    inside = nodes_k[keys[0]][3] > 0
    section = [seq[0][1]] if inside else []
    for kind, nu in seq:
        if kind == "x":
            if inside:
                section.append(nu)
                out.append((float(min(section)), float(max(section))))
                section = []
            else:
                section = [nu]
            inside = not inside
        elif inside:
            section.append(nu)
    if inside and section:
        out.append((float(min(section)), float(max(section))))
    return out


def _suspicious(mu: complex, reference: float) -> bool:
    if not np.isfinite(mu):
        return False
    if abs(abs(mu) - 1.0) < 0.25 * abs(reference):
        return True
    return abs(mu) > 0.5 and abs(mu.imag) > 1e-9 and abs(np.angle(mu)) < 0.35


def _illinois(batch: _PlanarBatch, brackets, E_values, tol) -> list[tuple[int, float]]:
    """Locate the zero of ``g`` in every bracket ``[k, node_a, node_b, side]`` (nodes ``(ν, y, J, g, μ)``,
    ``side`` 0); return ``(k, ν)`` per bracket, in the order given. All brackets advance in lockstep."""
    out: list = [None] * len(brackets)
    active = [[i, *br] for i, br in enumerate(brackets)]
    for _ in range(40):
        if not active:
            break
        trial = []
        for _, _, a, b, _ in active:
            nu = (a[0] * b[3] - b[0] * a[3]) / (b[3] - a[3])
            if not (min(a[0], b[0]) < nu < max(a[0], b[0])):
                nu = 0.5 * (a[0] + b[0])
            w = (nu - a[0]) / (b[0] - a[0])
            trial.append((nu, (1 - w) * a[1] + w * b[1], a[2] if w < 0.5 else b[2]))
        ks = [br[1] for br in active]
        nus = np.array([t[0] for t in trial])
        Yt, At, okt = batch.solve(np.array([t[1] for t in trial]), nus, E_values[ks], np.array([t[2] for t in trial]))
        gt = np.full(len(active), np.nan)
        mt = np.full(len(active), np.nan, dtype=complex)
        good = np.flatnonzero(okt)
        if good.size:
            gt[good], mt[good] = batch.tests(Yt[good], nus[good], E_values[[ks[i] for i in good]])
        keep = []
        for i, (pos, k, a, b, side) in enumerate(active):
            if not okt[i]:
                out[pos] = (k, 0.5 * (a[0] + b[0]))
                continue
            node = (nus[i], Yt[i], At[i], gt[i], mt[i])
            if (gt[i] > 0) == (a[3] > 0):
                a = node
                if side == -1:
                    b = (*b[:3], 0.5 * b[3], b[4])
                side = -1
            else:
                b = node
                if side == 1:
                    a = (*a[:3], 0.5 * a[3], a[4])
                side = 1
            slope = (b[3] - a[3]) / (b[0] - a[0])
            if abs(b[0] - a[0]) < tol or gt[i] == 0.0 or abs(gt[i] / slope) < 0.1 * tol:
                out[pos] = (k, float(nus[i]))
            else:
                keep.append([pos, k, a, b, side])
        active = keep
    for pos, k, a, b, _ in active:
        out[pos] = (k, 0.5 * (a[0] + b[0]))
    return out


def _nearest(nodes_k: dict, nu: float):
    key = min(nodes_k, key=lambda j: abs(nodes_k[j][0] - nu))
    return nodes_k[key]


def _g_at(batch: _PlanarBatch, node, nu: float, E: float):
    """Return ``(g, node)`` of the planar orbit at ``(nu, E)`` seeded from ``node`` (ν, y, J, g, μ)."""
    Y, A, ok = batch.solve(node[1][None, :], [nu], [E], node[2][None])
    if not ok[0]:
        raise ConvergenceError(f"no planar orbit at nu_x = {nu:.6g}, E_ex = {E:.6g}")
    gv, mv = batch.tests(Y, [nu], [E])
    return float(gv[0]), (nu, Y[0], A[0], float(gv[0]), complex(mv[0]))


def _tip(batch: _PlanarBatch, nodes_k: dict, lo: float, hi: float, E_hi: float, E_below: float | None, tol: float):
    """Return ``(E_min, ν)``: the minimum over ``ν`` in ``(lo, hi)`` of the ``E`` at which ``g(ν, E) = 0``."""
    E_lo = E_below if E_below is not None else 0.5 * E_hi
    cache = {}

    def e_star(nu):
        seed = cache.get("node") or _nearest(nodes_k, nu)
        ga, na = _g_at(batch, seed, nu, E_hi)
        Ea, Eb = E_hi, 0.5 * (E_hi + E_lo)
        gb, nb = _g_at(batch, na, nu, Eb)
        for _ in range(30):
            if gb == ga or abs(Eb - Ea) < 1e-9 * E_hi:
                break
            Ec = Eb - gb * (Eb - Ea) / (gb - ga)
            Ec = min(max(Ec, 0.25 * Eb), 2.0 * E_hi)
            Ea, ga, na = Eb, gb, nb
            gb, nb = _g_at(batch, na, nu, Ec)
            Eb = Ec
        cache["node"] = na
        return Eb

    try:
        # E*(ν) is quadratic at its minimum: ν to 1e-4 gives E_min to ~1e-8 relative
        res = minimize_scalar(e_star, bounds=(lo, hi), method="bounded", options={"xatol": max(tol, 1e-4)})
    except ConvergenceError:
        return None
    return float(res.fun), float(res.x)


def _around(batch: _PlanarBatch, nodes_k: dict, nu_c: float, E: float, tol: float) -> list:
    """Return the unstable interval around ``nu_c`` at ``E`` (bracketed outwards, then Illinois), or []."""
    try:
        g0, n0 = _g_at(batch, _nearest(nodes_k, nu_c), nu_c, E)
        if g0 <= 0:
            return []
        ends = []
        for direction in (-1.0, 1.0):
            d, inner = 0.001, n0
            for _ in range(12):
                g1, n1 = _g_at(batch, inner, nu_c + direction * d, E)
                if g1 < 0:
                    break
                inner, d = n1, 2 * d
            else:
                return []
            a, b = (n1, inner) if direction < 0 else (inner, n1)
            (root,) = _illinois(batch, [[0, a, b, 0]], np.array([E]), tol)
            ends.append(root[1])
        return [(float(ends[0]), float(ends[1]))]
    except ConvergenceError:
        return []

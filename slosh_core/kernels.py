"""Compiled RK4 kernels generated from the nonzero terms of :mod:`slosh_core.equations`.

The equations are not written a second time by hand: :func:`term_table` reads the dense tensors of a
:class:`~slosh_core.equations.Model` (``M0, M1, M2, K, U4, Γ0, Γ1``, damping, forcing, baffle) and lists
the structurally nonzero terms; :func:`generate_source` turns that list into straight-line Python (scalar
locals, an unrolled Cholesky factorization of ``M(P)`` that skips structural zeros) which numba compiles
with ``cache=True``, ``nogil=True``. The coefficient *values* are a runtime vector (:func:`pack`), so one
compiled kernel serves every parameter set with the same structure ``(modes, truncation, y_free)``, and
each lane of a batch may have its own parameters.

Lane status codes (:data:`STATUS`): 0 running/finished, 1 non-finite state, 2 ``M(P)`` not positive
definite, 3 a coordinate beyond the amplitude bound.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import os
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .equations import Model, build_model
from .params import SystemParams

STATUS = {0: "ok", 1: "the state stopped being finite", 2: "the mass matrix M(P) stopped being positive definite",
          3: "a coordinate exceeded the amplitude bound"}

KERNEL_VERSION = "4"


def structure_key(params: SystemParams) -> tuple:
    """Return the key of the kernel structure: parameter sets with equal keys share a compiled kernel."""
    return (params.modes, params.truncation, params.y_free)


@dataclass(frozen=True)
class Term:
    """One coefficient slot: ``kind`` names the tensor, ``index`` the entry, ``scale`` its multiplicity."""

    kind: str
    index: tuple
    scale: float = 1.0


def _generic_models(params: SystemParams) -> list[Model]:
    """Models whose union of nonzero entries is the structural pattern (finite B0, baffle on, two depths)."""
    base = params.replace(B0=50.0, baffle=True, baffle_w=0.1 * params.d, baffle_D=0.0, E_ex=0.01, E_ey=0.01,
                          zeta=(0.01,) * len(params.zeta), zeta_x=0.01, zeta_y=0.01)
    return [build_model(base.replace(h=f * base.d)) for f in (0.55, 1.3)]


def _nonzero(models, getter) -> bool:
    return any(getter(m) != 0.0 for m in models)


def _value(model: Model, term: Term) -> float:
    k, ix = term.kind, term.index
    if k == "M0":
        return model.M0[ix]
    if k == "M1":
        return model.M1[ix]
    if k == "M2":
        i, j, a, b = ix
        return model.M2[i, j, a, b] + (model.M2[i, j, b, a] if a != b else 0.0)
    if k == "K":
        return model.K[ix]
    if k == "G0":
        i, a, b = ix
        return model.gamma0[i, a, b] + (model.gamma0[i, b, a] if a != b else 0.0)
    if k == "G1":
        i, a, b, l = ix
        return model.gamma1[i, a, b, l] + (model.gamma1[i, b, a, l] if a != b else 0.0)
    if k == "U4":
        i, a, b, c = ix
        return 4.0 * model.U4[i, a, b, c] * term.scale
    if k == "damp":
        return model.damping[ix[0]]
    if k == "baffle":
        return model.baffle_damping[ix[0]]
    if k == "force":
        return model.forcing[ix[0]]
    if k == "wall":
        return model.wall[ix[0]]
    if k == "nu_x":
        return model.nu_x
    if k == "omega_ref":
        return model.omega_ref
    if k == "wall_primary":
        return abs(model.wall_primary)
    raise KeyError(k)


def term_table(params: SystemParams) -> tuple[Term, ...]:
    """Return the structurally nonzero coefficient slots of ``params``' equations, in kernel order."""
    models = _generic_models(params)
    n = models[0].ndof
    terms: list[Term] = []
    pairs = [(i, j) for i in range(n) for j in range(i, n)]
    for i, j in pairs:
        if _nonzero(models, lambda m, i=i, j=j: m.M0[i, j]):
            terms.append(Term("M0", (i, j)))
        for k in range(n):
            if _nonzero(models, lambda m, i=i, j=j, k=k: m.M1[i, j, k]):
                terms.append(Term("M1", (i, j, k)))
        for a, b in itertools.combinations_with_replacement(range(n), 2):
            t = Term("M2", (i, j, a, b))
            if _nonzero(models, lambda m, t=t: _value(m, t)):
                terms.append(t)
    for i in range(n):
        for j in range(n):
            if _nonzero(models, lambda m, i=i, j=j: m.K[i, j]):
                terms.append(Term("K", (i, j)))
        for a, b in itertools.combinations_with_replacement(range(n), 2):
            t = Term("G0", (i, a, b))
            if _nonzero(models, lambda m, t=t: _value(m, t)):
                terms.append(t)
            for l in range(n):
                t = Term("G1", (i, a, b, l))
                if _nonzero(models, lambda m, t=t: _value(m, t)):
                    terms.append(t)
        for a, b, c in itertools.combinations_with_replacement(range(n), 3):
            mult = len(set(itertools.permutations((a, b, c))))
            t = Term("U4", (i, a, b, c), float(mult))
            if _nonzero(models, lambda m, t=t: _value(m, t)):
                terms.append(t)
        terms.append(Term("damp", (i,)))
        if _nonzero(models, lambda m, i=i: m.baffle_damping[i]):
            terms.append(Term("baffle", (i,)))
        if _nonzero(models, lambda m, i=i: m.forcing[i]):
            terms.append(Term("force", (i,)))
        if _nonzero(models, lambda m, i=i: m.wall[i]):
            terms.append(Term("wall", (i,)))
    terms += [Term("nu_x", ()), Term("omega_ref", ()), Term("wall_primary", ())]
    return tuple(terms)


def pack(params: SystemParams, terms: tuple[Term, ...] | None = None) -> np.ndarray:
    """Return the coefficient vector of ``params`` for the kernel of its structure (order of :func:`term_table`).

    Raises ``ValueError`` if ``params`` has a nonzero entry outside the structural pattern.
    """
    terms = kernel_for(params).terms if terms is None else terms
    model = build_model(params)
    values = np.array([_value(model, t) for t in terms], dtype=float)
    check = np.zeros(model.ndof)
    for t in terms:
        if t.kind == "force":
            check[t.index[0]] = 1
    if np.any((model.forcing != 0) & (check == 0)):
        raise ValueError("forcing outside the kernel's structural pattern")
    return values


def _mass_expr(terms_by_entry, i, j):
    parts = []
    for idx, t in terms_by_entry.get((i, j), []):
        if t.kind == "M0":
            parts.append(f"c[{idx}]")
        elif t.kind == "M1":
            parts.append(f"c[{idx}]*p{t.index[2]}")
        else:
            a, b = t.index[2:]
            parts.append(f"c[{idx}]*pp{a}_{b}")
    return " + ".join(parts) if parts else None


def generate_source(params: SystemParams) -> tuple[str, tuple[Term, ...]]:
    """Return the kernel module's Python source for ``params``' structure, and its term table."""
    terms = term_table(params)
    n = build_model(params).ndof
    mass: dict[tuple, list] = {}
    force: dict[int, list] = {i: [] for i in range(n)}
    slots: dict[str, dict] = {"damp": {}, "baffle": {}, "force": {}, "wall": {}}
    scalars = {}
    pp_used, vv_used, ppp_used = set(), set(), set()
    for idx, t in enumerate(terms):
        if t.kind in ("M0", "M1", "M2"):
            mass.setdefault(t.index[:2], []).append((idx, t))
            if t.kind == "M2":
                pp_used.add(t.index[2:])
        elif t.kind == "K":
            force[t.index[0]].append(f"c[{idx}]*p{t.index[1]}")
        elif t.kind == "G0":
            i, a, b = t.index
            vv_used.add((a, b))
            force[i].append(f"c[{idx}]*vv{a}_{b}")
        elif t.kind == "G1":
            i, a, b, l = t.index
            vv_used.add((a, b))
            force[i].append(f"c[{idx}]*vv{a}_{b}*p{l}")
        elif t.kind == "U4":
            i, a, b, cc = t.index
            ppp_used.add((a, b, cc))
            pp_used.add((a, b))
            force[i].append(f"c[{idx}]*pp{a}_{b}*p{cc}")
        elif t.kind in slots:
            slots[t.kind][t.index[0]] = idx
        else:
            scalars[t.kind] = idx
    model = build_model(params)
    i1, i2 = model.primary

    L = []
    ap = L.append
    ap("# Generated by slosh_core.kernels.generate_source: do not edit.")
    ap(f"# structure: {structure_key(params)!r}; {len(terms)} coefficient slots; kernel version {KERNEL_VERSION}")
    ap("import math")
    ap("import numpy as np")
    ap("from numba import njit")
    ap("")
    ap(f"NDOF = {n}")
    ap("")
    args = ", ".join([f"p{i}" for i in range(n)] + [f"v{i}" for i in range(n)])
    ap("@njit(cache=True, nogil=True, inline='always', fastmath={'contract'})")
    ap(f"def accel({args}, ct, c):")
    ap('    """Return (ok, P̈_0 … P̈_n-1) for state (P, Ṗ) and ct = cos(ν_x t); ok = 0.0 if M(P) is not positive definite."""')
    for a, b in sorted(pp_used):
        ap(f"    pp{a}_{b} = p{a}*p{b}")
    for a, b in sorted(vv_used):
        ap(f"    vv{a}_{b} = v{a}*v{b}")
    if slots["baffle"]:
        w = f"c[{scalars['omega_ref']}]"
        q2 = f"p{i2}" if i2 >= 0 else "0.0"
        v2 = f"v{i2}" if i2 >= 0 else "0.0"
        ap("    sq_eta = 0.0")
        ap(f"    if c[{slots['baffle'][i1]}] != 0.0:")
        ap(f"        iw2 = 1.0/({w}*{w})")
        ap(f"        e11 = p{i1}*p{i1} + v{i1}*v{i1}*iw2")
        ap(f"        e22 = {q2}*{q2} + {v2}*{v2}*iw2")
        ap(f"        e12 = p{i1}*{q2} + v{i1}*{v2}*iw2")
        ap("        disc = math.sqrt(max(0.25*(e11 - e22)**2 + e12*e12, 0.0))")
        ap(f"        sq_eta = math.sqrt(c[{scalars['wall_primary']}]*math.sqrt(max(0.5*(e11 + e22) + disc, 0.0)))")
    for i in range(n):
        parts = []
        if i in slots["force"]:
            parts.append(f"c[{slots['force'][i]}]*ct")
        damp = f"c[{slots['damp'][i]}]"
        if i in slots["baffle"]:
            damp = f"({damp} + c[{slots['baffle'][i]}]*sq_eta)"
        parts.append(f"- {damp}*v{i}")
        parts += [f"- {e}" for e in force[i]]
        ap(f"    f{i} = " + " ".join(parts).lstrip("+ "))
    # mass matrix entries and the unrolled factorization M = L D Lᵀ (unit L; structural zeros skipped)
    m = {}
    for i in range(n):
        for j in range(i, n):
            expr = _mass_expr(mass, i, j)
            if expr is not None:
                ap(f"    m{i}_{j} = {expr}")
                m[(j, i)] = m[(i, j)] = f"m{i}_{j}"
    Lz = set()  # (i, k) with L_ik structurally nonzero, i > k; u_ik = L_ik d_k
    ap("    ok = 1.0")
    for j in range(n):
        sub = [f"u{j}_{k}*l{j}_{k}" for k in range(j) if (j, k) in Lz]
        ap(f"    d{j} = {m.get((j, j), '0.0')}" + "".join(f" - {x}" for x in sub))
        ap(f"    if not d{j} > 0.0:")
        ap("        ok = 0.0")
        ap(f"        d{j} = 1.0")
        ap(f"    r{j} = 1.0/d{j}")
        for i in range(j + 1, n):
            prods = [f"u{i}_{k}*l{j}_{k}" for k in range(j) if (i, k) in Lz and (j, k) in Lz]
            if (i, j) not in m and not prods:
                continue
            ap(f"    u{i}_{j} = {m.get((i, j), '0.0')}" + "".join(f" - {x}" for x in prods))
            ap(f"    l{i}_{j} = u{i}_{j}*r{j}")
            Lz.add((i, j))
    for i in range(n):
        prods = [f"l{i}_{k}*z{k}" for k in range(i) if (i, k) in Lz]
        ap(f"    z{i} = f{i}" + "".join(f" - {x}" for x in prods))
    for i in reversed(range(n)):
        prods = [f"l{k}_{i}*a{k}" for k in range(i + 1, n) if (k, i) in Lz]
        ap(f"    a{i} = z{i}*r{i}" + "".join(f" - {x}" for x in prods))
    ap("    return (ok, " + ", ".join(f"a{i}" for i in range(n)) + ")")
    ap("")
    accs = ", ".join(f"a{i}" for i in range(n))
    ap("@njit(cache=True, nogil=True)")
    ap("def rhs(y, t, c, dy):")
    ap('    """Write (Ṗ, P̈) of state y at time t into dy; return 0, or 2 if M(P) is not positive definite."""')
    ap(f"    ok, {accs} = accel(" + ", ".join(f"y[{i}]" for i in range(2 * n)) + f", math.cos(c[{scalars['nu_x']}]*t), c)")
    for i in range(n):
        ap(f"    dy[{i}] = y[{n + i}]")
        ap(f"    dy[{n + i}] = a{i}")
    ap("    return 0 if ok > 0.0 else 2")
    ap("")
    ap("@njit(cache=True, nogil=True, fastmath={'contract'})")
    ap("def rk4_step(y, ct0, cth, ct1, c, dt, out):")
    ap('    """One classical RK4 step of y into out, given cos(ν_x t) at t, t + dt/2, t + dt; return 0 or 2."""')
    ap("    h2 = 0.5*dt")
    for i in range(n):
        ap(f"    p{i} = y[{i}]")
        ap(f"    v{i} = y[{n + i}]")
    stages = [("1", None, None, "ct0"), ("2", "1", "h2", "cth"), ("3", "2", "h2", "cth"), ("4", "3", "dt", "ct1")]
    for name, prev, h, ct in stages:
        if prev is None:
            ps = [f"p{i}" for i in range(n)]
            vs = [f"v{i}" for i in range(n)]
        else:
            for i in range(n):
                ap(f"    P{name}_{i} = p{i} + {h}*V{prev}_{i}")
                ap(f"    V{name}_{i} = v{i} + {h}*A{prev}_{i}")
            ps = [f"P{name}_{i}" for i in range(n)]
            vs = [f"V{name}_{i}" for i in range(n)]
        if prev is None:
            for i in range(n):
                ap(f"    V1_{i} = v{i}")
        ap(f"    ok{name}, " + ", ".join(f"A{name}_{i}" for i in range(n)) + f" = accel({', '.join(ps + vs)}, {ct}, c)")
    ap("    s6 = dt/6.0")
    for i in range(n):
        ap(f"    out[{i}] = p{i} + s6*(V1_{i} + 2.0*V2_{i} + 2.0*V3_{i} + V4_{i})")
        ap(f"    out[{n + i}] = v{i} + s6*(A1_{i} + 2.0*A2_{i} + 2.0*A3_{i} + A4_{i})")
    ap("    return 0 if ok1*ok2*ok3*ok4 > 0.0 else 2")
    ap("")
    wall = [(i, slots["wall"][i]) for i in sorted(slots["wall"])]
    eta = " + ".join(f"c[{k}]*y[{i}]" for i, k in wall) or "0.0"
    ap("@njit(cache=True, nogil=True)")
    ap("def eta(y, c):")
    ap('    """Return the wave height at (a, 0) of state y."""')
    ap(f"    return {eta}")
    ap("")
    ap(_RK4_SOURCE.format(n2=2 * n, n=n, nu=scalars["nu_x"]))
    ap(_BROYDEN_SOURCE.format(n2=2 * n, n=n))
    return "\n".join(L) + "\n", terms


_RK4_SOURCE = '''
RESYNC = 256  # steps between exact re-evaluations of cos/sin(ν_x t) (rotation recurrence in between)


@njit(cache=True, nogil=True)
def rk4_lanes(y, t0, c, dt, n_steps, bound, record_every, out, tail_start, amp_max, radius_mean, status, t_stop):
    """Advance every lane b of y[b] (in place) by n_steps RK4 steps of dt from t0[b] with coefficients c[b].

    Recording: if record_every > 0, out[b, r] = state after step r*record_every (r >= 1; out[b, 0] = start).
    Tail statistics over steps >= tail_start: amp_max[b, i] = max |P_i| (i < NDOF) and max |eta| (i = NDOF);
    radius_mean[b, i] = mean of sqrt(P_i^2 + (V_i/nu_x)^2). A lane stops at the first bad state, with
    status[b] (1 non-finite, 2 M not positive definite, 3 |P_i| > bound) and t_stop[b] its time; y[b] and
    t0[b] then hold the last good state and its time.
    """
    nb = y.shape[0]
    nxt = np.empty({n2})
    for b in range(nb):
        if status[b] != 0:
            continue
        cb = c[b]
        yb = y[b]
        nu = cb[{nu}]
        inv_nu = 1.0 / nu
        ch, sh = math.cos(0.5 * nu * dt), math.sin(0.5 * nu * dt)
        c1, s1 = math.cos(nu * dt), math.sin(nu * dt)
        if record_every > 0:
            for i in range({n2}):
                out[b, 0, i] = yb[i]
        n_tail = 0
        start = t0[b]
        t_good = start
        cs, sn = 1.0, 0.0
        for step in range(1, n_steps + 1):
            if (step - 1) % RESYNC == 0:
                ph = nu * (start + (step - 1) * dt)
                cs, sn = math.cos(ph), math.sin(ph)
            cth = cs * ch - sn * sh
            ct1 = cs * c1 - sn * s1
            st1 = sn * c1 + cs * s1
            s = rk4_step(yb, cs, cth, ct1, cb, dt, nxt)
            cs, sn = ct1, st1
            t = start + step * dt
            if s != 0:
                status[b] = 2
                t_stop[b] = t
                break
            bad = 0
            for i in range({n2}):
                if not math.isfinite(nxt[i]):
                    bad = 1
                elif i < {n} and abs(nxt[i]) > bound and bad == 0:
                    bad = 3
            if bad != 0:
                status[b] = bad
                t_stop[b] = t
                break
            for i in range({n2}):
                # flush values below 1e-150 to zero: a decaying mode would otherwise sink into subnormal
                # numbers, which cost ~30 % of the speed, for a change far below round-off of any O(1) state
                yb[i] = nxt[i] if abs(nxt[i]) > 1e-150 else 0.0
            t_good = t
            if record_every > 0 and step % record_every == 0:
                r = step // record_every
                for i in range({n2}):
                    out[b, r, i] = yb[i]
            if step >= tail_start:
                n_tail += 1
                for i in range({n}):
                    a = abs(yb[i])
                    if a > amp_max[b, i]:
                        amp_max[b, i] = a
                    radius_mean[b, i] += math.sqrt(yb[i] * yb[i] + (yb[{n} + i] * inv_nu) ** 2)
                e = abs(eta(yb, cb))
                if e > amp_max[b, {n}]:
                    amp_max[b, {n}] = e
        if n_tail > 0:
            for i in range({n}):
                radius_mean[b, i] /= n_tail
        t0[b] = t_good
'''


_BROYDEN_SOURCE = '''

@njit(cache=True, nogil=True)
def one_period(y, row, dt, n_steps, bound, out):
    """Integrate state y (not modified) by n_steps RK4 steps of dt from t = 0 with coefficients row (1, n_terms),
    into out (1, {n2}); return the lane's status (0 ok, see rk4_lanes)."""
    for i in range({n2}):
        out[0, i] = y[i]
    status = np.zeros(1, dtype=np.int64)
    no_record = np.int64(0)  # typed, not a literal: a literal argument would compile rk4_lanes a second time
    rk4_lanes(out, np.zeros(1), row, dt, n_steps, bound, no_record, np.zeros((1, 1, {n2})), n_steps + 1,
              np.zeros((1, {n} + 1)), np.zeros((1, {n})), status, np.zeros(1))
    return status[0]


@njit(cache=True, nogil=True)
def lu_solve(A, r, x):
    """Solve A x = r (m x m, partial pivoting; A and r are not modified); return 0, or 1 if A is singular."""
    m = r.shape[0]
    L = A.copy()
    b = r.copy()
    for k in range(m):
        p = k
        for i in range(k + 1, m):
            if abs(L[i, k]) > abs(L[p, k]):
                p = i
        if L[p, k] == 0.0 or not math.isfinite(L[p, k]):
            return 1
        if p != k:
            for j in range(m):
                L[k, j], L[p, j] = L[p, j], L[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, m):
            f = L[i, k] / L[k, k]
            for j in range(k + 1, m):
                L[i, j] -= f * L[k, j]
            b[i] -= f * b[k]
    for k in range(m - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, m):
            s -= L[k, j] * x[j]
        x[k] = s / L[k, k]
    return 0


@njit(cache=True, nogil=True)
def broyden_lanes(lanes, Y, c, dt, n_steps, bound, free, A, tol, max_iter, state, maps):
    """Fixed points of the n_steps-step map y -> y(n_steps dt) from t = 0, over the coordinates free, by Broyden.

    For every lane b in lanes: Y[b] (in place) is the guess, A[b] (m x m, in place) the start Jacobian of the
    residual y(T) - y over free (the other coordinates of Y[b] are held). Iteration: r = residual, stop when
    max |r| < tol (state[b] = 1), give up on a failed run, a non-finite or > 1 residual or a singular matrix
    (state[b] = 2) or after max_iter maps (state[b] stays 0); else Broyden's update of A[b] with the last step,
    step dy = -A[b]^-1 r. maps[b] counts the map evaluations.
    """
    m = free.shape[0]
    work = np.empty((1, {n2}))
    r = np.empty(m)
    r_old = np.empty(m)
    dy = np.zeros(m)
    u = np.empty(m)
    for b in lanes:
        Ab = A[b]
        yb = Y[b]
        for it in range(max_iter):
            code = one_period(yb, c[b:b + 1], dt, n_steps, bound, work)
            maps[b] += 1
            if code != 0:
                state[b] = 2
                break
            err = 0.0
            for i in range(m):
                r[i] = work[0, free[i]] - yb[free[i]]
                err = max(err, abs(r[i]))
            if not (err <= 1.0):
                state[b] = 2
                break
            if err < tol:
                state[b] = 1
                break
            if it > 0:
                dd = 0.0
                for i in range(m):
                    s = r[i] - r_old[i]
                    for j in range(m):
                        s -= Ab[i, j] * dy[j]
                    u[i] = s
                    dd += dy[i] * dy[i]
                for i in range(m):
                    for j in range(m):
                        Ab[i, j] += u[i] * dy[j] / dd
            if lu_solve(Ab, r, dy) != 0:
                state[b] = 2
                break
            for i in range(m):
                dy[i] = -dy[i]
                r_old[i] = r[i]
                yb[free[i]] += dy[i]


@njit(cache=True, nogil=True)
def scaled_rows(A0, A1, A2, i_force, i_ref, nu1, nus, Es, out):
    """Write the coefficient rows of the scaled-time equations (tau = nu_x t) for lanes (nus[b], Es[b]) into out[b]:
    A0 + A1/nu + A2/nu^2, the forcing slot E/nu^2, the baffle's reference frequency 1 if forced, else nu1/nu."""
    for b in range(nus.shape[0]):
        inv = 1.0 / nus[b]
        inv2 = inv * inv
        for k in range(A0.shape[0]):
            out[b, k] = A0[k] + inv * A1[k] + inv2 * A2[k]
        out[b, i_force] = Es[b] * inv2
        out[b, i_ref] = 1.0 if Es[b] > 0 else nu1 * inv


@njit(cache=True, nogil=True)
def arclength_broyden(u, free, A0, A1, A2, i_force, i_ref, nu1, par_nu, fixed, dt, n_steps, bound, A, cvec, value,
                      tol, max_iter, memory, info):
    """Broyden iterations of the corrector G(u) = 0, cvec . u = value, u = (y[free], p), G = y(2 pi) - y over free.

    p is nu_x (par_nu) or E_ex, the other one is fixed; y is zero off free. A ((m+1) x (m+1)): Jacobian rows of
    G then cvec, updated in place, as u is. memory = (r_old[0:m], du[m:2m+1], last, stalled, has_du) carries
    the iteration across calls. Stops with info[0] = 1 converged (max |G| < tol, |cvec . u - value| < 1e-12;
    u not moved), 2 failed run, 3 residual not finite or > 10, 4 singular matrix, 5 stalled twice (after its
    step: the caller refreshes A), 0 after max_iter maps; info[1] = maps evaluated, info[2] = last residual.
    """
    m = free.shape[0]
    work = np.zeros((1, {n2}))
    y = np.zeros({n2})
    row = np.empty((1, A0.shape[0]))
    nus = np.empty(1)
    Es = np.empty(1)
    r = np.empty(m)
    rhs = np.empty(m + 1)
    step = np.empty(m + 1)
    w = np.empty(m)
    info[0] = 0.0
    info[1] = 0.0
    for it in range(max_iter):
        for i in range(m):
            y[free[i]] = u[i]
        p = u[m]
        if par_nu:
            nus[0], Es[0] = p, fixed
        else:
            nus[0], Es[0] = fixed, p
        if not (nus[0] > 0.0 and Es[0] >= 0.0):
            info[0] = 2.0
            return
        scaled_rows(A0, A1, A2, i_force, i_ref, nu1, nus, Es, row)
        code = one_period(y, row, dt, n_steps, bound, work)
        info[1] += 1.0
        if code != 0:
            info[0] = 2.0
            return
        err = 0.0
        for i in range(m):
            r[i] = work[0, free[i]] - y[free[i]]
            err = max(err, abs(r[i]))
        info[2] = err
        if not (err <= 10.0):
            info[0] = 3.0
            return
        cu = -value
        for i in range(m + 1):
            cu += cvec[i] * u[i]
        if err < tol and abs(cu) < 1e-12:
            info[0] = 1.0
            return
        if memory[2 * m + 3] > 0.0:
            # Broyden on the rows of G: A du = change of the residual (the constraint row is linear and exact)
            dd = 0.0
            for j in range(m + 1):
                dd += memory[m + j] * memory[m + j]
            for i in range(m):
                s = r[i] - memory[i]
                for j in range(m + 1):
                    s -= A[i, j] * memory[m + j]
                w[i] = s / dd
            for i in range(m):
                for j in range(m + 1):
                    A[i, j] += w[i] * memory[m + j]
            memory[2 * m + 2] = memory[2 * m + 2] + 1.0 if err > 0.5 * memory[2 * m + 1] else 0.0
        memory[2 * m + 1] = err
        for i in range(m):
            memory[i] = r[i]
            rhs[i] = r[i]
        rhs[m] = cu
        if lu_solve(A, rhs, step) != 0:
            info[0] = 4.0
            return
        for j in range(m + 1):
            memory[m + j] = -step[j]
            u[j] -= step[j]
        memory[2 * m + 3] = 1.0
        if memory[2 * m + 2] >= 2.0:
            info[0] = 5.0
            return
'''


def kernel_dir() -> Path:
    """Return the folder for generated kernel modules: ``$SLOSH_KERNEL_DIR`` or ``~/.cache/slosh/kernels``."""
    root = os.environ.get("SLOSH_KERNEL_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "slosh", "kernels")
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


KERNEL_FUNCTIONS = ("rk4_lanes", "one_period", "broyden_lanes", "arclength_broyden", "scaled_rows", "rhs", "eta")
"""The compiled functions of a kernel module: RK4 over lanes and over one period of one lane, the shooting
method's Broyden solves (over lanes; one pseudo-arclength corrector), the scaled-time coefficient rows, the
right-hand side, the wave height."""


@dataclass(frozen=True)
class Kernel:
    """A compiled kernel module for one structure, its ``terms``, and its functions :data:`KERNEL_FUNCTIONS` as
    attributes."""

    key: tuple
    terms: tuple[Term, ...]
    ndof: int
    module: object
    path: str

    def __getattr__(self, name: str):
        # the compiled functions are the module's: kernel.rk4_lanes is kernel.module.rk4_lanes
        if name in KERNEL_FUNCTIONS:
            return getattr(self.module, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


@lru_cache(maxsize=16)
def _kernel_for_key(key: tuple) -> Kernel:
    modes, truncation, y_free = key
    params = SystemParams(modes=modes, zeta=(0.0,) * len(modes), truncation=truncation, y_free=y_free)
    source, terms = generate_source(params)
    import numba

    digest = hashlib.sha256((source + numba.__version__).encode()).hexdigest()[:16]
    name = f"slosh_kernel_{digest}"
    path = kernel_dir() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(source)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return Kernel(key, terms, build_model(params).ndof, module, str(path))


def kernel_for(params: SystemParams) -> Kernel:
    """Return the (cached, compiled-on-first-call) :class:`Kernel` for ``params``' structure."""
    return _kernel_for_key(structure_key(params))

"""Template: RK4 over lanes (``rk4_lanes``) and over one period of one lane (``one_period``).

Not a module that runs from here: :func:`~slosh_core.kernels.codegen.generate_source` places this file's text,
verbatim, after the generated model body in every kernel module, and numba compiles it there (``cache=True``)
with that body's ``NDOF``, ``NU_SLOT``, ``rk4_step`` and ``eta``. It is real Python so that the linter, editors
and reviewers see the fixed algorithms; only the model body is generated.
"""

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:  # defined by the generated model body, which precedes this code in a kernel module
    from .body import NDOF, NU_SLOT, eta, rk4_step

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
    nxt = np.empty(2 * NDOF)
    for b in range(nb):
        if status[b] != 0:
            continue
        cb = c[b]
        yb = y[b]
        nu = cb[NU_SLOT]
        inv_nu = 1.0 / nu
        ch, sh = math.cos(0.5 * nu * dt), math.sin(0.5 * nu * dt)
        c1, s1 = math.cos(nu * dt), math.sin(nu * dt)
        if record_every > 0:
            for i in range(2 * NDOF):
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
            for i in range(2 * NDOF):
                if not math.isfinite(nxt[i]):
                    bad = 1
                elif i < NDOF and abs(nxt[i]) > bound and bad == 0:
                    bad = 3
            if bad != 0:
                status[b] = bad
                t_stop[b] = t
                break
            for i in range(2 * NDOF):
                # flush values below 1e-150 to zero: a decaying mode would otherwise sink into subnormal
                # numbers, which cost ~30 % of the speed, for a change far below round-off of any O(1) state
                yb[i] = nxt[i] if abs(nxt[i]) > 1e-150 else 0.0
            t_good = t
            if record_every > 0 and step % record_every == 0:
                r = step // record_every
                for i in range(2 * NDOF):
                    out[b, r, i] = yb[i]
            if step >= tail_start:
                n_tail += 1
                for i in range(NDOF):
                    a = abs(yb[i])
                    if a > amp_max[b, i]:
                        amp_max[b, i] = a
                    radius_mean[b, i] += math.sqrt(yb[i] * yb[i] + (yb[NDOF + i] * inv_nu) ** 2)
                e = abs(eta(yb, cb))
                if e > amp_max[b, NDOF]:
                    amp_max[b, NDOF] = e
        if n_tail > 0:
            for i in range(NDOF):
                radius_mean[b, i] /= n_tail
        t0[b] = t_good


@njit(cache=True, nogil=True)
def one_period(y, row, dt, n_steps, bound, out):
    """Integrate state y (not modified) by n_steps RK4 steps of dt from t = 0 with coefficients row (1, n_terms),
    into out (1, 2 * NDOF); return the lane's status (0 ok, see rk4_lanes)."""
    for i in range(2 * NDOF):
        out[0, i] = y[i]
    status = np.zeros(1, dtype=np.int64)
    no_record = np.int64(0)  # typed, not a literal: a literal argument would compile rk4_lanes a second time
    rk4_lanes(out, np.zeros(1), row, dt, n_steps, bound, no_record, np.zeros((1, 1, 2 * NDOF)), n_steps + 1,
              np.zeros((1, NDOF + 1)), np.zeros((1, NDOF)), status, np.zeros(1))
    return status[0]

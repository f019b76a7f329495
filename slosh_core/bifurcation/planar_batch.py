"""Planar periodic orbits and their nonplanar stability test for many ``(ν_x, E_ex)`` lanes at once.

:class:`PlanarBatch` is the evaluator behind the bifurcation set (:mod:`~slosh_core.bifurcation.boundary`):
every operation is one batched period-map call over all its lanes, with the per-lane algebra vectorized.
"""

from __future__ import annotations

import numpy as np

from ..periodic import PeriodMap, critical_multipliers
from ..progress import CancelToken, check_cancel


class PlanarBatch:
    """Planar periodic orbits and the nonplanar test ``g = max|μ_np| - 1`` for many ``(ν_x, E_ex)`` at once.

    States are scaled (:class:`~slosh_core.periodic.PeriodMap`); ``evaluations`` counts the batched calls;
    ``iterations`` is the number of quasi-Newton iterations of the last :meth:`solve`. ``cancel`` is checked
    before every call.
    """

    def __init__(self, pmap: PeriodMap, cancel: CancelToken | None):
        self.pmap = pmap
        self.cancel = cancel
        self.evaluations = 0
        self.iterations = 0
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

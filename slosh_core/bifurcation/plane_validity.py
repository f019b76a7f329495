"""The validity class of the planar periodic response over the bifurcation set's plane ``(ν_x, E_ex)``.

The set says where the planar response loses stability; this map says where, on the same plane, that planar
response is inside the weakly nonlinear model's range (docs/model.md §11). Every grid point is a planar periodic
orbit found by batched shooting (:class:`~slosh_core.bifurcation.planar_batch.PlanarBatch`, exact for any
damping, however light), then one period of every orbit is integrated in one batched call and measured with
:func:`~slosh_core.validity.of_states`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..engine import integrate_lanes
from ..params import SystemParams
from ..periodic import PeriodMap, ShootingOptions
from ..progress import CancelToken, check_cancel
from ..validity import classify, of_states
from .planar_batch import PlanarBatch


@dataclass(frozen=True)
class ValidityMap:
    """``wall[i, j]`` (``η_w/a``) and ``slope[i, j]`` of the planar orbit at ``E_ex[i]``, ``nu_x[j]`` over one
    period (NaN where no planar orbit was found); ``cls[i][j]`` its class (``''`` where NaN)."""

    nu_x: np.ndarray
    E_ex: np.ndarray
    wall: np.ndarray
    slope: np.ndarray
    cls: tuple[tuple[str, ...], ...]


def _grid(nu_x, E_ex) -> tuple[np.ndarray, np.ndarray]:
    nu, E = np.asarray(nu_x, dtype=float), np.sort(np.asarray(E_ex, dtype=float))
    good = (nu.ndim == 1 and E.ndim == 1 and nu.size and E.size and np.all(np.isfinite(nu)) and np.all(nu > 0)
            and np.all(np.isfinite(E)) and np.all(E >= 0))
    if not good:
        raise ValueError("nu_x and E_ex must be non-empty 1-D grids of finite values, nu_x > 0 and E_ex >= 0")
    return nu, E


def planar_validity_map(params: SystemParams, nu_x, E_ex, options: ShootingOptions | None = None,
                        cancel: CancelToken | None = None) -> ValidityMap:
    """Return the :class:`ValidityMap` of the planar response of ``params`` on the grid ``nu_x × E_ex``.

    All orbits are solved together from the damped linear response; an orbit that does not converge is tried
    again from the converged one at the next lower ``E_ex`` (continuation in the forcing). ``cancel`` is checked
    before every batched call.
    """
    nu, E = _grid(nu_x, E_ex)
    pmap = PeriodMap(params, options or ShootingOptions())
    batch = PlanarBatch(pmap, cancel)
    nus, Es = np.tile(nu, E.size), np.repeat(E, nu.size)
    Y = np.array([pmap.linear_guess(f, e) for f, e in zip(nus, Es)])
    Y, _, ok = batch.solve(Y, nus, Es, None)
    for i in range(1, E.size):  # continuation in E for the lanes the linear guess did not bring home
        row = slice(i * nu.size, (i + 1) * nu.size)
        retry = np.flatnonzero(~ok[row] & ok[(i - 1) * nu.size:i * nu.size]) + i * nu.size
        if retry.size:
            Y[retry], _, ok[retry] = batch.solve(Y[retry - nu.size], nus[retry], Es[retry], None)
    check_cancel(cancel, "validity map cancelled")
    wall, slope = np.full(nus.size, np.nan), np.full(nus.size, np.nan)
    found = np.flatnonzero(ok)
    if found.size:
        period = integrate_lanes(params, Y[found], 0.0, pmap.steps, pmap.dtau, record_every=1,
                                 coefficients=pmap.rows(nus[found], Es[found]))
        for k, record, status in zip(found, period.record, period.status):
            if status == 0:
                v = of_states(pmap.model, record[:, : pmap.n])  # scaled states: P is P
                wall[k], slope[k] = v.max_wall_wave_over_a, v.max_slope
    wall, slope = wall.reshape(E.size, nu.size), slope.reshape(E.size, nu.size)
    cls = tuple(tuple(classify(w, s).cls if math.isfinite(w) else "" for w, s in zip(wr, sr))
                for wr, sr in zip(wall, slope))
    return ValidityMap(nu, E, wall, slope, cls)

"""What a sweep returns: :class:`SweepResult` (one direction) and :class:`SweepResults` (by direction).

Statistics are keyed by coordinate name (``'X'``, ``'Y'`` with 7 DOF, ``'q1'`` … one per mode of the
model), so any mode set works; rows name the mean polar radius of a nonplanar sloshing mode ``qk`` ``'rk'``
(``'r2'``, ``'r5'`` for the paper's five modes, the track of its Fig. 9).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..params import Mode, SystemParams


def track_coordinates(dof_names: Sequence[str], modes: Sequence[Mode]) -> tuple[str, ...]:
    """Return the coordinates of the nonplanar sloshing modes (the ``'sin'`` modes: ``('q2', 'q5')`` for the
    paper's five), whose mean polar radii are the bifurcation track (paper Fig. 9).

    ``dof_names`` are the model's coordinates, which end with one per mode of ``modes``, in order
    (:func:`~slosh_core.equations.build_model`).
    """
    first = len(dof_names) - len(modes)
    return tuple(dof_names[first + k] for k, mode in enumerate(modes) if mode[2] == "sin")


def radius_key(name: str) -> str:
    """Return the row/JSON key of the mean polar radius of the sloshing coordinate ``name``: ``'q2'`` → ``'r2'``."""
    return "r" + name[1:]


@dataclass(frozen=True, eq=False)
class SweepResult:
    """One sweep in one direction; arrays are per frequency, in sweep order (``nu_x`` descending for down).

    ``amplitude``: coordinate name → tail max |·| (``'X'``, ``'q1'`` …, ``'Y'`` with 7 DOF, and ``'eta'`` the
    wall wave height at (a, 0)), units of d; ``radii``: coordinate name → tail mean polar radius
    ``sqrt(q² + (q̇/ν_x)²)``, units of d (those of :attr:`track` are the paper's Fig. 9); ``planar`` the
    planar criterion of :mod:`~slosh_core.sweeps.algorithm` (False on stopped rows); ``status`` 0 ok, 1–3
    the engine's stop codes (:data:`~slosh_core.kernels.STATUS`), 4 not computed after a stop, -1 not computed yet
    (in the partial results a running sweep reports, see :func:`~slosh_core.sweeps.runner.sweep_many`); ``messages``
    '' or why a row is NaN; ``final_state`` / ``t_final`` the state and time after the last computed
    frequency.
    """

    params: SystemParams
    direction: str
    nu_x: np.ndarray
    amplitude: dict[str, np.ndarray]
    radii: dict[str, np.ndarray]
    planar: np.ndarray
    status: np.ndarray
    messages: tuple[str, ...]
    t_per: float
    dt: float
    seed: float
    tail_fraction: float
    final_state: np.ndarray = field(repr=False)
    t_final: float = 0.0

    @property
    def dof_names(self) -> tuple[str, ...]:
        """The model's coordinates, in the order of ``final_state``'s halves."""
        return tuple(self.radii)

    @property
    def track(self) -> tuple[str, ...]:
        """The nonplanar sloshing coordinates (:func:`track_coordinates`): ``('q2', 'q5')`` for the paper's modes."""
        return track_coordinates(self.dof_names, self.params.modes)

    @property
    def ok(self) -> np.ndarray:
        """Boolean array: the row was computed to the end of its ``t_per``."""
        return self.status == 0

    @property
    def stopped(self) -> str | None:
        """The first stop message of this sweep, or None if every frequency finished."""
        for code, msg in zip(self.status, self.messages):
            if code != 0:
                return msg
        return None

    def rows(self) -> list[dict]:
        """Return one dict per frequency: ``nu_x``, the amplitudes, ``eta``, the track's radii (``r2``, ``r5``
        …), ``planar`` (None on a stopped row) and ``stopped`` (None, or the message of a NaN row)."""
        out = []
        names = list(self.amplitude)
        track = self.track
        for k in range(len(self.nu_x)):
            ok = bool(self.status[k] == 0)
            row = {"nu_x": float(self.nu_x[k])}
            row.update({name: float(self.amplitude[name][k]) for name in names})
            row.update({radius_key(name): float(self.radii[name][k]) for name in track})
            row["planar"] = bool(self.planar[k]) if ok else None
            row["stopped"] = None if ok else self.messages[k]
            out.append(row)
        return out


class SweepResults(Mapping):
    """The sweeps of one parameter set by direction (``'up'``, ``'down'``): a read-only mapping."""

    def __init__(self, params: SystemParams, by_direction: dict[str, SweepResult]) -> None:
        self._params = params
        self._by = dict(by_direction)

    @property
    def params(self) -> SystemParams:
        return self._params

    def __getitem__(self, direction: str) -> SweepResult:
        return self._by[direction]

    def __iter__(self) -> Iterator[str]:
        return iter(self._by)

    def __len__(self) -> int:
        return len(self._by)

    def __repr__(self) -> str:
        return f"SweepResults({list(self._by)}, {len(next(iter(self._by.values())).nu_x)} frequencies)"

    def rows(self) -> dict[str, list[dict]]:
        """Return ``{direction: SweepResult.rows()}``."""
        return {d: r.rows() for d, r in self._by.items()}

    @property
    def stopped(self) -> str | None:
        """The first stop message over the directions, or None."""
        for d, r in self._by.items():
            if r.stopped:
                return f"{d}: {r.stopped}"
        return None

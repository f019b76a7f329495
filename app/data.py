"""Columns of time histories: what the plots draw and what the CSV download writes.

Columns: ``t``, the model's coordinates (``X``, ``q1`` … one per mode, units of d), ``eta`` (wave height at
(a, 0), units of d) and the velocities ``dX``, ``dq1`` … (units of d per nondimensional time), each a NumPy
array. Labels and units: :mod:`app.labels`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

import numpy as np
import pandas as pd

from slosh_core import SimulationResult, SystemParams

Columns = dict[str, np.ndarray]


def column_names(dof_names: tuple[str, ...]) -> list[str]:
    """Return the column names of a history for coordinates ``dof_names``."""
    return ["t", *dof_names, "eta", *(f"d{name}" for name in dof_names)]


def coordinates_of(data: Mapping[str, np.ndarray]) -> tuple[str, ...]:
    """Return the coordinates of history columns ``data`` (those with a velocity column), in their order."""
    return tuple(name for name in data if f"d{name}" in data)


def empty_columns(dof_names: tuple[str, ...]) -> Columns:
    """Return a history with no rows."""
    return {c: np.zeros(0) for c in column_names(dof_names)}


def history_columns(result: SimulationResult, rows: slice = slice(None)) -> Columns:
    """Return the columns of ``result`` (only ``rows`` of it)."""
    data = {"t": result.t[rows]}
    data.update({name: result.P[rows, i] for i, name in enumerate(result.dof_names)})
    data["eta"] = result.eta[rows]
    data.update({f"d{name}": result.V[rows, i] for i, name in enumerate(result.dof_names)})
    return data


def table_csv(title: str, data: Mapping[str, np.ndarray | list], parameters: Mapping[str, SystemParams | None],
              units: str, model_version: str, notes: tuple[str, ...] = ()) -> str:
    """Return the columns ``data`` as CSV text under ``#`` lines: ``title`` and the model version, the parameters
    (one line per entry of ``parameters``: ``''`` for the one set of a single result, else the case it belongs to;
    None writes ``invalid``), ``units`` and each of ``notes``. Every CSV download of the dashboard is made here."""
    lines = [f"slosh {title}, model version {model_version}"]
    for case, params in parameters.items():
        described = "invalid" if params is None else json.dumps(params.to_dict())
        lines.append(f"parameters{f' of {case}' if case else ''}: {described}")
    lines += [f"units: {units}", *notes]
    header = "".join(f"# {line}\n" for line in lines)
    frame = pd.DataFrame({k: np.asarray(v) if not isinstance(v, list) else v for k, v in data.items()})
    return header + frame.to_csv(index=False, float_format="%.10g")


def history_csv(data: Mapping[str, np.ndarray], params: SystemParams | None, model_version: str) -> str:
    """Return the columns ``data`` as CSV text, preceded by ``#`` lines naming the model version and parameters."""
    return table_csv("time history", data, {"": params}, "lengths in d, time in sqrt(M/k); eta is the wave height at "
                     "(a, 0)", model_version)

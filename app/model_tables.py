"""Tables of the model view: the parameters, the linear and coupled frequencies, the nonzero coefficients.

Pure functions of :class:`~slosh_core.SystemParams`; every number comes from :mod:`slosh_core`. Computing
them builds the modal integrals of a new geometry (tens of ms for the paper's modes, seconds for the larger
mode sets), so the session runs them in the executor.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pandas as pd

from slosh_core import SystemParams, build_model, internal_resonances, linear_frequencies
from slosh_core.baffle import miles_gain
from slosh_core.coefficients import slosh_coefficients

from .coordinates import mode_coordinates
from .labels import mode_label, parameter_label


@dataclass(frozen=True)
class ModelSummary:
    """The model view's tables for one parameter set."""

    params: SystemParams
    parameters: pd.DataFrame
    frequencies: pd.DataFrame
    coefficients: pd.DataFrame


def mode_names(params: SystemParams) -> tuple[str, ...]:
    """Return the coordinates of ``params``' sloshing modes as its model names them (``q1`` …, in mode order)."""
    return tuple(mode_coordinates(build_model(params).dof_names, params.modes))


def _shown(value) -> str:
    """Return a parameter's value as the table shows it: ``'on'``/``'off'`` for a flag, ``'∞'`` for infinity."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return "∞" if value == float("inf") else f"{value:g}"
    return str(value)


def parameter_table(params: SystemParams) -> pd.DataFrame:
    """Return ``(symbol, meaning, value, unit)`` rows of ``params`` (labels from :func:`app.labels.parameter_label`)
    and of what follows from them: the number of modes, a = d/2, h/a and the Miles gain."""
    values = {k: v for k, v in params.to_dict().items() if k not in ("modes", "zeta")}
    values.update((f"zeta{i + 1}", z) for i, z in enumerate(params.zeta))
    rows = [(*parameter_label(name)[:2], _shown(value), parameter_label(name)[2]) for name, value in values.items()]
    rows += [("N", "sloshing modes", str(len(params.modes)), "–"), ("a = d/2", "tank radius", f"{params.a:g}", "cm"),
             ("h/a", "depth over radius", f"{params.h_over_a:.4f}", "–"),
             ("ζ_b / √(η_max/d)", "baffle damping ratio per square root of wave height", f"{miles_gain(params):.4f}",
              "–")]
    return pd.DataFrame(rows, columns=["symbol", "meaning", "value", "unit"])


def frequency_table(params: SystemParams) -> pd.DataFrame:
    """Return the linear sloshing frequency ν_n of every mode (what the mode is, its shape), the coupled
    frequencies ν_a, ν_b of the structure and the first mode, and a row per internal resonance (its ratio)."""
    lin = linear_frequencies(params)
    names = mode_names(params)
    rows = [(f"ν{i + 1}", mode_label(name, mode), nu) for i, (name, mode, nu) in
            enumerate(zip(names, params.modes, lin.nu))]
    pair = f"X, {names[params.modes.index((1, 1, 'cos'))]}"
    rows += [("ν_a", f"coupled ({pair}), lower", lin.nu_a), ("ν_b", f"coupled ({pair}), upper", lin.nu_b),
             ("1/√(1+μ)", "structure with frozen liquid", lin.nu_structure)]
    rows += [("ν({}, {}, {})/ν1".format(*r.mode), f"near {r.near}:1, an internal resonance the nm ordering assumes away",
              r.ratio) for r in internal_resonances(params)]
    return pd.DataFrame(rows, columns=["symbol", "meaning", "value"])


def _nonzero(tensor: np.ndarray, symbol: str, symmetric_pairs: tuple[tuple[int, int], ...], names: tuple[str, ...]):
    """Yield ``(symbol[indices], value)`` for nonzero entries, one per class of the given index symmetries, the
    indices named by the modes' coordinates ``names``."""
    for idx in itertools.product(range(tensor.shape[0]), repeat=tensor.ndim):
        if any(idx[i] > idx[j] for i, j in symmetric_pairs) or tensor[idx] == 0.0:
            continue
        yield f"{symbol}[{', '.join(names[i] for i in idx)}]", float(tensor[idx])


def coefficient_table(params: SystemParams) -> pd.DataFrame:
    """Return the nonzero entries (those the truncation keeps) of M1 (a ≤ b) and M2 (a ≤ b, j ≤ l), nondimensional.

    ``𝕄(q) = M0 + M1[a, b, j] q_j + M2[a, b, j, l] q_j q_l`` is the sloshing mass matrix.
    """
    c = slosh_coefficients(params)  # already truncated
    names = mode_names(params)
    rows = list(_nonzero(c.M1, "M1", ((0, 1),), names)) + list(_nonzero(c.M2, "M2", ((0, 1), (2, 3)), names))
    return pd.DataFrame(rows, columns=["entry", "value"])


def model_summary(params: SystemParams) -> ModelSummary:
    """Return the :class:`ModelSummary` of ``params``."""
    return ModelSummary(params, parameter_table(params), frequency_table(params), coefficient_table(params))

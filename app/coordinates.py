"""The coordinates of a mode set's model: their names, which mode each is, which are nonplanar.

A mode set is a name of :data:`slosh_core.params.MODE_SETS`. Its model's coordinates are ``build_model``'s
``dof_names``: the structure's X (the dashboard keeps Y ≡ 0), then one per mode, in the set's order. No Panel
import.
"""

from __future__ import annotations

from slosh_core.params import DEFAULT_MODES, MODE_SETS, Mode

from .labels import is_planar

DEFAULT_MODE_SET = next(name for name, modes in MODE_SETS.items() if modes == DEFAULT_MODES)
"""The mode set a page starts with: the paper's modes, slosh_core's default."""

STRUCTURE_DOF = ("X",)
"""The structure's coordinates in the dashboard's models (Y ≡ 0: the 6-DOF variant and its larger mode sets)."""


def mode_set_label(name: str) -> str:
    """Return how the page names mode set ``name``: ``"paper's 5 modes"``, ``'8 modes'`` …"""
    modes = MODE_SETS[name]
    return f"paper's {len(modes)} modes" if modes == DEFAULT_MODES else f"{len(modes)} modes"


def dof_names_of(mode_set: str) -> tuple[str, ...]:
    """Return the coordinates of the model of ``mode_set`` as ``build_model`` names them: X, then q1 … one per
    mode in the set's order (a test checks the two agree; building the model itself takes seconds for 12 modes)."""
    return (*STRUCTURE_DOF, *(f"q{i}" for i in range(1, len(MODE_SETS[mode_set]) + 1)))


def mode_coordinates(dof_names: tuple[str, ...], modes: tuple[Mode, ...]) -> dict[str, Mode]:
    """Return ``{coordinate: mode}`` of a model's sloshing modes: its last ``len(modes)`` coordinates, in order."""
    return dict(zip(dof_names[len(dof_names) - len(modes):], modes))


def nonplanar_coordinates(dof_names: tuple[str, ...], modes: tuple[Mode, ...]) -> tuple[str, ...]:
    """Return the coordinates of the nonplanar (sin) modes: those that swirling motion excites."""
    return tuple(name for name, mode in mode_coordinates(dof_names, modes).items() if not is_planar(mode))

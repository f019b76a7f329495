"""Static figures (PNG through matplotlib's Agg backend) for the reproduction report.

Plotting only: every number comes from the result objects passed in. matplotlib is imported lazily so
that the solver never needs it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

COORDINATE_LABELS = {"X": "X/d", "Y": "Y/d", "q1": "q1/d", "q2": "q2/d", "q3": "q3/d", "q4": "q4/d", "q5": "q5/d",
                     "eta": "η(a,0)/d"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_time_histories(result, path: Path, title: str) -> Path:
    """Write the time histories of all coordinates and of η(a, 0) of a SimulationResult to ``path`` (PNG)."""
    plt = _pyplot()
    names = list(result.dof_names) + ["eta"]
    fig, axes = plt.subplots(len(names), 1, figsize=(7.5, 1.35 * len(names)), sharex=True)
    for ax, name in zip(axes, names):
        y = result.eta if name == "eta" else result.coordinate(name)
        ax.plot(result.t, y, lw=0.6, color="tab:blue")
        ax.set_ylabel(COORDINATE_LABELS.get(name, name), fontsize=8)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("t √(k/M)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def save_phase_portraits(curves: list[tuple[str, np.ndarray, np.ndarray]], path: Path, title: str,
                         xlabel: str, ylabel: str) -> Path:
    """Write phase-plane curves ``(label, q, qdot)`` into one PNG panel."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4.2, 3.6))
    for label, q, v in curves:
        ax.plot(q, v, lw=0.6, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    if len(curves) > 1:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def save_curves(panels: list[tuple[str, list[tuple[str, np.ndarray, np.ndarray, dict]]]], path: Path, title: str,
                xlabel: str) -> Path:
    """Write stacked panels ``(ylabel, [(label, x, y, style), ...])`` sharing the x axis into one PNG."""
    plt = _pyplot()
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.0, 2.3 * len(panels)), sharex=True, squeeze=False)
    for ax, (ylabel, lines) in zip(axes[:, 0], panels):
        for label, x, y, style in lines:
            ax.plot(x, y, label=label, **({"lw": 1.0} | style))
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        if any(lbl for lbl, *_ in lines):
            ax.legend(fontsize=6, ncol=2)
    axes[-1, 0].set_xlabel(xlabel)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def save_map(x: np.ndarray, y: np.ndarray, z: np.ndarray, path: Path, title: str, xlabel: str, ylabel: str,
             marks: tuple[np.ndarray, np.ndarray] | None = None) -> Path:
    """Write a colour map ``z[len(y), len(x)]`` with optional marker points ``marks = (xs, ys)``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4.8, 3.8))
    mesh = ax.pcolormesh(x, y, z, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax)
    if marks is not None:
        ax.plot(marks[0], marks[1], "w*", ms=8, label="optimum per depth")
        ax.legend(fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def save_parameter_plane(curves: list[tuple[str, np.ndarray, np.ndarray, dict]], path: Path, title: str,
                         xlabel: str, ylabel: str) -> Path:
    """Write curves ``(label, x, y, style)`` in a parameter plane (legend below the axes) to ``path``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for label, x, y, style in curves:
        ax.plot(x, y, label=label, **({"lw": 1.2} | style))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14))
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path

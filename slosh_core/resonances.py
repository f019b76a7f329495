"""Internal resonances that the Narimanov–Moiseev ordering assumes away (docs/model.md §8.1), and their warning.

The ordering of :func:`~slosh_core.coefficients.mode_order` holds when the modes driven by the primary pair
respond off resonance. Products of primary modes (frequency ``ω1`` of mode ``(1, 1, cos)``) drive

- the modes of order 2 (``m = 0, 2``) at ``2 ω1`` (and at zero frequency): a mode with ``ω_j ≈ 2 ω1`` is a
  2:1 internal resonance;
- the modes ``m = 1, 3`` of order 3 at ``ω1`` and ``3 ω1`` (cubic products hold the azimuthal orders 1 and
  3 only): a mode with ``ω_j ≈ 3 ω1`` is a 3:1 internal resonance.

A 1:1 ratio cannot occur: ``ω² = g k tanh(k h) (1 + (k a)²/B0)`` grows with the wave number and ``(1, 1)``
has the smallest one, so every other mode has ``ω_j/ω1 ≥ √(j'_{2,1}/j'_{1,1}) ≈ 1.29``. Near-equal
frequencies of two non-primary modes change nothing either: they share no term of ``L`` up to ``ε⁴``.
Frequencies are the uncoupled natural ones ``ν_n = √(K_nn/𝕄⁰_nn)`` (with capillarity).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from .coefficients import DRIVEN_ORDER, REMOTE_ORDER, mode_order, slosh_coefficients
from .params import Mode, SystemParams

RESONANCE_TOLERANCE = 0.02
"""Default relative distance ``|ω_j/(p ω1) − 1|`` below which a ratio counts as near ``p``."""

ASSUMED_RATIOS: dict[int, tuple[int, frozenset[int]]] = {
    DRIVEN_ORDER: (2, frozenset({0, 2})),
    REMOTE_ORDER: (3, frozenset({1, 3})),
}
"""Per mode order: the integer ratio to ``ω1`` that the ordering assumes away and the azimuthal numbers
``m`` that the primary modes drive at that harmonic."""


class SloshWarning(UserWarning):
    """A result of slosh that holds with a caveat (its message says which and why)."""


@dataclass(frozen=True)
class InternalResonance:
    """Mode ``mode`` has ``ratio = ω_mode/ω1`` within the tolerance of the integer ``near``."""

    mode: Mode
    ratio: float
    near: int

    def message(self) -> str:
        """Return the one-line warning text, with the ratio."""
        name = "({}, {}, {})".format(*self.mode)
        return (f"internal resonance: ω{name}/ω(1, 1) = {self.ratio:.4f}, near {self.near}:1; the "
                f"Narimanov–Moiseev ordering assumes mode {name} off resonance (docs/model.md §8.1)")


def internal_resonances(params: SystemParams, tol: float = RESONANCE_TOLERANCE) -> tuple[InternalResonance, ...]:
    """Return the modes of ``params`` whose frequency ratio to ``ω1`` is within ``tol`` (relative) of the
    integer ratio that their order assumes away (:data:`ASSUMED_RATIOS`), in mode order."""
    c = slosh_coefficients(params)
    omega1 = c.nu[c.modes.index((1, 1, "cos"))]
    found = []
    for mode, omega in zip(c.modes, c.nu):
        near, families = ASSUMED_RATIOS.get(mode_order(mode), (0, frozenset()))
        ratio = float(omega / omega1)
        if mode[0] in families and abs(ratio / near - 1) <= tol:
            found.append(InternalResonance(mode, ratio, near))
    return tuple(found)


def warn_internal_resonances(params: SystemParams) -> None:
    """Issue one :class:`SloshWarning` per internal resonance of ``params`` (:func:`internal_resonances`)."""
    for resonance in internal_resonances(params):
        warnings.warn(resonance.message(), SloshWarning, stacklevel=3)

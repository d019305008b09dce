"""Linear gains of the transverse dynamics: from the user's k's or from desired poles."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class GainError(ValueError):
    """The gains do not make the transverse dynamics stable (Hurwitz)."""


def characteristic_roots(gains: Sequence[float]) -> np.ndarray:
    """Roots of ``s^r + k_r s^(r-1) + ... + k_1`` for ``gains = (k_1, ..., k_r)``."""
    return np.roots([1.0, *reversed([float(k) for k in gains])])


def check_hurwitz(gains: Sequence[float], *, relative_degree: int) -> tuple[float, ...]:
    """Validate ``gains = (k_1, ..., k_r)`` (thesis order: k_1 multiplies alpha).

    Raises:
      GainError: wrong count, or a closed-loop root with nonnegative real part.
    """
    if isinstance(gains, str):
        raise GainError(f"gains must be a sequence of numbers, got the string {gains!r}")
    gains = tuple(float(k) for k in gains)
    if len(gains) != relative_degree:
        raise GainError(
            f"{len(gains)} gains given; the transverse dynamics have relative degree {relative_degree}, "
            f"so give {relative_degree} (k_1 multiplies alpha, k_{relative_degree} its highest derivative)"
        )
    if not np.all(np.isfinite(gains)):
        raise GainError(f"gains {list(gains)} must be finite numbers")
    roots = characteristic_roots(gains)
    if np.max(roots.real) >= 0:
        raise GainError(
            f"gains {list(gains)} are not Hurwitz: closed-loop roots {np.round(roots, 4).tolist()}; "
            "every root needs a negative real part (for r = 3: all k > 0 and k_2 k_3 > k_1)"
        )
    return gains


def gains_from_poles(poles: Sequence[complex]) -> tuple[float, ...]:
    """``(k_1, ..., k_r)`` placing the transverse dynamics' roots at ``poles``.

    Complex poles must come in conjugate pairs; all need negative real parts.
    """
    poles = np.asarray(poles, dtype=complex).reshape(-1)
    if len(poles) == 0 or not np.all(np.isfinite(poles)):
        raise GainError(f"poles must be a non-empty sequence of finite numbers, got {poles.tolist()}")
    if np.any(poles.real >= 0):
        raise GainError(f"poles {poles.tolist()} must all have negative real parts")
    coefficients = np.poly(poles)
    if np.max(np.abs(coefficients.imag)) > 1e-9 * np.max(np.abs(coefficients)):
        raise GainError(f"complex poles must come in conjugate pairs, got {poles.tolist()}")
    return tuple(float(c) for c in reversed(coefficients.real[1:]))

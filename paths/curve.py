"""The curve interface that projection is written against, and the samples of its cold search.

:mod:`paths.projection` finds closest points on any object that offers :class:`Curve`;
:class:`paths.path.Path` is the one implementation. This module imports nothing from the
rest of the package, so projection and the implicit functions depend on it and not on
:mod:`paths.path` (which imports them).

Conventions: the parameter ``u`` is the curve's own, piecewise over segments ``0 .. n - 1``
whose ends are :attr:`Curve.breaks`; segment ``i`` holds ``[breaks[i], breaks[i + 1])``, the
last one an open curve's end too. Positions are in m, derivatives in ``u`` in m per unit of
``u`` to the power of their order.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np
    from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Samples:
    """Points evenly spaced in arc length, for the cold search and for polylines.

    Attributes:
      s, u, segment: (k,) arc length (m), parameter and segment of each sample.
      xy: (k, 2) positions, m.
      max_spacing: the largest distance between neighbouring samples, m.
    """

    s: np.ndarray
    u: np.ndarray
    segment: np.ndarray
    xy: np.ndarray
    max_spacing: float

    @functools.cached_property
    def tree(self) -> cKDTree:
        """scipy's KD-tree on :attr:`xy`, built when a search first needs it (scipy is imported then)."""
        from scipy.spatial import cKDTree

        return cKDTree(self.xy)


class Curve(Protocol):
    """A plane curve parametrised segment-wise by ``u``: what closest-point projection needs."""

    @property
    def breaks(self) -> np.ndarray:
        """(n + 1,) increasing segment ends in ``u``."""
        ...

    @property
    def breaks_list(self) -> list[float]:
        """:attr:`breaks` as Python floats (scalar code indexes them one at a time)."""
        ...

    @property
    def closed(self) -> bool:
        """Whether the curve is a loop (``u`` then wraps with :attr:`period`)."""
        ...

    @property
    def period(self) -> float:
        """``breaks[-1] - breaks[0]``: the span of ``u``."""
        ...

    @property
    def length(self) -> float:
        """Arc length of the whole curve, m."""
        ...

    @property
    def tube_radius(self) -> float:
        """Radius (m) of the tube in which every point has one closest point on the curve."""
        ...

    @property
    def samples(self) -> Samples:
        """Points evenly spaced in arc length, with a KD-tree on them (the cold search's candidates)."""
        ...

    def eval2(self, u: float, segment: int) -> tuple[float, float, float, float, float, float]:
        """``(x, y, x', y', x'', y'')`` at ``u`` in ``segment``: position (m) and its first and
        second derivatives in ``u``, as Python floats (projection's hot path)."""
        ...

    def eval2_at(self, u: float) -> tuple[float, float, float, float, float, float]:
        """:meth:`eval2` at any ``u`` (wrapped on a loop), finding its segment."""
        ...

    def eval2_many(self, u: np.ndarray, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m) and its first and second derivatives in ``u`` at ``u`` (k,) in segments
        ``segment`` (k,): three (k, 2) arrays."""
        ...

    def segment_of(self, u: np.ndarray) -> np.ndarray:
        """The segments holding parameters ``u`` (...), by binary search, clamped to the segments."""
        ...

    def segment_near(self, u: np.ndarray, segment: np.ndarray) -> np.ndarray:
        """The segments holding ``u`` (k,), found by walking from ``segment`` (k,): O(1) a query
        when the parameter moved little since ``segment`` was right."""
        ...

    def wrap_u(self, u: np.ndarray) -> np.ndarray:
        """Parameters ``u`` (...) onto the curve: on a loop into [start, end), else clipped to
        [start, end]."""
        ...

    def s_at(self, u: float, segment: int | None = None) -> float:
        """Arc length (m) at one parameter value: in [0, length) on a closed curve."""
        ...

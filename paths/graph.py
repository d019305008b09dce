"""The thesis's graph splines (eq. 4.8): ``y2 = p_i(y1)`` on knot intervals ``[K_i, K_i+1)``.

Each ``p_i`` is a polynomial in ``y1 - K_i``; the spline is C^(degree-1) at the
knots (degree 4: C^3, bumpless switching of a relative-degree-3 law). Besides the
signed distance, the path offers the thesis's own implicit function
``"graph"``: ``alpha_i(y) = y2 - sum_j a_j^i (y1 - K_i)^j``, the exact polynomial of
the knot interval holding ``y1``, with ``j`` from 0 (eq. 4.9 prints ``j = 1``,
dropping the offset ``a_0^i``).
"""

from __future__ import annotations

import numpy as np

from paths.implicit import graph_jet
from paths.polynomial import PolynomialPath, from_bspline


class GraphSpline(PolynomialPath):
    """A graph spline travelled in the direction of increasing ``y1``.

    Args:
      knots: (n + 1,) increasing knots ``K_0 .. K_n`` in ``y1``, m.
      coefficients: (n, degree + 1) with ``coefficients[i, j] = a_j^i`` (ascending powers,
        as in eq. 4.8).
    """

    implicit_kinds = ("distance", "graph")

    def __init__(self, knots: np.ndarray, coefficients: np.ndarray, *, name: str = "graph-spline") -> None:
        knots = np.asarray(knots, dtype=float)
        a = np.asarray(coefficients, dtype=float)
        if a.ndim != 2 or a.shape[0] != len(knots) - 1:
            raise ValueError("coefficients must have shape (len(knots) - 1, degree + 1)")
        degree = max(a.shape[1] - 1, 1)
        xy = np.zeros((len(a), degree + 1, 2))
        xy[:, -2, 0] = 1.0  # y1 = K_i + (y1 - K_i)
        xy[:, -1, 0] = knots[:-1]
        xy[:, degree + 1 - a.shape[1] :, 1] = a[:, ::-1]
        self.knots = knots
        self.graph_coefficients = a
        self._knot_list = knots.tolist()
        self._descending = [row[::-1].tolist() for row in a]
        super().__init__(knots, xy, closed=False, name=name)

    @classmethod
    def fit(
        cls, y1: np.ndarray, y2: np.ndarray, *, knots: int, degree: int = 4, name: str = "graph-spline"
    ) -> GraphSpline:
        """Least-squares graph spline with ``knots`` evenly spaced knots over the data's ``y1`` range.

        ``y1`` must increase (the path must be a graph over ``y1``).
        """
        from scipy.interpolate import make_lsq_spline

        y1, y2 = np.asarray(y1, dtype=float), np.asarray(y2, dtype=float)
        if not np.all(np.diff(y1) > 0):
            raise ValueError(f"graph spline {name!r}: y1 must increase along the data (the path must be a graph)")
        if knots < 2:
            raise ValueError("a graph spline needs at least 2 knots")
        interior = np.linspace(y1[0], y1[-1], knots)[1:-1]
        t = np.concatenate([[y1[0]] * (degree + 1), interior, [y1[-1]] * (degree + 1)])
        spline = make_lsq_spline(y1, np.stack([y1, y2], axis=1), t, degree)
        pieces = from_bspline(spline, closed=False, name=name, start=y1[0], stop=y1[-1])
        # The y1 component of the fit is y1 itself; keep the y2 polynomials, ascending.
        return cls(pieces.breaks, pieces.coefficients[:, ::-1, 1], name=name)

    def _kind_jet(self, y1: float, y2: float, kind: str) -> tuple[list[float], bool, int]:
        """alpha_i = y2 - p_i(y1): the polynomial of the knot interval holding y1 (bumpless
        switching: the spline is C^3, so the jet is continuous across knots)."""
        i = int(self.segment_of(np.array(y1)))
        t = y1 - self._knot_list[i]
        p = d1 = d2 = d3 = 0.0
        for a in self._descending[i]:  # Horner, carrying three derivatives
            d3 = d3 * t + d2
            d2 = d2 * t + d1
            d1 = d1 * t + p
            p = p * t + a
        valid = self._knot_list[0] <= y1 <= self._knot_list[-1]
        return graph_jet(y2, p, d1, 2.0 * d2, 6.0 * d3), valid, i

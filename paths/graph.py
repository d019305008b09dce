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
from scipy.interpolate import make_lsq_spline

from paths.path import Implicit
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
        super().__init__(knots, xy, closed=False, name=name)

    @classmethod
    def fit(
        cls, y1: np.ndarray, y2: np.ndarray, *, knots: int, degree: int = 4, name: str = "graph-spline"
    ) -> GraphSpline:
        """Least-squares graph spline with ``knots`` evenly spaced knots over the data's ``y1`` range.

        ``y1`` must increase (the path must be a graph over ``y1``).
        """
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

    def implicit(self, y: np.ndarray, *, kind: str = "distance", hint=None) -> Implicit:
        if kind != "graph":
            return super().implicit(y, kind=kind, hint=hint)
        y1, y2 = float(y[0]), float(y[1])
        i = int(self._segment_of(np.array(y1)))
        t = y1 - self.knots[i]
        c = self.graph_coefficients[i]
        powers = np.arange(len(c))
        p = [sum(c[j] * _falling(j, m) * t ** (j - m) for j in powers if j >= m) for m in range(4)]
        hess = np.zeros((2, 2))
        hess[0, 0] = -p[2]
        third = np.zeros((2, 2, 2))
        third[0, 0, 0] = -p[3]
        return Implicit(
            value=y2 - p[0],
            grad=np.array([-p[1], 1.0]),
            hess=hess,
            third=third,
            valid=bool(self.knots[0] <= y1 <= self.knots[-1]),
            segment=i,
        )


def _falling(j: int, m: int) -> float:
    """j (j - 1) ... (j - m + 1)."""
    out = 1.0
    for r in range(m):
        out *= j - r
    return out

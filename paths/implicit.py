"""Implicit functions gamma(y) of a path (zero on it) and their partials up to 3rd order.

A *jet* is the flat list ``[g, g_1, g_2, g_11, g_12, g_22, g_111, g_112, g_122, g_222]``
(``g_12`` = d^2 gamma / dy1 dy2), the order the sympy-derived controllers take. The
signed distance's jet follows from the closest point's Frenet data (notes on the
signed distance): with ``c = 1 - kappa d`` and ``q = kappa / c``,
grad d = N, Hess d = -q T T^T,
d^3 d / dy_i dy_j dy_k = -(grad q)_k T_i T_j - (q kappa / c)(N_i T_j + T_i N_j) T_k,
grad q = (kappa' / c^3) T + (kappa^2 / c^2) N. It is computed here in scalar
arithmetic, because a controller needs it at every step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from paths.projection import Projection

#: (i, j, k) of each third partial in a jet, after the value, gradient and Hessian.
THIRD_INDEX = ((0, 0, 0), (0, 0, 1), (0, 1, 1), (1, 1, 1))


@dataclass(frozen=True)
class Implicit:
    """An implicit function of the path and its partials at one point.

    Attributes:
      value: gamma(y). For the signed distance, m (left positive).
      grad: (2,) first partials. hess: (2, 2) second. third: (2, 2, 2) third.
      valid: gamma is smooth here (inside the tube; in a graph path's domain).
      segment: the segment whose expression was used (graph paths switch per knot interval).
      projection: the closest point, for the signed distance; else ``None``.
    """

    value: float
    grad: np.ndarray
    hess: np.ndarray
    third: np.ndarray
    valid: bool
    segment: int
    projection: Projection | None = None

    @classmethod
    def from_jet(cls, jet: list[float], *, valid: bool, segment: int, projection: Projection | None = None):
        """Arrays from a flat jet (see the module docstring)."""
        g, g1, g2, g11, g12, g22, *rest = jet
        third = np.zeros((2, 2, 2))
        for value, index in zip(rest, THIRD_INDEX):
            for perm in {
                index,
                index[::-1],
                (index[1], index[0], index[2]),
                (index[0], index[2], index[1]),
                (index[2], index[0], index[1]),
                (index[1], index[2], index[0]),
            }:
                third[perm] = value
        return cls(
            value=g,
            grad=np.array([g1, g2]),
            hess=np.array([[g11, g12], [g12, g22]]),
            third=third,
            valid=valid,
            segment=segment,
            projection=projection,
        )


def distance_jet(tangent: tuple[float, float], kappa: float, dkappa: float, d: float) -> list[float]:
    """Jet of the signed distance ``d`` at a point whose foot has unit tangent ``T``,
    curvature ``kappa`` (1/m) and ``dkappa = d kappa / ds`` (1/m^2)."""
    tx, ty = tangent
    nx, ny = -ty, tx
    c = 1.0 - kappa * d
    q = kappa / c
    a = dkappa / c**3  # grad q = a T + b N
    b = kappa * kappa / (c * c)
    gq = (a * tx + b * nx, a * ty + b * ny)
    w = q * kappa / c
    t = (tx, ty)
    n = (nx, ny)
    third = [-gq[k] * t[i] * t[j] - w * (n[i] * t[j] + t[i] * n[j]) * t[k] for i, j, k in THIRD_INDEX]
    return [d, nx, ny, -q * tx * tx, -q * tx * ty, -q * ty * ty, *third]


def graph_jet(y2: float, p: float, dp: float, ddp: float, dddp: float) -> list[float]:
    """Jet of ``gamma = y2 - p(y1)`` given ``p`` and its derivatives at ``y1``."""
    return [y2 - p, -dp, 1.0, -ddp, 0.0, 0.0, -dddp, 0.0, 0.0, 0.0]

"""Systems for :func:`controllers.analysis.analyze`: a vehicle with a concrete path, and the
thesis's Chapter 3 examples."""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from controllers.analysis import System
from controllers.synthesis import Y1, Y2
from models import Vehicle


def vehicle_system(vehicle: Vehicle, gamma: sp.Expr, x0: Sequence[float], *, name: str | None = None) -> System:
    """``vehicle`` with the path constraint ``gamma(Y1, Y2) = 0``, parameters substituted."""
    sym = vehicle.symbolic()
    values = {sym.params[k]: v for k, v in vehicle.params.items()}
    alpha = gamma.subs({Y1: sym.h[0], Y2: sym.h[1]}, simultaneous=True).subs(values)
    return System(
        name=name or vehicle.name,
        x=sym.x,
        f=sym.f.subs(values),
        g=sym.g.subs(values),
        constraints=(alpha,),
        x0=tuple(float(v) for v in x0),
    )


def example_3_1_1() -> System:
    """f = (3, 6 x1 + x3, 0), g = e3, y = (x1, x2), path y2 = (y1 + 1)^2 (eq. 3.6)."""
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    f = sp.Matrix([3, 6 * x[0] + x[2], 0])
    g = sp.Matrix([0, 0, 1])
    return System("example 3.1.1", x, f, g, (x[1] - (x[0] + 1) ** 2,), (0.0, 1.0, 2.0))


def example_3_5_1() -> System:
    """x1' = x3 + x1 u, x2' = 1, x3' = u; y = (x1, x2); path y1 = 0 (eq. 3.15)."""
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    f = sp.Matrix([x[2], 1, 0])
    g = sp.Matrix([x[0], 0, 1])
    return System("example 3.5.1", x, f, g, (x[0],), (0.0, 0.0, 0.0))


def example_3_5_2() -> System:
    """Eq. 3.17 with y = (x1, x2, x4) and the path y1 = y3 = 0 (two constraints, p = 3)."""
    x = sp.Matrix(sp.symbols("x1:5", real=True))
    f = sp.Matrix([x[2], 1, 0, x[0]])
    g = sp.Matrix([x[0], 0, 1, x[3]])
    return System("example 3.5.2", x, f, g, (x[0], x[3]), (0.0, 0.0, 0.0, 0.0))

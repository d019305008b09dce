"""What a model predictive controller predicts with, in CasADi's symbolic form: the vehicle's twin and the path.

The dynamics are the sympy twin's ``f + g u`` and output ``h`` translated node by node into CasADi
expressions (:func:`to_casadi`), so the controller predicts with the single source of truth and
never with a retyped model; the speed parameter stays a symbol (a measured speed can be given at
each solve). The path enters as B-spline interpolants of its position and unit tangent against arc
length, sampled finely enough from the path's own C^3 spline that CasADi can differentiate them
twice (IPOPT's exact Hessian).

CasADi is an extra (``pip install 'tflsim[mpc]'``): :func:`casadi_module` imports it or says so.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.base import MissingExtraError
from models import Vehicle
from paths import Path

#: The extra that brings CasADi.
EXTRA = "mpc"


def casadi_module() -> Any:
    """The ``casadi`` module.

    Raises:
      MissingExtraError: CasADi is not installed (the message names the extra).
    """
    try:
        import casadi
    except ImportError:
        raise MissingExtraError(
            f"model predictive control needs CasADi, which is not installed: pip install 'tflsim[{EXTRA}]'"
        ) from None
    return casadi


def to_casadi(expr: Any, symbols: Mapping[Any, Any]) -> Any:
    """The sympy expression ``expr`` as a CasADi expression.

    Args:
      expr: a sympy expression in the keys of ``symbols``.
      symbols: sympy symbol -> CasADi expression (``SX``/``MX``) or number standing for it.

    Raises:
      ValueError: a symbol not in ``symbols``, or a function CasADi has no counterpart for.
    """
    import sympy as sp

    ca = casadi_module()
    functions = {
        sp.sin: ca.sin,
        sp.cos: ca.cos,
        sp.tan: ca.tan,
        sp.asin: ca.asin,
        sp.acos: ca.acos,
        sp.atan: ca.atan,
        sp.sinh: ca.sinh,
        sp.cosh: ca.cosh,
        sp.tanh: ca.tanh,
        sp.exp: ca.exp,
        sp.log: ca.log,
        sp.Abs: ca.fabs,
        sp.sign: ca.sign,
    }

    def convert(node: Any) -> Any:
        if node.is_Symbol:
            if node not in symbols:
                raise ValueError(f"symbol {node} of {expr} has no CasADi counterpart (known: {list(symbols)})")
            return symbols[node]
        if node.is_Number or node in (sp.pi, sp.E):
            return float(node)
        args = [convert(a) for a in node.args]
        if node.is_Add:
            total = args[0]
            for a in args[1:]:
                total = total + a
            return total
        if node.is_Mul:
            product = args[0]
            for a in args[1:]:
                product = product * a
            return product
        if node.is_Pow:
            base, exponent = args
            if node.exp == sp.Rational(1, 2):
                return ca.sqrt(base)
            if node.exp.is_Integer and int(node.exp) == -1:
                return 1 / base
            return base**exponent
        if isinstance(node, sp.atan2):
            return ca.atan2(*args)
        if node.func in functions:
            return functions[node.func](*args)
        raise ValueError(f"{node.func.__name__} in {expr} has no CasADi counterpart: extend to_casadi")

    return convert(sp.sympify(expr))


@dataclass(frozen=True)
class PredictionModel:
    """The vehicle's twin as CasADi functions of the state ``x`` (n,), input ``u`` and speed ``v``.

    Attributes:
      xdot: ``(x, u, v) -> f(x) + g(x) u`` (n,), the state's rate.
      output: ``(x, v) -> h(x)`` (2,), m.
      output_rate: ``(x, v) -> dh/dx f(x)`` (2,), m/s: the output's velocity at zero input.
      n: state dimension. speed_name: the twin's speed parameter (held at each solve's ``v``).
    """

    xdot: Any
    output: Any
    output_rate: Any
    n: int
    speed_name: str

    @classmethod
    def of(cls, vehicle: Vehicle) -> PredictionModel:
        """The prediction model of ``vehicle`` (its parameters fixed, but for the speed)."""
        ca = casadi_module()
        speed_name = vehicle.spec.speed_parameter
        if speed_name is None:
            raise ValueError(f"{vehicle.name}: model predictive control needs one speed parameter (a servo target)")
        sym = vehicle.symbolic()
        x, u, v = ca.SX.sym("x", vehicle.n), ca.SX.sym("u"), ca.SX.sym("v")
        symbols: dict[Any, Any] = {s: x[i] for i, s in enumerate(sym.x)}
        symbols[sym.u] = u
        for name, symbol in sym.params.items():
            symbols[symbol] = v if name == speed_name else float(vehicle.params[name])
        rate = sym.f + sym.g * sym.u
        jacobian = sym.h.jacobian(sym.x)
        drift = jacobian * sym.f
        xdot = ca.vertcat(*[to_casadi(e, symbols) for e in rate])
        h = ca.vertcat(*[to_casadi(e, symbols) for e in sym.h])
        h_rate = ca.vertcat(*[to_casadi(e, symbols) for e in drift])
        return cls(
            xdot=ca.Function("xdot", [x, u, v], [xdot], ["x", "u", "v"], ["xdot"]),
            output=ca.Function("output", [x, v], [h], ["x", "v"], ["y"]),
            output_rate=ca.Function("output_rate", [x, v], [h_rate], ["x", "v"], ["y_rate"]),
            n=vehicle.n,
            speed_name=speed_name,
        )


@dataclass(frozen=True)
class PathGeometry:
    """The path's point and unit tangent as CasADi functions of the arc length ``s`` (m).

    A closed path's functions cover two laps, ``[0, 2 length]`` (a horizon that starts in the first
    lap may run into the second); an open path's, ``[0, length]``.

    Attributes:
      frame: ``s -> (point (2,), tangent (2,))``.
      s_max: the largest arc length covered, m.
      spacing: the samples' spacing, m.
    """

    frame: Any
    s_max: float
    spacing: float

    @classmethod
    def of(cls, path: Path, *, samples_per_radius: float = 20.0, max_samples: int = 200_000) -> PathGeometry:
        """Interpolants of ``path`` sampled ``samples_per_radius`` times per smallest radius of curvature
        (the tangent turns by at most 1/``samples_per_radius`` rad between samples), at most
        ``max_samples`` samples."""
        ca = casadi_module()
        s_max = 2 * path.length if path.closed else path.length
        radius = 1 / path.max_curvature if path.max_curvature > 0 else path.length
        count = int(min(max_samples, max(64, math.ceil(s_max / radius * samples_per_radius)))) + 1
        s = np.linspace(0.0, s_max, count)
        frames = path.frenet(np.mod(s, path.length) if path.closed else s)
        point, tangent = np.asarray(frames["point"]).reshape(-1, 2), np.asarray(frames["T"]).reshape(-1, 2)
        grid = [s.tolist()]
        table = np.column_stack([point, tangent])  # (count, 4)
        # CasADi's interpolant takes the values of a vector-valued function flattened point-major.
        spline = ca.interpolant("path_frame", "bspline", grid, table.reshape(-1).tolist())
        arc = ca.SX.sym("s")
        values = spline(arc)
        frame = ca.Function("frame", [arc], [values[:2], values[2:]], ["s"], ["point", "tangent"])
        return cls(frame=frame, s_max=float(s_max), spacing=float(s[1] - s[0]))

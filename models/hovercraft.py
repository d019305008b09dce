"""Simplified hovercraft, thesis eq. (4.11), reduced from the surface-vessel model (4.10).

State ``x = (x1, x2, x3, x4)``: position (m), heading (rad), yaw rate (rad/s);
input ``u``: yaw torque (N m); output ``y = (x1, x2)``.

The reduction holds surge and sway at ``v`` with the preliminary feedbacks
``u1, u2`` and uses the thesis's choices ``m11 = m22`` and, by default,
``m33 = 1``, ``d33 = 0``; with those defaults :func:`dynamics` is (4.11) exactly.
For other ``m33, d33`` it is the reduced (4.10): ``x4' = (u - d33 x4) / m33``.
:func:`vessel_model` gives the full six-state model for checking the reduction.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

from models.parameters import Parameter
from models.spec import InputVar, StateVar, TypicalManoeuvre, VehicleSpec, VelocityServo

if TYPE_CHECKING:  # sympy is imported where the model is derived
    import sympy as sp


def dynamics(x: sp.Matrix, p: dict[str, sp.Symbol]) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """(4.11) with yaw inertia ``m33`` and yaw damping ``d33`` kept."""
    import sympy as sp

    x1, x2, x3, x4 = x
    v, m33, d33 = p["v"], p["m33"], p["d33"]
    f = sp.Matrix(
        [
            v * sp.cos(x3) - v * sp.sin(x3),
            v * sp.sin(x3) + v * sp.cos(x3),
            x4,
            -d33 / m33 * x4,
        ]
    )
    g = sp.Matrix([0, 0, 0, 1 / m33])
    return f, g, sp.Matrix([x1, x2])


def vessel_model(
    m11: sp.Expr, m22: sp.Expr, m33: sp.Expr, d11: sp.Expr, d22: sp.Expr, d33: sp.Expr
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """The six-state underactuated surface vessel behind (4.10).

    State ``(x1, x2, x3, x4, x5, x6)`` = (position, heading, surge, sway, yaw rate),
    inputs ``(u1, u2, u3)`` = (surge force, sway force, yaw torque). This is the
    standard model of the thesis's reference [39] (Pettersen and Egeland); the
    thesis prints ``x4 x5`` in the surge and sway rows where the Coriolis terms
    are ``x5 x6`` and ``x4 x6``, and ``(m11/m22 - m22/m33) x4 x5`` for
    ``(m11 - m22)/m33 x4 x5`` in the yaw row (F14, F19 in docs/reproduction/discrepancies.md).

    Returns:
      x (6, 1) symbols, drift f (6, 1) and input matrix G (6, 3).
    """
    import sympy as sp

    x = sp.Matrix(sp.symbols("x1:7", real=True))
    _, _, x3, x4, x5, x6 = x
    f = sp.Matrix(
        [
            x4 * sp.cos(x3) - x5 * sp.sin(x3),
            x4 * sp.sin(x3) + x5 * sp.cos(x3),
            x6,
            m22 / m11 * x5 * x6 - d11 / m11 * x4,
            -m11 / m22 * x4 * x6 - d22 / m22 * x5,
            (m11 - m22) / m33 * x4 * x5 - d33 / m33 * x6,
        ]
    )
    G = sp.zeros(6, 3)
    G[3, 0], G[4, 1], G[5, 2] = 1 / m11, 1 / m22, 1 / m33
    return x, f, G


def apply_geometry(mjspec, params: Mapping[str, float]) -> None:
    """Mass ``m11`` (= ``m22``), yaw inertia ``m33`` and yaw damping ``d33``.

    ``d11`` and ``d22`` do not enter: the surge and sway servos stand for the
    preliminary feedbacks, which cancel that damping exactly.
    """
    hull = mjspec.body("hull")
    hull.mass = params["m11"]
    # Roll and pitch are not degrees of freedom; equal values keep the
    # inertia physically valid for any m33.
    hull.inertia = [params["m33"], params["m33"], params["m33"]]
    # MjSpec stores joint damping as polynomial coefficients; the first is linear.
    mjspec.joint("root_yaw").damping = [params["d33"], 0.0, 0.0]


def on_path(params: Mapping[str, float], point: tuple[float, float], heading: float, curvature: float):
    """Gamma*: the velocity (at 45 deg to the hull) along the path, yaw rate = signed path speed
    sqrt(2) v x kappa (4.3.1; for v < 0 the hull runs the path backwards and turns the other way)."""
    return (point[0], point[1], heading - math.pi / 4, math.sqrt(2) * params["v"] * curvature)


HOVERCRAFT = VehicleSpec(
    name="hovercraft",
    title="simplified hovercraft",
    source="thesis eq. (4.11), reduced from (4.10)",
    states=(
        StateVar("x1", "m", "position, x"),
        StateVar("x2", "m", "position, y"),
        StateVar("x3", "rad", "heading (unwrapped)"),
        StateVar("x4", "rad/s", "yaw rate"),
    ),
    input=InputVar("yaw_torque", "N m", "yaw torque on inertia m33", limit_parameter="u_max"),
    parameters=(
        Parameter("v", 10.0, "m/s", "surge and sway speed (path speed is sqrt(2) v)", nonzero=True),
        Parameter("m11", 1.0, "kg", "mass, surge and sway (m11 = m22)", lower=1e-9, lower_open=False),
        Parameter("m33", 1.0, "kg m^2", "yaw inertia", lower=1e-9, lower_open=False),
        Parameter("d11", 0.0, "kg/s", "surge damping (cancelled by u1)", lower=0.0, lower_open=False),
        Parameter("d22", 0.0, "kg/s", "sway damping (cancelled by u2)", lower=0.0, lower_open=False),
        Parameter("d33", 0.0, "kg m^2/s", "yaw damping", lower=0.0, lower_open=False),
        Parameter("u_max", 5.0, "N m", "yaw-torque limit |u|", lower=0.0),
    ),
    dynamics=dynamics,
    mjcf="hovercraft.xml",
    joint_positions={"root_x": "x1", "root_y": "x2", "root_yaw": "x3"},
    rate_states={"x4": "root_yaw"},
    servos=(
        VelocityServo("surge", "v", "surge speed held at v (preliminary feedback u1)"),
        VelocityServo("sway", "v", "sway speed held at v (preliminary feedback u2)"),
    ),
    input_actuator="yaw_torque",
    input_is_servo=False,
    output_site="center",
    apply_geometry=apply_geometry,
    typical_manoeuvre=TypicalManoeuvre(amplitude=0.3, shapes_state=True),
    on_path=on_path,
    analysis_path="circle:radius=100",
)

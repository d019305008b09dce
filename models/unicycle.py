"""Kinematic unicycle at constant speed, thesis eq. (4.1) / (4.4).

State ``x = (x1, x2, x3)``: axle position (m) and heading (rad); input ``u = x3'``
(yaw rate, rad/s); output ``y = (x1, x2)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from models.parameters import Parameter
from models.spec import InputVar, StateVar, TypicalManoeuvre, VehicleSpec, VelocityServo

if TYPE_CHECKING:  # sympy is imported where the model is derived
    import sympy as sp


def dynamics(x: sp.Matrix, p: dict[str, sp.Symbol]) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """(4.1): ``x' = (v cos x3, v sin x3, 0) + (0, 0, 1) u``, ``y = (x1, x2)``."""
    import sympy as sp

    x1, x2, x3 = x
    v = p["v"]
    f = sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), 0])
    g = sp.Matrix([0, 0, 1])
    return f, g, sp.Matrix([x1, x2])


def _no_geometry(spec: object, params: object) -> None:
    """The unicycle's drawing has no parameter-dependent size."""


def on_path(params: Mapping[str, float], point: tuple[float, float], heading: float, curvature: float):
    """Gamma*: at the point, heading along the path (Section 4.1.2)."""
    return (point[0], point[1], heading)


UNICYCLE = VehicleSpec(
    name="unicycle",
    title="kinematic unicycle",
    source="thesis eq. (4.1)",
    states=(
        StateVar("x1", "m", "axle position, x"),
        StateVar("x2", "m", "axle position, y"),
        StateVar("x3", "rad", "heading (unwrapped)"),
    ),
    input=InputVar("yaw_rate", "rad/s", "heading rate x3'", limit_parameter="u_max"),
    parameters=(
        Parameter("v", 1.0, "m/s", "constant forward speed", nonzero=True),
        Parameter("u_max", 5.0, "rad/s", "yaw-rate limit |u|", lower=0.0),
    ),
    dynamics=dynamics,
    mjcf="unicycle.xml",
    joint_positions={"root_x": "x1", "root_y": "x2", "root_yaw": "x3"},
    rate_states={},
    servos=(
        VelocityServo("drive", "v", "forward speed at the axle held at v"),
        VelocityServo("no_slip", None, "lateral speed at the axle held at 0"),
    ),
    input_actuator="yaw_rate",
    input_is_servo=True,
    output_site="axle",
    apply_geometry=_no_geometry,
    typical_manoeuvre=TypicalManoeuvre(amplitude=0.5, shapes_state=False),
    on_path=on_path,
    analysis_path="circle:radius=1",
)

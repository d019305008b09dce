"""Rear-wheel-drive car-like robot (kinematic bicycle) at constant speed, thesis eq. (4.6).

State ``x = (x1, x2, x3, x4)``: rear-axle position (m), heading (rad) and steering
angle (rad); input ``u = x4'`` (steering rate, rad/s); output ``y = (x1, x2)``.
The model is singular at ``|x4| = pi/2``; ``max_steer`` bounds the steering angle
(a joint limit in MuJoCo, a state bound for controllers).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

from models.drawing import scale_drawing
from models.parameters import Parameter
from models.spec import InputVar, StateVar, TypicalManoeuvre, VehicleSpec, VelocityServo

if TYPE_CHECKING:  # sympy is imported where the model is derived
    import sympy as sp


def dynamics(x: sp.Matrix, p: dict[str, sp.Symbol]) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """(4.6): ``x' = (v cos x3, v sin x3, v tan(x4) / l, 0) + (0, 0, 0, 1) u``."""
    import sympy as sp

    x1, x2, x3, x4 = x
    v, l = p["v"], p["l"]
    f = sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), v / l * sp.tan(x4), 0])
    g = sp.Matrix([0, 0, 0, 1])
    return f, g, sp.Matrix([x1, x2])


def apply_geometry(mjspec, params: Mapping[str, float]) -> None:
    """Scale the drawing to the wheelbase and set the steering-angle limit."""
    drawn_wheelbase = mjspec.body("front_axle").pos[0]
    scale_drawing(mjspec, params["l"] / drawn_wheelbase)
    mjspec.joint("steer").range = [-params["max_steer"], params["max_steer"]]


def on_path(params: Mapping[str, float], point: tuple[float, float], heading: float, curvature: float):
    """Gamma*: heading along the path, steering arctan(l kappa) (Section 4.2.1)."""
    return (point[0], point[1], heading, math.atan(params["l"] * curvature))


CAR = VehicleSpec(
    name="car",
    title="rear-wheel-drive car",
    source="thesis eq. (4.6)",
    states=(
        StateVar("x1", "m", "rear-axle position, x"),
        StateVar("x2", "m", "rear-axle position, y"),
        StateVar("x3", "rad", "heading (unwrapped)"),
        StateVar("x4", "rad", "steering angle"),
    ),
    input=InputVar("steer_rate", "rad/s", "steering-angle rate x4'", limit_parameter="u_max"),
    parameters=(
        Parameter("v", 50.0, "m/s", "constant forward speed", nonzero=True),
        # MuJoCo's chassis inertia falls below mjMINVAL under ~1e-5 m and its mass matrix turns
        # singular above ~1e8 m: the range keeps a hundredfold from either.
        Parameter("l", 15.0, "m", "wheelbase", lower=1e-3, upper=1e6, lower_open=False, upper_open=False),
        Parameter("u_max", 5.0, "rad/s", "steering-rate limit |u|", lower=0.0),
        Parameter(
            "max_steer",
            1.4,
            "rad",
            "steering-angle limit |x4| (singular at pi/2)",
            lower=0.0,
            upper=math.pi / 2,
        ),
    ),
    dynamics=dynamics,
    mjcf="car.xml",
    joint_positions={"root_x": "x1", "root_y": "x2", "root_yaw": "x3", "steer": "x4"},
    rate_states={},
    servos=(
        VelocityServo("drive", "v", "forward speed at the rear axle held at v"),
        VelocityServo("rear_no_slip", None, "lateral speed at the rear axle held at 0"),
        VelocityServo("front_no_slip", None, "lateral speed of the steered front axle held at 0"),
    ),
    input_actuator="steer_rate",
    input_is_servo=True,
    output_site="rear_axle",
    apply_geometry=apply_geometry,
    typical_manoeuvre=TypicalManoeuvre(amplitude=0.3, shapes_state=True),
    on_path=on_path,
    analysis_path="circle:radius=100",
    state_bounds={"x4": ("-max_steer", "max_steer")},
)

"""Standard 1-trailer pulled by a unicycle at constant speed, thesis eq. (4.13).

State ``x = (x1, x2, x3, x4)``: tractor-axle position (m), tractor heading (rad),
trailer heading (rad); input ``u = x3'`` (tractor yaw rate, rad/s); output
``y = (x1 - L cos x4, x2 - L sin x4)``, the trailer's axle.

The thesis prints the last row of (4.13) as ``(v/L) sin(x4 - x5)``; the state has
four components, and the trailer's no-slip constraint gives ``sin(x3 - x4)``.
The thesis does not state ``L`` or ``v``. Its point ``x0`` on Gamma* (Section
4.4.2) satisfies ``H0 = L_f H0 = 0`` only for ``L = 10 m`` (both vanish to 1e-8
there, and to no better than 1e-3 for L in [0, 5]); that is the default here.
``v`` cancels from those equations; 5 m/s is this project's choice.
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
    """(4.13), corrected: ``x4' = (v / L) sin(x3 - x4)``."""
    import sympy as sp

    x1, x2, x3, x4 = x
    v, L = p["v"], p["L"]
    f = sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), 0, v / L * sp.sin(x3 - x4)])
    g = sp.Matrix([0, 0, 1, 0])
    return f, g, sp.Matrix([x1 - L * sp.cos(x4), x2 - L * sp.sin(x4)])


def apply_geometry(mjspec, params: Mapping[str, float]) -> None:
    """Scale the drawing so that the trailer axle sits ``L`` behind the hitch."""
    drawn_length = -mjspec.site("trailer_axle").pos[0]
    scale_drawing(mjspec, params["L"] / drawn_length)


def on_path(params: Mapping[str, float], point: tuple[float, float], heading: float, curvature: float):
    """A first guess of Gamma*: the trailer axle at the point, both bodies along the path's direction."""
    L = params["L"]
    return (point[0] + L * math.cos(heading), point[1] + L * math.sin(heading), heading, heading)


TRAILER = VehicleSpec(
    name="trailer",
    title="standard 1-trailer",
    source="thesis eq. (4.13), corrected",
    states=(
        StateVar("x1", "m", "tractor-axle position, x"),
        StateVar("x2", "m", "tractor-axle position, y"),
        StateVar("x3", "rad", "tractor heading (unwrapped)"),
        StateVar("x4", "rad", "trailer heading (unwrapped)"),
    ),
    input=InputVar("yaw_rate", "rad/s", "tractor heading rate x3'", limit_parameter="u_max"),
    parameters=(
        Parameter("v", 5.0, "m/s", "constant tractor speed", nonzero=True),
        # Under ~1e-5 m MuJoCo refuses the scaled drawing (its inertia below mjMINVAL, then its geoms
        # degenerate): the range keeps a hundredfold from it.
        Parameter("L", 10.0, "m", "hitch-to-trailer-axle length", lower=1e-3, lower_open=False),
        Parameter("u_max", 5.0, "rad/s", "tractor yaw-rate limit |u|", lower=0.0),
        # At a right angle the trailer is pushed sideways: past it the rig folds (jackknifes).
        Parameter("max_hitch", math.pi / 2, "rad", "hitch-angle limit |x3 - x4| (jackknife)", lower=0.0, upper=math.pi),
    ),
    dynamics=dynamics,
    mjcf="trailer.xml",
    joint_positions={"root_x": "x1", "root_y": "x2", "root_yaw": "x3", "hitch": "x4 - x3"},
    rate_states={},
    servos=(
        VelocityServo("drive", "v", "tractor forward speed held at v"),
        VelocityServo("tractor_no_slip", None, "lateral speed at the tractor axle held at 0"),
        VelocityServo("trailer_no_slip", None, "lateral speed at the trailer axle held at 0"),
    ),
    input_actuator="yaw_rate",
    input_is_servo=True,
    output_site="trailer_axle",
    apply_geometry=apply_geometry,
    typical_manoeuvre=TypicalManoeuvre(amplitude=0.1, shapes_state=False),
    on_path=on_path,
    analysis_path="sine",
    # Its path constraint has no relative degree on the path (Corollary 3.3.5): the law of Remark 4.4.2.
    approximate_relative_degree=3,
    operating_bounds={"x3 - x4": ("-max_hitch", "max_hitch")},
)

"""What the geometric baselines share: the vehicle's motion and a yaw-rate command turned into ``u``.

Pure pursuit, Stanley, LQR and trajectory tracking decide how fast the direction of
motion of the steered body (the point ``(x1, x2)``: unicycle axle, car rear axle,
hovercraft centre, tractor axle) should turn. :class:`YawRateActuation` turns that
command into the vehicle's single input, read from its symbolic twin: where ``u``
drives the heading ``x3`` directly (unicycle, tractor) it is the yaw rate itself;
where ``u`` drives a state ``z`` that sets the yaw rate through ``f3(x)`` (the car's
steering angle, the hovercraft's yaw rate) it is a servo on ``z``, with ``z_d``
solving ``f3(x; z_d) = yaw rate``. So the baselines get the same input as TFL.
"""

from __future__ import annotations

import math

import numpy as np

from models import Vehicle


class YawRateActuation:
    """Maps a desired turning rate of the motion direction (rad/s) to the input ``u``.

    Args:
      vehicle: the vehicle.
      servo_rate: bandwidth of the inner loop on ``z`` (1/s), where there is one.
    """

    def __init__(self, vehicle: Vehicle, *, servo_rate: float = 10.0) -> None:
        import sympy as sp

        sym = vehicle.symbolic()
        values = {sym.params[k]: v for k, v in vehicle.params.items()}
        f, g = sym.f.subs(values), sym.g.subs(values)
        x = list(sym.x)
        self.servo_rate = servo_rate
        self.direct = g[2] != 0  # u enters the heading rate itself
        position_rate = sp.Matrix(f[:2])
        self._velocity = sp.lambdify([x], list(position_rate), modules="math")
        if self.direct:
            self._heading_rate = sp.lambdify([x], f[2], modules="math")
            self._gain = sp.lambdify([x], g[2], modules="math")
            return
        (z_index,) = [i for i in range(len(x)) if g[i] != 0]
        self.z_index = z_index
        lower, upper = vehicle.state_bounds()
        self._z_bounds = (float(lower[z_index]), float(upper[z_index]))
        self._f3 = sp.lambdify([x], f[2], modules="math")
        self._df3 = sp.lambdify([x], sp.diff(f[2], x[z_index]), modules="math")
        self._fz = sp.lambdify([x], f[z_index], modules="math")
        self._gz = sp.lambdify([x], g[z_index], modules="math")

    def motion(self, x: np.ndarray) -> tuple[float, float, float, float]:
        """(position x, position y, direction of motion (rad), speed (m/s)) of the steered point."""
        vx, vy = self._velocity(list(x))
        return float(x[0]), float(x[1]), math.atan2(vy, vx), math.hypot(vx, vy)

    def input_for(self, x: np.ndarray, yaw_rate: float) -> float:
        """The input that makes the direction of motion turn at ``yaw_rate`` (rad/s)."""
        state = list(x)
        if self.direct:
            return (yaw_rate - self._heading_rate(state)) / self._gain(state)
        z = state[self.z_index]
        target = z
        for _ in range(20):  # Newton on f3(x; z) = yaw rate (the car: v tan(z) / l)
            state[self.z_index] = target
            slope = self._df3(state)
            if slope == 0:
                break
            step = (self._f3(state) - yaw_rate) / slope
            target -= step
            if abs(step) < 1e-12:
                break
        if not math.isfinite(target):
            target = z
        target = min(max(target, self._z_bounds[0]), self._z_bounds[1])  # e.g. the steering limit
        state[self.z_index] = z
        return (self.servo_rate * (target - z) - self._fz(state)) / self._gz(state)


def wrap_angle(angle: float) -> float:
    """``angle`` in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi

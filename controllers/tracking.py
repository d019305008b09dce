"""Trajectory tracking along the same path: follow a reference that moves at the nominal speed.

The reference point is ``sigma(s0 + V t)``, ``V`` the vehicle's nominal path speed and
``s0`` where the run starts (for the 1-trailer the tractor's axle is steered); the law is
Kanayama et al.'s (1990) yaw-rate law
``w = w_ref + V (k_y e_y + k_theta sin e_theta)`` on the error in the vehicle's frame. The
speed is fixed, so only the steering can close the along-track error: a vehicle that
falls behind its reference cuts corners to catch up. That is the thesis's contrast
with maneuver regulation, which makes the path itself invariant.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import Controller, require_positive
from controllers.steering import YawRateActuation, wrap_angle
from models import Vehicle
from paths import Path


class TrajectoryTracking(Controller):
    """Kanayama-style trajectory tracking.

    Args:
      length_scale: lateral length scale L (m) of the error dynamics: k_y = 1 / L^2,
        k_theta = 2 / L (critically damped at small errors); the default 4 m is the best of a sweep
        (``benchmarks/tune_baselines.py``).
      servo_rate: inner-loop bandwidth (1/s) for vehicles steered through a state.
    """

    name = "tracking"

    def __init__(self, vehicle: Vehicle, path: Path, *, length_scale: float = 4.0, servo_rate: float = 10.0) -> None:
        require_positive(length_scale=length_scale, servo_rate=servo_rate)
        self.actuation = YawRateActuation(vehicle, servo_rate=servo_rate)
        self.k_y, self.k_theta = 1.0 / length_scale**2, 2.0 / length_scale
        self.speed = self.actuation.motion(np.zeros(vehicle.n))[3]
        super().__init__(vehicle, path)

    def reset(self) -> None:
        self._start: tuple[float, float] | None = None  # (s0, t0)

    def reference(self, t: float) -> tuple[float, np.ndarray, float, float]:
        """(s, position (2,), tangent angle, curvature) of the reference at time ``t``."""
        s0, t0 = self._start
        s = s0 + self.speed * (t - t0)
        f = self.path.frenet(np.array(s))
        return s, self.path.position(np.array(s)), math.atan2(f["T"][1], f["T"][0]), float(f["kappa"])

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        px, py, heading, speed = self.actuation.motion(x)
        if self._start is None:
            self._start = (self.path.project(np.array([px, py])).s, t)
        s, point, ref_heading, kappa = self.reference(t)
        dx, dy = point[0] - px, point[1] - py
        e_y = -math.sin(heading) * dx + math.cos(heading) * dy
        e_theta = wrap_angle(ref_heading - heading)
        yaw_rate = self.speed * kappa + speed * (self.k_y * e_y + self.k_theta * math.sin(e_theta))
        past_end = not self.path.closed and s >= self.path.length
        return self.actuation.input_for(x, yaw_rate), past_end, ()

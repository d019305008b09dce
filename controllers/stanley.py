"""Stanley's front-axle law (Thrun et al., 2006): steering = heading error + atan(k e_f / v).

It is a steering-angle law for front-steered vehicles, so it applies to the car only
(``e_f`` is the cross-track error of the front axle). The steering angle is tracked
by a steering-rate servo, the car's single input.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import Controller, require_positive
from controllers.steering import wrap_angle
from models import Vehicle
from paths import Path


class Stanley(Controller):
    """Stanley.

    Args:
      gain: k (1/s); the default 0.25 is the best of a sweep (``benchmarks/tune_baselines.py``).
      softening: added to the speed in atan(k e / (v + softening)), m/s.
      servo_rate: bandwidth of the steering-rate servo (1/s).
    """

    name = "stanley"
    applies_to = ("car",)

    def __init__(
        self, vehicle: Vehicle, path: Path, *, gain: float = 0.25, softening: float = 1.0, servo_rate: float = 10.0
    ) -> None:
        if vehicle.name not in self.applies_to:
            raise ValueError(
                f"stanley is a front-axle steering law and applies to the car, not the {vehicle.name}; "
                "use pure-pursuit, lqr or tfl"
            )
        require_positive(gain=gain, softening=softening, servo_rate=servo_rate)
        self.gain, self.softening, self.servo_rate = gain, softening, servo_rate
        self.max_steer = vehicle.params["max_steer"]
        super().__init__(vehicle, path)

    def reset(self) -> None:
        self._hint = None

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        l, v = self.vehicle.params["l"], self.vehicle.v
        front = np.array([x[0] + l * math.cos(x[2]), x[1] + l * math.sin(x[2])])
        self._hint = self.path.project(front, hint=self._hint)
        tangent = self.path.frenet(np.array(self._hint.s))["T"]
        heading_error = wrap_angle(math.atan2(tangent[1], tangent[0]) - x[2])
        # The front axle to the left (distance > 0) must steer right.
        steer = heading_error + math.atan2(-self.gain * self._hint.distance, abs(v) + self.softening)
        steer = min(max(steer, -self.max_steer), self.max_steer)
        return self.servo_rate * (steer - x[3]), False, ()

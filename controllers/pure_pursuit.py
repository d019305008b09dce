"""Pure pursuit: steer the direction of motion onto a circle through a point a lookahead ahead on the path.

Curvature command ``kappa = 2 sin(eta) / L_d``, with ``eta`` the angle between the
direction of motion and the line to the lookahead point (Coulter, 1992). Applies to
every vehicle through :class:`controllers.steering.YawRateActuation`; for the
1-trailer it steers the tractor (the trailer then cuts corners).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import Controller, require_positive
from controllers.steering import YawRateActuation
from models import Vehicle
from paths import Path


class PurePursuit(Controller):
    """Pure pursuit.

    Args:
      lookahead: lookahead distance L_d, m; default: the distance covered in
        ``lookahead_time`` at the vehicle's speed, at least ``min_lookahead``.
      lookahead_time: s; the default 0.15 s is the best of a sweep (car, Toronto Indy circuit,
        50 m/s: ``benchmarks/tune_baselines.py``, results in BENCHMARKS.md).
      min_lookahead: m; below about 3 m the car's and the hovercraft's inner loops
        destabilise pure pursuit at 5 m/s (``tests/test_controllers_baselines.py``).
      servo_rate: inner-loop bandwidth (1/s) for vehicles steered through a state.
    """

    name = "pure-pursuit"

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        *,
        lookahead: float | None = None,
        lookahead_time: float = 0.15,
        min_lookahead: float = 3.0,
        servo_rate: float = 10.0,
    ) -> None:
        require_positive(lookahead_time=lookahead_time, min_lookahead=min_lookahead, servo_rate=servo_rate)
        if lookahead is not None:
            require_positive(lookahead=lookahead)
        self.actuation = YawRateActuation(vehicle, servo_rate=servo_rate)
        self._lookahead, self.lookahead_time, self.min_lookahead = lookahead, lookahead_time, min_lookahead
        super().__init__(vehicle, path)

    def reset(self) -> None:
        self._hint = None

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        px, py, heading, speed = self.actuation.motion(x)
        ahead = self._lookahead if self._lookahead is not None else max(self.min_lookahead, speed * self.lookahead_time)
        self._hint = self.path.project(np.array([px, py]), hint=self._hint)
        target_s = self._hint.s + ahead
        at_end = not self.path.closed and target_s > self.path.length
        tx, ty = self.path.position(np.array(min(target_s, self.path.length)))
        eta = math.atan2(ty - py, tx - px) - heading
        distance = max(math.hypot(tx - px, ty - py), 1e-9)
        yaw_rate = 2.0 * speed * math.sin(eta) / distance
        return self.actuation.input_for(x, yaw_rate), at_end, ()

"""LQR on the path-error model linearised about a straight path, with curvature feedforward.

Error state ``(e, psi_e)``: signed cross-track error (left positive) and the angle of
the direction of motion from the path tangent; ``e' = V sin(psi_e) ~ V psi_e`` and
``psi_e' = w - V kappa``. The yaw-rate command is ``V kappa - K (e, psi_e)`` with ``K``
from the continuous algebraic Riccati equation, tracked through the vehicle's input by
:class:`controllers.steering.YawRateActuation` (for the 1-trailer the tractor's axle is
steered). Weights by Bryson's rule from the
largest acceptable error, heading error and yaw-rate correction (documented defaults).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.base import Controller, require_positive
from controllers.steering import YawRateActuation, wrap_angle
from models import Vehicle
from paths import Path


class LQR(Controller):
    """LQR path following.

    Args:
      max_error: cross-track error weighted as 1 (m), Bryson's rule; the default 0.2 m is the best
        of a sweep (``benchmarks/tune_baselines.py``).
      max_heading_error: heading error weighted as 1 (rad).
      max_correction: yaw-rate correction weighted as 1 (rad/s).
      servo_rate: inner-loop bandwidth (1/s) for vehicles steered through a state.
    """

    name = "lqr"

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        *,
        max_error: float = 0.2,
        max_heading_error: float = 0.2,
        max_correction: float = 0.5,
        servo_rate: float = 10.0,
    ) -> None:
        from scipy.linalg import solve_continuous_are

        require_positive(
            max_error=max_error,
            max_heading_error=max_heading_error,
            max_correction=max_correction,
            servo_rate=servo_rate,
        )
        self.actuation = YawRateActuation(vehicle, servo_rate=servo_rate)
        speed = self.actuation.motion(np.zeros(vehicle.n))[3]
        A = np.array([[0.0, speed], [0.0, 0.0]])
        B = np.array([[0.0], [1.0]])
        Q = np.diag([1 / max_error**2, 1 / max_heading_error**2])
        R = np.array([[1 / max_correction**2]])
        P = solve_continuous_are(A, B, Q, R)
        self.gain = (np.linalg.solve(R, B.T @ P)).reshape(-1)  # (k_e, k_psi)
        super().__init__(vehicle, path)

    def reset(self) -> None:
        self._hint = None

    def _law(self, x: np.ndarray, t: float) -> tuple[float, bool, tuple[float, ...]]:
        px, py, heading, speed = self.actuation.motion(x)
        self._hint = self.path.project(np.array([px, py]), hint=self._hint)
        f = self.path.frenet(np.array(self._hint.s))
        psi_e = wrap_angle(heading - math.atan2(f["T"][1], f["T"][0]))
        e = self._hint.distance
        yaw_rate = speed * float(f["kappa"]) - self.gain[0] * e - self.gain[1] * psi_e
        return self.actuation.input_for(x, yaw_rate), False, (e, psi_e)

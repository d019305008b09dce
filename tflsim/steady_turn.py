"""The built-in default job until closed-loop simulation lands: the car on a circle, open loop.

The car starts on a circle of radius ``R`` with the steering angle that keeps it
there, ``atan(l / R)``, and steering rate ``u = 0``. In the ideal model it stays on
the circle for ever; the MuJoCo model's actuator-enforced constraints let it drift
slightly, which this job measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from models import PhysicsOptions, Vehicle, VehiclePhysics


@dataclass(frozen=True)
class SteadyTurnResult:
    """Outcome of :func:`steady_turn`.

    Attributes:
      times: (k,) sample times, s.
      states: (k, 4) car states at those times.
      radius_m: circle radius.
      max_radial_error_m: largest | |rear axle| - R | over the run, m.
      max_slip_mps: largest constraint-servo velocity error over the run, m/s.
    """

    times: np.ndarray
    states: np.ndarray
    radius_m: float
    max_radial_error_m: float
    max_slip_mps: float


def steady_turn(
    car: Vehicle, *, radius: float, laps: float = 1.0, options: PhysicsOptions = PhysicsOptions()
) -> SteadyTurnResult:
    """Simulate ``laps`` laps of the car on a counter-clockwise circle centred at the origin.

    Args:
      car: a car vehicle (state ``(x1, x2, heading, steering angle)``).
      radius: circle radius, m; must exceed ``l / tan(max_steer)``.
      laps: number of laps to simulate.
      options: physics options.
    """
    l, max_steer = car.params["l"], car.params["max_steer"]
    steer = math.atan(l / radius)  # also right for v < 0: the car then circles clockwise
    if not radius > 0 or abs(steer) >= max_steer:
        raise ValueError(
            f"radius {radius!r} m needs steering angle {steer:.3f} rad; it must be positive and "
            f"the angle below max_steer = {max_steer:.3f} rad (use radius > {l / math.tan(max_steer):.2f} m)"
        )
    physics = VehiclePhysics.build(car, options=options)
    x0 = np.array([0.0, -radius, 0.0, steer])
    data = physics.make_data(x0)
    nstep = round(laps * 2 * math.pi * radius / abs(car.v) / options.timestep)
    every = max(1, nstep // 1000)
    times, states = [0.0], [x0]
    max_slip = 0.0
    for k in range(1, nstep + 1):
        mujoco.mj_step(physics.model, data)
        max_slip = max(max_slip, float(np.max(np.abs(physics.constraint_error(data)))))
        if k % every == 0 or k == nstep:
            times.append(data.time)
            states.append(physics.state(data))
    states_array = np.array(states)
    radial = np.abs(np.hypot(states_array[:, 0], states_array[:, 1]) - radius)
    return SteadyTurnResult(
        times=np.array(times),
        states=states_array,
        radius_m=radius,
        max_radial_error_m=float(radial.max()),
        max_slip_mps=max_slip,
    )

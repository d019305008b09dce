"""The ideal (symbolic-twin) model stepped with a sampled controller: RK4, input held over each step.

This is the reference the MuJoCo model is compared with, and the core of the
simulator's ``ode`` backend.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from controllers import Controller, ControlOutput
from models import Vehicle


def rk4_step(vehicle: Vehicle, x: np.ndarray, u: float, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of ``x' = f(x) + g(x) u`` with ``u`` held, ``dt`` s."""
    k1 = vehicle.xdot(x, u)
    k2 = vehicle.xdot(x + dt / 2 * k1, u)
    k3 = vehicle.xdot(x + dt / 2 * k2, u)
    k4 = vehicle.xdot(x + dt * k3, u)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def sampled_run(
    vehicle: Vehicle, controller: Controller, x0: np.ndarray, *, dt: float, steps: int
) -> Iterator[tuple[float, np.ndarray, ControlOutput]]:
    """Yield ``(t, x, output)`` after each step: the controller samples the state every ``dt`` s.

    Stops early (without raising) if the state stops being finite.
    """
    x = np.array(x0, dtype=float)
    for k in range(steps):
        out = controller.control(x, k * dt)
        x = rk4_step(vehicle, x, out.u, dt)
        if not np.all(np.isfinite(x)):
            return
        yield (k + 1) * dt, x, out

"""MuJoCo against the ideal model in closed loop: the difference is the constraint slip, and scales with it."""

import numpy as np
import pytest

from controllers import make_controller
from models import PhysicsOptions, get_vehicle
from paths import Circle
from tflsim.runs.compare import compare_backends
from tflsim.runs.simulation import InitialCondition, SimulationOptions


def test_backend_differences_halve_with_the_slip():
    car, circle = get_vehicle("car"), Circle(150.0)
    comparisons = [
        compare_backends(
            car,
            circle,
            lambda: make_controller("tfl", car, circle),
            initial=InitialCondition(offset=1.0),
            options=SimulationOptions(duration=8.0, control_period=2e-3, physics=PhysicsOptions(timestep=dt)),
        )
        for dt in (1e-3, 5e-4)
    ]
    coarse, fine = comparisons
    # The ideal runs are the same run; only MuJoCo's time step changed.
    assert np.array_equal(coarse.ode.errors, fine.ode.errors)
    assert coarse.max_slip_mps / fine.max_slip_mps == pytest.approx(2.0, rel=0.05)
    worst = [np.abs(c.error_difference).max() for c in comparisons]
    assert worst[0] / worst[1] == pytest.approx(2.0, rel=0.1)
    # And the difference is the slip integrated over well under a second of the loop's memory.
    for c, w in zip(comparisons, worst):
        assert w < 1.0 * c.max_slip_mps
        assert abs(c.metric_differences["u_rms"]) < 0.1 * c.max_slip_mps  # rad/s per m/s of slip
    assert abs(fine.metric_differences["e_max_m"]) < 0.01  # both start 1 m off: same largest error

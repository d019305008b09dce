"""The batched simulation (vectorised TFL and projection, mujoco.rollout) equals the single-vehicle one."""

import numpy as np
import pytest

from controllers import make_controller
from models import get_vehicle
from paths import get_path
from tflsim.batch import simulate_batch
from tflsim.simulation import InitialCondition, SimulationOptions, simulate


@pytest.mark.parametrize(
    ("name", "spec"), [("car", "indy"), ("unicycle", "circle:radius=5"), ("hovercraft", "ontario")]
)
def test_batched_runs_equal_single_runs(name, spec):
    vehicle, path = get_vehicle(name), get_path(spec)
    starts = [InitialCondition(s=20.0 + 7.0 * i, offset=0.1 * i - 0.15, heading_offset=0.01 * i) for i in range(4)]
    batch = simulate_batch(vehicle, path, starts, duration=2.0, projection_iterations=3)
    for i, start in enumerate(starts):
        single = simulate(
            vehicle,
            path,
            make_controller("tfl", vehicle, path),
            initial=start,
            options=SimulationOptions(duration=2.0, control_period=1e-3),
        )
        assert single.status == batch.status[i] == "ok"
        assert np.array_equal(single.times, batch.times)
        # The same physics step for step; the law and projection differ only by round-off
        # (numpy against math functions, batched against scalar Newton steps).
        assert np.abs(single.errors - batch.errors[:, i]).max() < 1e-9
        assert np.abs(single.states - batch.states[:, i]).max() < 1e-8
        assert np.allclose(single.inputs[:-1], batch.inputs[:-1, i], rtol=1e-9, atol=1e-12)


def test_a_vehicle_that_leaves_the_tube_fails_alone():
    unicycle, circle = get_vehicle("unicycle"), get_path("circle:radius=2")
    # 1.9 m outside a 2 m circle (tube radius 2 m), heading straight away from it.
    starts = [InitialCondition(), InitialCondition(offset=-1.9, heading_offset=-1.5)]
    batch = simulate_batch(unicycle, circle, starts, duration=10.0)
    assert batch.status == ["ok", "failed"] and "tube" in batch.reason[1]
    assert np.abs(batch.errors[:, 0]).max() < 1e-3  # the other one is unaffected

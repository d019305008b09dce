"""MuJoCo with actuator-enforced constraints versus the ideal twin, same open-loop inputs, 60 s."""

import numpy as np
import pytest

from models import VEHICLES, PhysicsOptions, get_vehicle
from models.conformance import InputHistory, compare, ode_solution, standard_histories

CASES = [(name, i) for name in VEHICLES for i in range(3)]


@pytest.mark.parametrize(
    ("name", "index"), CASES, ids=[f"{n}-{h}" for n in VEHICLES for h in ("turn", "slalom", "steps")]
)
def test_mujoco_matches_twin_at_default_settings(name, index):
    vehicle = get_vehicle(name)
    history = standard_histories(vehicle)[index]
    result = compare(vehicle, history, duration=60.0)
    # The targets: slip <= 0.1 % of v, position <= 0.1 % of the distance travelled.
    assert result.relative_slip <= 1e-3, result.max_slip_mps
    assert result.relative_position_error <= 1e-3, result.position_error_m
    assert result.heading_error_rad <= 1e-3
    assert result.distance_m > 0.9 * abs(vehicle.v) * 60.0 * (1.4 if name == "hovercraft" else 1.0)


def test_ode_reference_matches_closed_form_circle():
    """The reference itself: a unicycle at constant yaw rate w draws a circle of radius v / w."""
    vehicle = get_vehicle("unicycle", v=2.0)
    w = 0.4
    history = InputHistory("turn", np.zeros(3), lambda t: np.full_like(t, w))
    t = np.linspace(0, 30, 7)
    x = ode_solution(vehicle, history, t)
    r = 2.0 / w
    exact = np.stack([r * np.sin(w * t), r * (1 - np.cos(w * t)), w * t], axis=1)
    assert np.allclose(x, exact, atol=1e-8)


def test_slip_shrinks_with_servo_rate_and_time_step():
    """Slip is finite-gain lag (~ a / servo_rate) plus integration frame lag (~ v w dt)."""
    vehicle = get_vehicle("car")
    history = standard_histories(vehicle)[0]

    def slip(**options):
        return compare(vehicle, history, duration=5.0, options=PhysicsOptions(**options)).relative_slip

    assert slip(servo_rate=1e3) > 2 * slip(servo_rate=1e5)
    assert slip(timestep=1e-3) > 1.8 * slip(timestep=5e-4)
    # At high gain the frame lag remains: slip ~ w dt with w = v tan(x4) / l.
    w = vehicle.v * np.tan(0.3) / vehicle.params["l"]
    assert slip(timestep=5e-4) == pytest.approx(w * 5e-4, rel=0.1)


def test_histories_are_reproducible_and_seeded():
    vehicle = get_vehicle("trailer")
    t = np.linspace(0, 50, 101)
    a = standard_histories(vehicle, seed=3)[2].u(t)
    b = standard_histories(vehicle, seed=3)[2].u(t)
    c = standard_histories(vehicle, seed=4)[2].u(t)
    assert np.array_equal(a, b) and not np.array_equal(a, c)

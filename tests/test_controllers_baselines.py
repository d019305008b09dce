"""Baselines: pure pursuit, Stanley, LQR and trajectory tracking on the ideal model, through each
vehicle's single input (the same interface as TFL)."""

import math

import numpy as np
import pytest

from controllers import make_controller
from controllers.steering import YawRateActuation
from models import get_vehicle
from paths import Circle
from tflsim.sim.ideal import sampled_run


def simulate(vehicle, controller, x0, *, dt, steps):
    """The ideal model under the sampled controller; the signed errors of the steered point."""
    x = x0
    errors = []
    for _, x, _ in sampled_run(vehicle, controller, x0, dt=dt, steps=steps):
        errors.append(controller.path.project(x[:2]).distance)
    return np.array(errors), x


START = {
    "unicycle": lambda r, v: (r + 1.0, 0.0, math.pi / 2),
    "car": lambda r, v: (r + 1.0, 0.0, math.pi / 2, 0.0),
    "hovercraft": lambda r, v: (r + 1.0, 0.0, math.pi / 4, 0.0),
    "trailer": lambda r, v: (r + 1.0, 0.0, math.pi / 2, math.pi / 2),
}


@pytest.mark.parametrize("controller", ["pure-pursuit", "lqr", "tracking"])
@pytest.mark.parametrize("name", ["unicycle", "car", "hovercraft", "trailer"])
def test_baselines_converge_to_a_circle(controller, name):
    vehicle = get_vehicle(name, v=5.0)
    radius = 60.0
    c = make_controller(controller, vehicle, Circle(radius))
    errors, _ = simulate(vehicle, c, START[name](radius, 5.0), dt=0.02, steps=2500)
    assert abs(errors[0]) > 0.9
    # A 1 m initial error is reduced ten-fold; pure pursuit keeps a small inside offset on a curve.
    assert np.abs(errors[-250:]).max() < 0.1


def test_stanley_on_the_car_and_nowhere_else():
    car = get_vehicle("car", v=10.0, l=2.7)
    c = make_controller("stanley", car, Circle(50.0))
    errors, _ = simulate(car, c, (51.0, 0.0, math.pi / 2, 0.0), dt=0.01, steps=3000)
    assert np.abs(errors[-300:]).max() < 0.2
    for name in ("unicycle", "hovercraft", "trailer"):
        with pytest.raises(ValueError, match="applies to the car"):
            make_controller("stanley", get_vehicle(name), Circle(50.0))


def test_yaw_rate_actuation_inverts_each_vehicle_s_input():
    """The commanded turning rate of the direction of motion is what the twin produces."""
    for name, x in (("unicycle", [0, 0, 0.3]), ("trailer", [0, 0, 0.3, 0.1])):
        vehicle = get_vehicle(name)
        act = YawRateActuation(vehicle)
        assert vehicle.xdot(np.array(x, float), act.input_for(np.array(x, float), 0.2))[2] == pytest.approx(0.2)
    car = get_vehicle("car")
    act = YawRateActuation(car, servo_rate=10.0)
    x = np.array([0.0, 0.0, 0.0, 0.1])
    target = math.atan(car.params["l"] * 0.5 / car.v)  # steering for a yaw rate of 0.5 rad/s
    assert act.input_for(x, 0.5) == pytest.approx(10.0 * (target - 0.1))
    _, _, direction, speed = YawRateActuation(get_vehicle("hovercraft")).motion(np.array([0, 0, 0.0, 0]))
    assert direction == pytest.approx(math.pi / 4) and speed == pytest.approx(math.sqrt(2) * 10.0)


def test_tracking_reference_moves_with_time():
    unicycle = get_vehicle("unicycle", v=2.0)
    c = make_controller("tracking", unicycle, Circle(10.0))
    c.control(np.array([10.0, 0.0, math.pi / 2]), 0.0)
    s0, *_ = c.reference(0.0)
    s5, *_ = c.reference(5.0)
    assert s5 - s0 == pytest.approx(10.0)  # 2 m/s for 5 s


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("lqr", {"max_error": 0.0}),
        ("tracking", {"length_scale": 0.0}),
        ("pure-pursuit", {"lookahead": -1.0}),
        ("pure-pursuit", {"lookahead": 0.0}),
        ("lqr", {"servo_rate": -5.0}),
    ],
)
def test_bad_baseline_options_are_named(name, options):
    with pytest.raises(ValueError, match=next(iter(options))):
        make_controller(name, get_vehicle("car"), Circle(50.0), **options)
    with pytest.raises(ValueError, match="'gain'"):
        make_controller("stanley", get_vehicle("car"), Circle(50.0), gain=-1.0)

"""Disturbance scenarios: parsing, and each one's effect measured on a run."""

import contextlib
import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controllers import make_controller
from models import get_vehicle
from paths import Circle, get_path
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.metrics import metrics
from tflsim.sim.scenarios import SCENARIOS, ScenarioError, get_scenario


def run(vehicle, path, scenario, *, controller="tfl", backend="mujoco", duration=6.0, seed=0, **initial):
    return simulate(
        vehicle,
        path,
        make_controller(controller, vehicle, path),
        initial=InitialCondition(**initial),
        options=SimulationOptions(
            backend=backend, duration=duration, control_period=2e-3, scenario=scenario, seed=seed
        ),
    )


def test_specs_compose_and_round_trip():
    d = get_scenario("stall:speed=0.1+noise:position=0.02")
    assert [p.name for p in d.parts] == ["stall", "noise"] and d.parts[0].speed == 0.1
    assert get_scenario(d.spec) == d and get_scenario("none").parts == () and get_scenario(None).parts == ()
    assert set(SCENARIOS) == {"stall", "gusts", "noise", "saturation", "lag", "weak-servos"}


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("stal", "did you mean 'stall'"),
        ("stall:sped=0.1", "did you mean 'speed'"),
        ("stall:speed=0", "in (0, 1]"),
        ("stall:speed", "malformed"),
        ("lag:tau=-1", "tau must be > 0"),
        ("saturation:fraction=2", "in (0, 1]"),
    ],
)
def test_bad_specs_name_the_problem(spec, message):
    with pytest.raises(ScenarioError, match=re.escape(message)):
        get_scenario(spec)


@given(st.text(max_size=30))
def test_any_text_is_a_scenario_or_a_scenario_error(text):
    with contextlib.suppress(ScenarioError):  # anything else (a crash) fails the test
        get_scenario(text)


@pytest.mark.parametrize("backend", ["mujoco", "ode"])
def test_stall_slows_the_vehicle_for_its_window(backend):
    car, circle = get_vehicle("car"), Circle(200.0)
    r = run(car, circle, "stall:start=2,duration=2,speed=0.3", backend=backend)
    inside = (r.times > 2.2) & (r.times < 3.9)
    outside = (r.times > 4.3) | ((r.times > 0.2) & (r.times < 1.9))
    assert np.allclose(r.speeds[inside], 0.3 * 50.0, rtol=0.01)
    assert np.allclose(r.speeds[outside], 50.0, rtol=0.01)
    assert r.status == "ok" and r.max_slip.max() < 0.5  # slip is measured against the stalled target


def test_regulation_keeps_the_path_under_a_stall_where_tracking_cuts_corners():
    car, track = get_vehicle("car"), get_path("indy")
    stall = "stall:start=5,duration=5,speed=0.2,measured=1"
    tfl = metrics(run(car, track, stall, duration=25.0))
    tracking = run(car, track, stall, controller="tracking", duration=25.0)
    assert tfl["e_max_m"] < 0.1  # as undisturbed: the law does not know time
    assert tracking.status == "failed" or metrics(tracking)["e_max_m"] > 2.0


def test_gusts_push_the_vehicle_sideways_by_their_size():
    car, circle = get_vehicle("car"), Circle(200.0)
    r = run(car, circle, "gusts:size=0.5,every=2,start=1", duration=4.0)
    jumps = np.abs(np.diff(r.errors))
    big = np.flatnonzero(jumps > 0.3)
    assert len(big) == 2 and np.allclose(jumps[big], 0.5, atol=0.01)
    assert np.allclose(r.times[big + 1], [1.002, 3.002], atol=0.003)  # felt the step after the gust


def test_noise_reaches_the_controller_only_and_is_seeded():
    car, circle = get_vehicle("car"), Circle(200.0)
    clean = run(car, circle, "none", duration=3.0)
    noisy = run(car, circle, "noise:position=0.05,heading=0.005", duration=3.0, seed=4)
    again = run(car, circle, "noise:position=0.05,heading=0.005", duration=3.0, seed=4)
    other = run(car, circle, "noise:position=0.05,heading=0.005", duration=3.0, seed=5)
    assert np.array_equal(noisy.errors, again.errors) and not np.array_equal(noisy.errors, other.errors)
    assert np.nanstd(noisy.inputs) > 10 * np.nanstd(clean.inputs)  # the law reacts to the noise
    assert metrics(noisy)["e_max_m"] < 0.5  # ... and still follows the path


def test_saturation_caps_the_applied_input():
    car, circle = get_vehicle("car"), Circle(200.0)
    r = run(car, circle, "saturation:fraction=0.005", offset=2.0, duration=3.0)
    applied = r.inputs[np.isfinite(r.inputs)]
    assert np.abs(applied).max() == pytest.approx(0.005 * car.input_limit)  # 0.025 rad/s; the law asks 0.066


def test_lag_is_a_first_order_response():
    unicycle, line = get_vehicle("unicycle"), get_path("line:length=100")

    from controllers.base import Controller

    class StepInput(Controller):
        name = "step-input"

        def _law(self, x, t):
            return 1.0, False, ()

    r = simulate(
        unicycle,
        line,
        StepInput(unicycle, line),
        options=SimulationOptions(backend="ode", duration=1.0, control_period=0.01, scenario="lag:tau=0.2"),
    )
    k = np.searchsorted(r.times, 0.2)
    # The row at t holds the input applied from t: after n steps, 1 - exp(-(n + 1) dt / tau).
    assert r.inputs[k] == pytest.approx(1 - math.exp(-(r.times[k] + 0.01) / 0.2), rel=1e-9)


def test_weak_servos_slip_more():
    car, circle = get_vehicle("car"), Circle(200.0)
    normal = run(car, circle, "none", duration=2.0)
    weak = run(car, circle, "weak-servos:factor=1e-4", duration=2.0)  # bandwidth 100 /s
    ratio = weak.max_slip.max() / normal.max_slip.max()
    assert ratio > 10 and weak.status == "ok"

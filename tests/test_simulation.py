"""The closed-loop simulation loop: both backends, and runs that must end cleanly with a reason."""

import itertools
import math

import numpy as np
import pytest

from controllers import Controller, make_controller
from models import get_vehicle
from paths import Circle
from tflsim.simulation import InitialCondition, SimulationOptions, simulate


def test_car_with_tfl_converges_in_mujoco_and_in_the_ideal_model():
    car = get_vehicle("car", v=20.0)
    circle = Circle(100.0)
    results = {}
    for backend in ("mujoco", "ode"):
        controller = make_controller("tfl", car, circle)
        options = SimulationOptions(backend=backend, duration=20.0, control_period=0.002)
        results[backend] = simulate(car, circle, controller, initial=InitialCondition(offset=1.0), options=options)
    for backend, r in results.items():
        assert r.status == "ok", (backend, r.reason)
        # Thesis gains [6, 7, 8]: the slowest closed-loop roots decay as exp(-0.4 t).
        assert abs(r.errors[0]) > 0.5 and np.abs(r.errors[r.times > 15.0]).max() < 0.02
    # The two backends differ by the actuator-enforced constraints' slip only: centimetres.
    assert np.abs(results["mujoco"].errors - results["ode"].errors).max() < 0.05
    assert results["mujoco"].max_slip.max() > 0 and not results["ode"].max_slip.any()


@pytest.fixture(scope="module")
def unicycle_lap():
    """One lap of the unicycle (v = 1 m/s) round a 5 m circle from Gamma*, ideal model."""
    unicycle = get_vehicle("unicycle")
    circle = Circle(5.0)
    options = SimulationOptions(backend="ode", control_period=0.01, laps=1.0)
    return simulate(unicycle, circle, make_controller("tfl", unicycle, circle), options=options), circle


def test_started_on_gamma_star_the_ideal_model_stays_on_the_circle(unicycle_lap):
    r, circle = unicycle_lap
    assert r.status == "ok" and r.reason == "completed 1 lap(s)"
    assert np.abs(r.errors).max() < 1e-6
    assert r.progress[-1] == pytest.approx(circle.length, abs=0.02)


def test_start_outside_the_tube_is_refused():
    unicycle = get_vehicle("unicycle")
    with pytest.raises(ValueError, match="outside its tube"):
        simulate(
            unicycle, Circle(1.0), make_controller("tfl", unicycle, Circle(1.0)), initial=InitialCondition(offset=-1.5)
        )


def test_singular_controller_fails_the_run_with_a_reason():
    unicycle = get_vehicle("unicycle")
    circle = Circle(1.0)
    controller = make_controller("tfl", unicycle, circle, implicit="polynomial")
    r = simulate(
        unicycle,
        circle,
        controller,
        initial=InitialCondition(state=(0.5, 0.0, 0.0)),
        options=SimulationOptions(backend="ode", duration=2.0),
    )
    assert r.status == "failed" and "singular" in r.reason


def test_leaving_the_tube_fails_the_run():
    # Heading straight out of the circle with too little yaw authority to turn back.
    unicycle = get_vehicle("unicycle", v=1.0, u_max=0.05)
    circle = Circle(2.0)
    controller = make_controller("tfl", unicycle, circle)
    r = simulate(
        unicycle,
        circle,
        controller,
        initial=InitialCondition(offset=-0.2, heading_offset=-1.5),
        options=SimulationOptions(backend="ode", control_period=0.01, duration=60.0),
    )
    assert r.status == "failed" and ("tube" in r.reason or "singular" in r.reason), r.reason
    assert r.saturated.any()


def test_metrics_of_a_run_against_hand_computed_values(unicycle_lap):
    from tflsim.metrics import metrics, time_to_converge

    t = np.array([0.1, 0.2, 0.3, 0.4])
    assert time_to_converge(t, np.array([1.0, 0.5, 0.01, 0.02]), 0.05) == pytest.approx(0.3)
    assert np.isnan(time_to_converge(t, np.array([1.0, 0.5, 0.01, 0.2]), 0.05))
    r, circle = unicycle_lap
    m = metrics(r)
    assert circle.closed
    assert m["invariance_error_m"] < 1e-6 and m["e_max_m"] == m["invariance_error_m"]
    assert m["completion"] == pytest.approx(1.0) and m["progress_m"] == pytest.approx(2 * np.pi * 5.0, abs=0.02)
    assert m["lap_time_s"] == pytest.approx(2 * np.pi * 5.0 / 1.0, abs=0.02)  # v = 1 m/s
    assert m["mean_speed_mps"] == pytest.approx(1.0, abs=1e-3)
    assert m["heading_error_rms_rad"] < 1e-3
    assert m["u_rms"] == pytest.approx(1.0 / 5.0, rel=1e-3)  # yaw rate v / R on the circle
    assert m["saturated_steps"] == 0 and m["singular_steps"] == 0 and m["max_lateral_slip_mps"] == 0.0


def test_a_diverging_mujoco_run_fails_with_a_reason():
    # A yaw inertia of 1e-9 kg m^2 under a stiff law: MuJoCo's state runs away within steps.
    hovercraft = get_vehicle("hovercraft", m33=1e-9, u_max=1e9)
    circle = Circle(200.0)
    controller = make_controller("tfl", hovercraft, circle, gains=[1e4, 1e4, 1e4])
    r = simulate(
        hovercraft,
        circle,
        controller,
        initial=InitialCondition(offset=1.0),
        options=SimulationOptions(duration=5.0, control_period=0.01),
    )
    assert r.status == "failed" and "diverged" in r.reason, r.reason
    assert r.times[-1] < 0.1 and np.all(np.isfinite(r.states))


def test_a_time_step_too_coarse_for_the_constraints_fails_the_run():
    from models import PhysicsOptions

    car = get_vehicle("car")
    circle = Circle(200.0)
    options = SimulationOptions(duration=5.0, physics=PhysicsOptions(timestep=0.1))
    r = simulate(car, circle, make_controller("pure-pursuit", car, circle), options=options)
    assert r.status == "failed" and "constraint slip" in r.reason, r.reason


def test_progress_is_reported_as_growing_fractions_ending_at_one(unicycle_lap):
    unicycle = get_vehicle("unicycle")
    circle = Circle(5.0)
    seen = []
    options = SimulationOptions(backend="ode", control_period=0.01, laps=1.0)
    simulate(unicycle, circle, make_controller("tfl", unicycle, circle), options=options, on_progress=seen.append)
    assert seen[0] == 0.0 and seen[-1] == 1.0 and len(seen) >= 3
    assert all(0.0 <= a <= b <= 1.0 for a, b in itertools.pairwise(seen))


class _Runaway(Controller):
    """Asks for an absurd input every step (a law gone wrong)."""

    name = "runaway"

    def _law(self, x, t):
        return 1e300, False, ()


def test_a_non_finite_state_ends_an_ode_run_as_diverged():
    hovercraft = get_vehicle("hovercraft", m33=1e-300, u_max=1e300)
    circle = Circle(200.0)
    r = simulate(
        hovercraft, circle, _Runaway(hovercraft, circle), options=SimulationOptions(backend="ode", duration=1.0)
    )
    assert r.status == "failed" and r.reason.startswith("simulation diverged") and "slip" not in r.reason
    assert np.all(np.isfinite(r.states))  # the non-finite state is not recorded


def test_a_mujoco_instability_warning_ends_the_run():
    hovercraft = get_vehicle("hovercraft", m33=1e-9, u_max=1e300)
    circle = Circle(200.0)
    options = SimulationOptions(duration=1.0, max_slip_ratio=math.inf)  # only MuJoCo's own check
    r = simulate(hovercraft, circle, _Runaway(hovercraft, circle), options=options)
    assert r.status == "failed" and "MuJoCo warning" in r.reason, r.reason


def test_a_given_duration_is_run_in_full_on_a_closed_path():
    unicycle = get_vehicle("unicycle")
    circle = Circle(5.0)
    options = SimulationOptions(backend="ode", duration=40.0, control_period=0.01)
    r = simulate(unicycle, circle, make_controller("tfl", unicycle, circle), options=options)
    assert r.reason == "duration reached" and r.times[-1] == pytest.approx(40.0)  # > one 31.4 s lap


def test_backing_out_of_an_open_path_is_a_failure_not_completion():
    from paths import get_path

    unicycle = get_vehicle("unicycle")
    line = get_path("line:length=50")
    r = simulate(
        unicycle,
        line,
        make_controller("tfl", unicycle, line),
        initial=InitialCondition(s=1.0, heading_offset=2.0),
        options=SimulationOptions(backend="ode", control_period=0.01),
    )
    assert r.status == "failed" and ("start" in r.reason or "singular" in r.reason), r.reason

"""The closed-loop simulation loop: both backends, and runs that must end cleanly with a reason."""

import itertools
import math

import numpy as np
import pytest

from controllers import Controller, make_controller
from models import get_vehicle
from paths import Circle
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate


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
    from tflsim.sim.metrics import metrics, time_to_converge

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
    hovercraft = get_vehicle("hovercraft", m33=1e-9, u_max=1e300)  # the yaw rate overflows: u / m33 = inf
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


def test_a_control_period_longer_than_the_run_is_refused():
    car = get_vehicle("car")
    from paths import get_path

    track = get_path("indy")
    with pytest.raises(ValueError, match="control period 10 s is longer than the run"):
        simulate(
            car, track, make_controller("tfl", car, track), options=SimulationOptions(duration=2, control_period=10)
        )


@pytest.mark.parametrize("compiled", [False, True], ids=["python", "compiled"])
def test_leaving_the_tube_between_control_updates_ends_the_run_at_that_physics_step(compiled):
    """The car from the path on indy (s = 300 m) with the input held 2 s at a time runs off a bend
    between two control updates: the run ends at the physics step where |e| reaches the tube radius
    (not at the next update, and not 'ok'), with the row of that state last."""
    from paths import get_path

    car, track = get_vehicle("car"), get_path("indy")
    options = SimulationOptions(duration=6.0, control_period=2.0, compiled=compiled)
    result = simulate(
        car, track, make_controller("tfl", car, track), initial=InitialCondition(s=300.0), options=options
    )
    assert result.status == "failed" and result.reason.startswith("left the path's tube"), result.reason
    timestep = options.physics.timestep
    t_end = float(result.times[-1])
    assert 2.0 < t_end < 4.0  # between two control updates, on the physics step grid
    assert abs(t_end / timestep - round(t_end / timestep)) < 1e-6
    assert f"at t = {t_end:.3f} s" in result.reason
    # The last row is the first state outside the tube: one physics step earlier it was inside.
    assert abs(result.errors[-1]) >= track.tube_radius
    speed = car.params["v"]
    assert abs(result.errors[-1]) < track.tube_radius + 2 * speed * timestep
    assert np.all(np.abs(result.errors[:-1]) < track.tube_radius)
    assert math.isnan(result.inputs[-1])


@pytest.mark.parametrize(("period", "start"), [(2.0, 300.0), (0.25, 0.0), (1e-3, 0.0)])
def test_the_checks_at_every_physics_step_end_both_loops_alike(period, start):
    """The same run in the Python and the compiled loop: equal rows to the last, and equal endings."""
    from paths import get_path

    car, track = get_vehicle("car"), get_path("indy")
    runs = [
        simulate(
            car,
            track,
            make_controller("tfl", car, track),
            initial=InitialCondition(s=start, offset=2.0),
            options=SimulationOptions(duration=6.0, control_period=period, compiled=compiled),
        )
        for compiled in (False, True)
    ]
    python, fast = runs
    assert (python.status, python.reason) == (fast.status, fast.reason)
    assert python.times.tolist() == fast.times.tolist()
    np.testing.assert_allclose(fast.states, python.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.errors, python.errors, rtol=0, atol=1e-9)


def test_the_convergence_tolerance_scales_with_the_tube_so_a_run_from_the_path_converges_at_once():
    """The default job's lap from the path: MuJoCo's invariance error (about 5 cm at 50 m/s) is far
    inside 1 % of indy's 13.7 m tube, so the run counts as converged from t = 0 (a fixed 5 cm
    tolerance made it 'converge' after 33 s); the tolerance used is reported, and one given is used."""
    from paths import get_path
    from tflsim.sim.metrics import MetricsAccumulator, convergence_tolerance, metrics

    car, track = get_vehicle("car"), get_path("indy")
    lap = simulate(car, track, make_controller("tfl", car, track), options=SimulationOptions(control_period=1e-3))
    m = metrics(lap)
    assert lap.status == "ok" and m["invariance_error_m"] > 0.04  # the model's own error at this speed
    assert m["tolerance_m"] == pytest.approx(0.01 * track.tube_radius)
    assert m["tolerance_m"] == convergence_tolerance(lap.tube_radius, lap.path_length)
    # A line's tube is unbounded: the scale is then a circle as long as the line (0.8 m for 500 m).
    assert convergence_tolerance(1e12, 500.0) == pytest.approx(0.01 * 500.0 / (2 * math.pi))
    assert m["t_converge_s"] == 0.0 and m["e_max_converged_m"] == m["e_max_m"]
    tight = metrics(lap, tolerance=0.01)
    assert tight["tolerance_m"] == 0.01 and tight["t_converge_s"] != 0.0  # 1 cm: not converged from the start
    with pytest.raises(ValueError, match="positive number of metres"):
        MetricsAccumulator(tolerance=-1.0)


def test_a_control_period_that_is_not_a_whole_number_of_physics_steps_is_refused():
    """1.2 ms over 0.5 ms physics steps was rounded to 2 steps: the rows' times ran 20 % ahead of
    the simulated time. Now it is refused, naming the periods that fit."""
    car, track = get_vehicle("car"), Circle(100.0)
    with pytest.raises(ValueError, match=r"not a whole number of physics steps \(0.0005 s\): give 0.001 s or 0.0015 s"):
        simulate(
            car,
            track,
            make_controller("tfl", car, track),
            options=SimulationOptions(duration=0.1, control_period=1.2e-3),
        )
    from tflsim.sim.rules import physics_steps

    assert [physics_steps(p, 5e-4) for p in (5e-4, 1e-3, 2e-3, 0.01, 0.25)] == [1, 2, 4, 20, 500]

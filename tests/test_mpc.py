"""Model predictive path following (controllers/mpc.py): its model is the twin, its plans keep their
constraints, a failed solve is an event, and the same inputs give the same numbers."""

import math
import sys

import gymnasium
import numpy as np
import pytest

from controllers import MissingExtraError, make_controller
from controllers.mpc import ModelPredictive
from models import VEHICLES, get_vehicle
from paths import get_path
from tflsim.bench.matrix import check_names, default_matrix
from tflsim.envs.policy import ControllerPolicy
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.metrics import metrics, solve_metrics

pytestmark = pytest.mark.usefixtures("casadi_installed")


@pytest.mark.parametrize("name", list(VEHICLES))
def test_the_prediction_model_is_the_twin(name):
    """f + g u, h and dh/dx f of the CasADi model equal the twin's at random states and inputs."""
    from controllers.prediction_model import PredictionModel

    vehicle = get_vehicle(name)
    model = PredictionModel.of(vehicle)
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = rng.uniform(-3, 3, vehicle.n)
        if name == "car":
            x[3] = rng.uniform(-1.3, 1.3)  # tan(x4): away from its pole
        u = rng.uniform(-5, 5)
        speed = vehicle.v * rng.uniform(0.2, 1.5)
        twin = get_vehicle(name, v=speed)
        np.testing.assert_allclose(np.asarray(model.xdot(x, u, speed)).ravel(), twin.xdot(x, u), rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(model.output(x, speed)).ravel(), twin.output(x), rtol=0, atol=1e-12)
        rate = np.asarray(model.output_rate(x, speed)).ravel()
        np.testing.assert_allclose(rate, twin.output_velocity(x), rtol=0, atol=1e-12)


def test_the_translation_refuses_what_it_cannot_translate():
    import sympy as sp

    from controllers.prediction_model import to_casadi

    x, y = sp.symbols("x y")
    with pytest.raises(ValueError, match="symbol y"):
        to_casadi(x + y, {x: 1.0})
    with pytest.raises(ValueError, match="besselj"):
        to_casadi(sp.besselj(0, x), {x: 1.0})
    assert float(to_casadi(sp.sqrt(x) + sp.atan2(x, 2) / x, {x: 4.0})) == pytest.approx(2 + math.atan2(4, 2) / 4)


def test_the_path_interpolants_are_the_path():
    """Point and tangent of the B-spline interpolants against the path's own spline, on and between samples."""
    from controllers.prediction_model import PathGeometry

    path = get_path("indy")
    geometry = PathGeometry.of(path)
    for s in np.linspace(0, 2 * path.length, 997):
        point, tangent = (np.asarray(v).ravel() for v in geometry.frame(s))
        frame = path.frenet(np.array(s % path.length))
        assert np.linalg.norm(point - np.asarray(frame["point"]).ravel()) < 1e-4  # m, on a 2.9 km track
        assert np.linalg.norm(tangent - np.asarray(frame["T"]).ravel()) < 1e-5


@pytest.mark.parametrize(
    ("name", "spec", "u_star"), [("unicycle", "circle:radius=1", 1.0), ("car", "circle:radius=100", 0.0)]
)
def test_on_a_circle_the_error_stays_below_the_cost_bound(name, spec, u_star):
    """From Gamma* the plan that stays on it (input u*: the unicycle's v kappa, the car's steering
    rate 0; w = V) costs J = r (u* / u_max)^2 (up to RK4's error on a circle, ~1e-10). IPOPT returns
    a local optimum; that it costs no more than J is checked, not assumed. Each stage's distance
    d = |y - sigma(s)| enters the cost as (d / E)^2 / N (the terminal one with weight 1), so every
    predicted distance is at most E sqrt(N cost) <= E sqrt(N (J + 1e-6)). The ode backend integrates
    the same ODE as the prediction; that the closed loop's errors stay below the same bound is a
    check (after t = 0 the vehicle is off Gamma*, where the bound is not derived)."""
    vehicle, path = get_vehicle(name), get_path(spec)
    mpc = make_controller("mpc", vehicle, path)
    o = mpc.options
    assert o["terminal_weight"] >= 1
    J = o["input_weight"] * (u_star / vehicle.input_limit) ** 2
    bound = o["max_error"] * math.sqrt(mpc.intervals * (J + 1e-6))
    mpc.reset()
    mpc.control(vehicle.state_on_path(path.position(np.array(0.0)), math.pi / 2, 1 / path.radius), 0.0)
    plan = mpc.prediction
    assert plan.cost <= J + 1e-6
    predicted = [path.project(vehicle.output(x)).distance for x in plan.states]
    assert max(map(abs, predicted)) <= o["max_error"] * math.sqrt(mpc.intervals * plan.cost) <= bound
    result = simulate(vehicle, path, mpc, options=SimulationOptions(backend="ode", duration=4.0, control_period=0.01))
    assert result.status == "ok"
    assert np.abs(result.errors).max() <= bound
    assert not np.any(mpc_failures(result))


def mpc_failures(result):
    return result.solves[:, 2] != 0


def test_input_limit_and_steering_bound_hold_at_every_step():
    """Through indy's tightest corner (curvature 0.073 1/m, where Gamma*'s steering is
    arctan(15 x 0.073) = 0.83 rad) with the steering bounded at 0.7 rad: the ode backend has no joint
    limits, so the MPC alone keeps the bound, and both it and the rate limit are reached."""
    car = get_vehicle("car", max_steer=0.7)
    path = get_path("indy")
    mpc = make_controller("mpc", car, path)
    planned = []  # what the plan asks for, before the controller's own clipping
    clip = mpc.saturate
    mpc.saturate = lambda raw, *args, **kwargs: planned.append(raw) or clip(raw, *args, **kwargs)
    result = simulate(
        car,
        path,
        mpc,
        initial=InitialCondition(s=1388.5, offset=1.0),
        options=SimulationOptions(backend="ode", duration=6.0, control_period=0.01),
    )
    assert np.abs(planned).max() <= car.input_limit * (1 + 1e-6)  # IPOPT keeps bounds to its tolerance
    assert np.abs(planned).max() > 0.9 * car.input_limit
    steering = np.abs(result.states[:, 3]).max()
    assert 0.69 < steering <= 0.7 + 1e-6  # IPOPT keeps bounds to its tolerance
    assert result.status == "ok" and not np.any(mpc_failures(result))


def test_the_trailer_keeps_its_hitch_angle():
    """The hitch bound |x3 - x4| <= max_hitch (0.3 rad here) holds at every step from a start offset
    that the unconstrained plan turns in on harder."""
    trailer = get_vehicle("trailer", max_hitch=0.3)
    path = get_path("sine")
    mpc = make_controller("mpc", trailer, path)
    result = simulate(
        trailer, path, mpc, initial=InitialCondition(offset=5.0), options=SimulationOptions(duration=15.0)
    )
    hitch = result.states[:, 2] - result.states[:, 3]
    assert np.abs(hitch).max() <= 0.3 + 1e-3
    assert np.abs(hitch).max() > 0.25  # the bound is active
    assert result.status == "ok"
    assert abs(result.errors[-1]) < 0.1 * 5.0


def test_a_failed_solve_is_flagged_and_the_run_goes_on():
    """A start folded past the jackknife bound (hitch 2.0 rad > pi/2): the hitch cannot come back
    within the first interval at the yaw-rate limit, so the first solves are infeasible. They are
    flagged and counted, the run goes on with the previous plan's input (zero before any plan), and
    once the bound is reachable the solves succeed again."""
    trailer = get_vehicle("trailer")
    path = get_path("sine")
    state = (trailer.params["L"], 0.0, 1.0, -1.0)  # trailer axle at the origin, on the path's start
    result = simulate(
        trailer,
        path,
        make_controller("mpc", trailer, path),
        initial=InitialCondition(state=state),
        options=SimulationOptions(duration=3.0),
    )
    failed = mpc_failures(result)
    assert result.status == "ok"
    assert failed[0] and failed.sum() >= 2
    assert not failed[-10:].any()
    assert result.inputs[0] == 0.0
    m = metrics(result)
    assert m["solver_failures"] == failed.sum() and m["solves"] == len(failed)


def test_a_solve_stopped_short_is_a_failure_too():
    vehicle, path = get_vehicle("unicycle"), get_path("circle:radius=1")
    mpc = make_controller("mpc", vehicle, path, max_iterations=1)
    result = simulate(vehicle, path, mpc, initial=InitialCondition(offset=0.2), options=SimulationOptions(duration=0.5))
    assert all(status == "Maximum_Iterations_Exceeded" for _, _, _, status in mpc.solves)
    assert metrics(result)["solver_failures"] == len(mpc.solves) == 10


def test_same_inputs_same_numbers():
    vehicle, path = get_vehicle("hovercraft"), get_path("indy:scale=0.5")

    def run():
        mpc = make_controller("mpc", vehicle, path)
        result = simulate(
            vehicle, path, mpc, initial=InitialCondition(offset=0.5), options=SimulationOptions(duration=2.0)
        )
        return result, [status for *_, status in mpc.solves]

    (a, status_a), (b, status_b) = run(), run()
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.inputs, b.inputs)
    np.testing.assert_array_equal(a.solves[:, [0, 2]], b.solves[:, [0, 2]])  # wall times differ
    assert status_a == status_b


def test_solve_metrics_hand_worked():
    solves = np.array([[0.0, 0.002, 0], [0.05, 0.004, 1], [0.1, 0.003, 0], [0.15, 0.010, 0]])
    m = solve_metrics(solves)
    assert m["solves"] == 4 and m["solver_failures"] == 1
    assert m["solve_ms_median"] == pytest.approx(3.5)
    assert m["solve_ms_max"] == pytest.approx(10.0)
    assert m["solve_ms_p99"] == pytest.approx(10.0 - 0.03 * (10.0 - 4.0))  # numpy's linear interpolation
    assert m["realtime_factor"] == pytest.approx(m["solve_ms_p99"] / 50.0)
    empty = solve_metrics(np.zeros((0, 3)))
    assert empty["solves"] == 0 and math.isnan(empty["solve_ms_median"]) and math.isnan(empty["realtime_factor"])


def test_the_recording_keeps_the_solves(tmp_path):
    from tflsim.recording.reader import read_recording
    from tflsim.recording.rrd import write_recording

    vehicle, path = get_vehicle("unicycle"), get_path("circle:radius=1")
    result = simulate(vehicle, path, make_controller("mpc", vehicle, path), options=SimulationOptions(duration=0.5))
    out = write_recording(result, path, tmp_path / "mpc.rrd", vehicle=vehicle, properties={})
    back = read_recording(out).result
    np.testing.assert_array_equal(back.solves, result.solves)
    assert metrics(back) == pytest.approx(metrics(result), nan_ok=True)


def test_as_a_gym_policy():
    env = gymnasium.make("tflsim/Unicycle-v0", path="circle:radius=1", control_period=0.01)
    policy = ControllerPolicy.for_env(env, "mpc")
    _, info = env.reset(seed=1)
    errors = []
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(policy(None, info))
        errors.append(info["cross_track_error"])
        if terminated or truncated:
            break
    assert not terminated
    assert abs(errors[-1]) < 0.01
    env.close()


def test_the_default_matrix_runs_mpc_on_every_vehicle():
    cases = default_matrix(scenarios=["none"], seeds=[0])
    assert {c.vehicle for c in cases if c.controller == "mpc"} == set(VEHICLES)


def test_without_casadi_the_name_says_which_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "casadi", None)  # import casadi now raises ImportError
    monkeypatch.setattr(ModelPredictive, "needs", ("mpc", "a_module_that_is_not_installed"))
    vehicle, path = get_vehicle("car"), get_path("indy")
    with pytest.raises(MissingExtraError, match=r"pip install 'tflsim\[mpc\]'"):
        make_controller("mpc", vehicle, path)
    with pytest.raises(MissingExtraError, match=r"tflsim\[mpc\]"):
        check_names(default_matrix(vehicles=["car"], controllers=["mpc"], scenarios=["none"], seeds=[0]))
    assert all(c.controller != "mpc" for c in default_matrix(scenarios=["none"], seeds=[0]))
    from controllers.prediction_model import casadi_module

    with pytest.raises(MissingExtraError, match=r"tflsim\[mpc\]"):
        casadi_module()


def test_bound_violations_hand_worked():
    from tflsim.sim.metrics import bound_violations

    trailer = get_vehicle("trailer", max_hitch=0.5)
    hitches = [0.2, 0.6, -0.9, 0.5 + 1e-7]  # x3 - x4: within, 0.1 over, 0.4 under, within tolerance
    states = np.array([[0.0, 0.0, h, 0.0] for h in hitches])
    assert bound_violations(states, trailer.linear_bounds()) == {
        "bound_violation_steps": 2,
        "bound_violation_max": pytest.approx(0.4),
    }
    unicycle = get_vehicle("unicycle")
    none = bound_violations(np.zeros((3, 3)), unicycle.linear_bounds())
    assert none["bound_violation_steps"] == 0 and math.isnan(none["bound_violation_max"])


def test_tflsim_run_with_mpc_prints_and_records_its_solves(capsys, tmp_path):
    from tflsim.cli import main

    out = tmp_path / "mpc.rrd"
    argv = ["run", "unicycle", "circle:radius=1", "--controller", "mpc", "--duration", "0.5", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "solves                 10" in printed and "solve_ms_p99" in printed
    assert main(["play", str(out), "--summary"]) == 0
    assert "solver_failures        0" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["lqr", "stanley", "mpc"])
def test_noise_at_an_open_path_s_start_is_no_singularity(name):
    """Measurement noise at the first point of an open path puts the measured output behind the
    start half the time; that is no singular law (the run used to end at t = 0)."""
    car, path = get_vehicle("car"), get_path("indy-graph")
    result = simulate(
        car,
        path,
        make_controller(name, car, path),
        options=SimulationOptions(duration=0.5, scenario="noise", seed=0, control_period=2e-3),
    )
    assert result.status == "ok", result.reason


@pytest.mark.parametrize("name", ["lqr", "mpc"])
def test_noise_at_an_open_path_s_far_end_lets_the_run_finish(name):
    """The measured point passes the far end a step before the true one: the run still ends as
    finished by the simulator's rule on the true state (it used to end "singular" just short)."""
    vehicle, path = get_vehicle("unicycle"), get_path("line:length=20")
    result = simulate(
        vehicle,
        path,
        make_controller(name, vehicle, path),
        options=SimulationOptions(backend="ode", scenario="noise:position=0.1", seed=3, control_period=0.01),
    )
    assert (result.status, result.reason) == ("ok", "reached the end of the path")


def test_the_env_s_projection_before_reset_is_none():
    env = gymnasium.make("tflsim/Unicycle-v0", compiled=False)
    assert env.unwrapped.projection is None
    env.close()


def test_bench_says_when_it_leaves_mpc_out(monkeypatch, capsys, tmp_path):
    from tflsim.cli import main

    monkeypatch.setattr(ModelPredictive, "needs", ("mpc", "a_module_that_is_not_installed"))
    argv = ["bench", "--vehicles", "unicycle", "--paths", "circle:radius=1", "--scenarios", "none"]
    assert main([*argv, "--seeds", "0", "--duration", "0.1", "--out", str(tmp_path / "out")]) == 0
    assert "mpc left out: pip install 'tflsim[mpc]'" in capsys.readouterr().err

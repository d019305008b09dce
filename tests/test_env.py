"""The gymnasium environments: env checker, seeded determinism, the simulator's numbers through the env."""

import re
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tflsim  # noqa: F401  (registers the ids)
from controllers import make_controller
from models import PhysicsOptions
from tflsim.envs.policy import ControllerPolicy
from tflsim.kernels import closed_loop as loop
from tflsim.recording.rrd import read_recording
from tflsim.runs.simulation import InitialCondition, SimulationOptions, simulate
from tflsim.sim.metrics import metrics

IDS = ["tflsim/Unicycle-v0", "tflsim/Car-v0", "tflsim/Hovercraft-v0", "tflsim/Trailer-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_env_checker_passes_with_no_warning(env_id, offscreen_gl):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning of the checker fails the test
        check_env(env.unwrapped, skip_render_check=False)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    assert env.observation_space.dtype == np.float32 and env.spec.max_episode_steps == 3000
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.std() > 1  # not a blank image
    env.close()


def _episode(env, seed, steps=300):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * 0.2)
        trace.append(np.r_[obs, reward, terminated, truncated, info["true_state"]])
        if terminated or truncated:
            break
    return trace


@pytest.mark.parametrize("scenario", ["none", "noise+gusts:every=0.5,start=0.2"])
def test_the_same_seed_gives_a_bit_identical_episode(scenario):
    a = gym.make("tflsim/Car-v0", path="circle:radius=100", scenario=scenario)
    b = gym.make("tflsim/Car-v0", path="circle:radius=100", scenario=scenario)
    first, again = _episode(a, 7), _episode(b, 7)
    assert len(first) == len(again) and all(np.array_equal(x, y) for x, y in zip(first, again))
    other = _episode(b, 8)
    assert not np.array_equal(first[0], other[0])  # another seed, another start


def test_reset_draws_documented_starts():
    env = gym.make("tflsim/Car-v0", path="circle:radius=100", offset_range=2.0, heading_range=0.2).unwrapped
    offsets = []
    for seed in range(40):
        obs, _ = env.reset(seed=seed)
        offsets.append(obs[0])
        assert abs(env.initial.heading_offset) <= 0.2 and 0.0 <= env.initial.s < env.path.length
    assert max(np.abs(offsets)) <= 2.0 + 1e-9 and np.std(offsets) > 0.5  # U(-2, 2): std 1.15


@pytest.mark.parametrize("compiled", [False, True])
def test_tfl_through_the_env_equals_tflsim_run(compiled):
    env = gym.make(
        "tflsim/Car-v0",
        path="circle:radius=150",
        control_period=1e-3,
        time_limit=4.0,
        compiled=compiled,
        normalize_action=False,  # the input itself: applied exactly as the controller gives it
        max_episode_steps=-1,  # the env's own time limit: 4,000 steps here
    )
    policy = ControllerPolicy.for_env(env, "tfl")
    obs, info = env.reset(seed=3, options={"offset": 1.0, "heading_offset": 0.05, "s": 20.0})
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        if terminated or truncated:
            break
    assert truncated and info["reason"] == "time limit"
    through_env = env.unwrapped.episode_result()
    base = env.unwrapped
    direct = simulate(
        base.vehicle,
        base.path,
        make_controller("tfl", base.vehicle, base.path),
        initial=InitialCondition(s=20.0, offset=1.0, heading_offset=0.05),
        options=SimulationOptions(duration=4.0, control_period=1e-3, compiled=False),
    )
    # The Python step is the Python loop's, bit for bit; the compiled step sums in another order.
    tolerance = 1e-9 if compiled else 0.0
    np.testing.assert_allclose(through_env.errors, direct.errors, rtol=0, atol=tolerance)
    np.testing.assert_allclose(through_env.states, direct.states, rtol=0, atol=tolerance)
    a, b = metrics(through_env), metrics(direct)
    for name in a:
        if name != "steps_per_s":  # wall clock
            assert a[name] == pytest.approx(b[name], rel=0, abs=tolerance, nan_ok=True), name


def _compared_episodes(env_id, steps, scale, **options):
    """The same seeded episode stepped compiled and in Python: (compiled, python) traces and envs."""
    traces, envs = [], []
    for compiled in (True, False):
        env = gym.make(env_id, compiled=compiled, control_period=1e-3, max_episode_steps=-1, **options)
        obs, info = env.reset(seed=5)
        env.action_space.seed(5)
        trace = [np.r_[obs, info["time"], info["progress"], info["s"], info["true_state"], info["output"]]]
        for _ in range(steps):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * scale)
            projection = env.unwrapped.projection
            trace.append(
                np.r_[obs, reward, terminated, truncated, info["time"], info["progress"], info["s"],
                      info["true_state"], info["output"], projection.u, projection.segment, projection.point]
            )  # fmt: skip
            if terminated or truncated:
                break
        traces.append((trace, info["reason"]))
        envs.append(env.unwrapped)
    return traces, envs


@pytest.mark.parametrize(
    ("env_id", "options", "steps", "scale", "reason"),
    [
        ("tflsim/Unicycle-v0", {}, 300, 0.2, ""),
        ("tflsim/Car-v0", {"path": "circle:radius=100"}, 300, 0.2, ""),
        ("tflsim/Car-v0", {"path": "circle:radius=100", "physics": PhysicsOptions(actuation="joint")}, 300, 0.2, ""),
        ("tflsim/Hovercraft-v0", {"include_state": True}, 300, 0.2, ""),
        ("tflsim/Trailer-v0", {}, 300, 0.2, ""),
        ("tflsim/Car-v0", {"path": "circle:radius=30"}, 10_000, 1.0, "left the path's tube"),
        ("tflsim/Unicycle-v0", {"path": "line:length=3"}, 10_000, 0.0, "reached the end of the path"),
        ("tflsim/Car-v0", {"path": "circle:radius=100", "time_limit": 0.2}, 10_000, 0.1, "time limit"),
    ],
)
def test_the_compiled_step_equals_the_python_step(env_id, options, steps, scale, reason):
    ((fast, fast_reason), (python, python_reason)), (compiled_env, python_env) = _compared_episodes(
        env_id, steps, scale, **options
    )
    assert compiled_env._batch is not None and python_env._batch is None
    assert len(fast) == len(python) and fast_reason == python_reason and reason in fast_reason
    for a, b in zip(fast, python):
        # rtol: one float32 rounding of the observation (float64 values 1e-9 apart can round apart).
        np.testing.assert_allclose(a, b, rtol=2**-23, atol=1e-9)
    a, b = compiled_env.episode_result(), python_env.episode_result()
    assert a.reason == b.reason and a.status == b.status and a.times.shape == b.times.shape
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.errors, b.errors, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(np.isnan(a.inputs), np.isnan(b.inputs))


def test_compiled_true_names_why_it_does_not_apply():
    with pytest.raises(ValueError, match="ode backend"):
        gym.make("tflsim/Car-v0", backend="ode", compiled=True)
    with pytest.raises(ValueError, match="scenario"):
        gym.make("tflsim/Car-v0", scenario="stall", compiled=True)
    assert gym.make("tflsim/Car-v0", scenario="stall").unwrapped._task is None  # auto: the Python step
    assert gym.make("tflsim/Car-v0").unwrapped._task is not None  # auto: compiled


def test_leaving_the_tube_terminates_and_an_open_path_end_truncates():
    env = gym.make("tflsim/Unicycle-v0", path="circle:radius=2", backend="ode", heading_range=0.0)
    env.reset(seed=0, options={"offset": 0.0, "heading_offset": 1.5})  # heading straight out of the circle
    for _ in range(1000):
        _, _, terminated, truncated, info = env.step(np.array([0.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated and "tube" in info["reason"]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))
    line = gym.make("tflsim/Unicycle-v0", path="line:length=5", backend="ode", control_period=0.05)
    line.reset(seed=0, options={"offset": 0.0, "heading_offset": 0.0})
    for _ in range(1000):
        _, _, terminated, truncated, info = line.step(np.array([0.0]))
        if terminated or truncated:
            break
    assert truncated and not terminated and info["reason"] == "reached the end of the path"


def test_reward_is_one_less_the_weighted_error_over_its_scale_and_the_effort():
    env = gym.make(
        "tflsim/Unicycle-v0",
        path="line:length=100",
        backend="ode",
        control_period=0.1,
        error_weight=2.0,
        effort_weight=0.5,
    )
    env.reset(seed=0, options={"offset": 0.5, "heading_offset": 0.0})
    _, reward, _, _, info = env.step(np.array([0.2]))  # a normalised action: 0.2 x the limit, 1 rad/s
    scale = env.unwrapped.path.tube_radius / 10  # the default error scale
    # A hand-worked step: |e| ~0.5 m, effort 0.5 x 0.2^2 = 0.02.
    assert reward == pytest.approx(1.0 - 2.0 * abs(info["cross_track_error"]) / scale - 0.5 * 0.2**2, rel=1e-12)
    assert 0.45 < abs(info["cross_track_error"]) < 0.55 and env.unwrapped.task.action_limit == 5.0
    assert env.unwrapped.task.reward_parameters == (2.0, 0.5, scale, 5.0)


def test_a_distance_beyond_the_error_scale_counts_as_at_it():
    from tflsim.sim.rules import step_reward

    assert step_reward(1.0, 0.0, 3.0, 0.0, 2.0, 1.0) == 0.0
    assert step_reward(1.0, 0.0, float("nan"), 0.0, 2.0, 1.0) == 0.0
    assert step_reward(0.5, 0.0, -1.0, 0.0, 2.0, 1.0) == pytest.approx(0.75)
    assert step_reward(1.0, 0.25, 0.0, -2.0, 2.0, 4.0) == pytest.approx(1.0 - 0.25 * 0.25)


def test_rerun_render_mode_records_each_episode(tmp_path):
    pattern = str(tmp_path / "episode-{episode}.rrd")
    env = gym.make("tflsim/Unicycle-v0", path="circle:radius=5", render_mode="rerun", rrd_path=pattern, time_limit=1.0)
    policy = ControllerPolicy.for_env(env, "tfl")
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs, info))
            done = terminated or truncated
    env.close()
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["episode-1.rrd", "episode-2.rrd"]
    recorded = read_recording(tmp_path / "episode-2.rrd").result
    assert recorded.times[-1] == pytest.approx(1.0) and recorded.reason == "time limit"


def test_module_id_form_works_without_importing_tflsim():
    code = (
        "import gymnasium; env = gymnasium.make('tflsim:tflsim/Unicycle-v0', backend='ode'); "
        "print(env.reset(seed=0)[0].shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "(8,)"  # e, heading error, speed, 4 curvatures, xi_2 (xi_1 is e)


def test_standard_vector_wrappers_run_the_env():
    envs = gym.make_vec("tflsim/Car-v0", num_envs=3, vectorization_mode="sync", path="circle:radius=100")
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, envs.single_observation_space.shape[0])
    for _ in range(5):
        obs, rewards, terminated, truncated, _ = envs.step(np.zeros((3, 1)))
    assert rewards.shape == (3,) and not (terminated | truncated).any() and not np.array_equal(obs[0], obs[1])
    envs.close()


def test_tfl_through_the_env_equals_tflsim_run_under_a_measured_stall():
    stall = "stall:start=0.5,duration=1,speed=0.3,measured=1"
    env = gym.make(
        "tflsim/Car-v0",
        path="circle:radius=150",
        control_period=1e-3,
        time_limit=2.0,
        scenario=stall,
        normalize_action=False,
    )
    policy = ControllerPolicy.for_env(env, "tfl")
    obs, info = env.reset(seed=0, options={"offset": 0.5, "heading_offset": 0.0, "s": 0.0})
    speeds = []
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        speeds.append(obs[2])
        if terminated or truncated:
            break
    base = env.unwrapped
    direct = simulate(
        base.vehicle,
        base.path,
        make_controller("tfl", base.vehicle, base.path),
        initial=InitialCondition(offset=0.5),
        options=SimulationOptions(duration=2.0, control_period=1e-3, scenario=stall),
    )
    assert np.array_equal(env.unwrapped.episode_result().errors, direct.errors)
    assert min(speeds) == pytest.approx(0.3 * 50.0, rel=0.01)  # the observed speed sees the stall


def test_non_finite_actions_are_refused():
    env = gym.make("tflsim/Unicycle-v0", backend="ode")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="not a finite number"):
        env.step(np.array([np.nan]))


def test_any_controller_acts_in_the_trailer_env():
    env = gym.make("tflsim/Trailer-v0", backend="ode", time_limit=2.0)
    policy = ControllerPolicy.for_env(env, "tfl")  # the trailer's approximate law (Remark 4.4.2)
    obs, info = env.reset(seed=0)
    obs, _, terminated, _, info = env.step(policy(obs, info))
    assert not terminated and not policy.controller.is_tfl


def test_the_compiled_step_hands_a_failed_warm_start_to_the_cold_projection():
    env = gym.make("tflsim/Car-v0", path="indy", compiled=True).unwrapped
    env.reset(seed=2)
    for _ in range(5):
        env.step(np.array([0.01]))
    batch = env._batch
    warm = (float(batch.u_path[0]), int(batch.seg[0]), float(batch.dist[0]), float(batch.progress[0]))
    batch.u_path[0] += 3.0  # as if the warm start had failed far from the foot
    batch.seg[0] = (batch.seg[0] + 2) % len(env.path.breaks[:-1])
    batch.progress[0] -= 1.0
    batch.code[0] = loop.NEEDS_COLD
    batch._hand_back(1)  # what env_step's return of one cold projection triggers
    assert batch.code[0] == loop.RUNNING
    assert float(batch.u_path[0]) == pytest.approx(warm[0], abs=1e-9) and int(batch.seg[0]) == warm[1]
    assert float(batch.dist[0]) == pytest.approx(warm[2], abs=1e-9)
    # Progress: the cold foot's arc length against the last one (the wrong foot's step is undone).
    assert float(batch.progress[0]) == pytest.approx(warm[3] - 1.0, abs=1e-9)


# Actions the (1,) action space does not contain: refused, as gymnasium's Box.contains refuses them.
WRONG_SHAPES = {
    "too long": np.array([0.1, 0.2, 0.3]),
    "too long with a nan": np.array([0.1, np.nan]),
    "empty": np.zeros(0),
    "2-D": np.array([[0.1]]),
    "scalar": 0.1,
    "0-d array": np.array(0.1),
    "list too long": [0.1, 0.2],
}


@pytest.mark.parametrize("action", WRONG_SHAPES.values(), ids=WRONG_SHAPES.keys())
def test_an_action_of_another_shape_is_refused_naming_both_shapes(action):
    env = gym.make("tflsim/Unicycle-v0", backend="ode")
    env.reset(seed=0)
    shape = np.shape(action)
    expected = rf"action must have the action space's shape \(1,\), got shape {re.escape(str(shape))}"
    with pytest.raises(ValueError, match=expected):
        env.step(action)


@pytest.mark.parametrize(
    "action", [["0.1"], np.array(["0.1"]), np.array([0.1 + 1j]), [None], None, {"u": 0.1}], ids=repr
)
def test_an_action_that_is_not_real_numbers_is_refused(action):
    env = gym.make("tflsim/Unicycle-v0", backend="ode")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be real numbers of the action space's shape \(1,\), got"):
        env.step(action)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("kind", ["float64", "float32", "list"])
def test_non_finite_actions_are_refused_naming_the_value(value, kind):
    env = gym.make("tflsim/Unicycle-v0", backend="ode")
    env.reset(seed=0)
    action = [value] if kind == "list" else np.array([value], dtype=kind)
    with pytest.raises(ValueError, match=rf"action\[0\] = {value} is not a finite number; nothing was stepped"):
        env.step(action)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_refused_action_changes_nothing(compiled):
    """The episode goes on from its last state, as if the refused action was never given."""
    options = {"s": 0.0, "offset": 0.3, "heading_offset": 0.0}
    plain, refused = (gym.make("tflsim/Car-v0", path="indy", compiled=compiled).unwrapped for _ in range(2))
    plain.reset(seed=0, options=options)
    refused.reset(seed=0, options=options)
    for k in range(5):
        a = plain.step(np.array([0.01 * k]))
        for wrong in (np.array([0.3, 0.2, 0.1]), np.array([0.3, np.nan]), np.array([np.nan]), np.zeros(0)):
            with pytest.raises(ValueError):
                refused.step(wrong)
        b = refused.step(np.array([0.01 * k]))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]


@pytest.mark.parametrize("compiled", [True, False])
def test_correct_actions_of_any_float_kind_give_the_numbers_of_a_float64_array(compiled):
    """A list of Python floats, a float32 array (its values exactly), the space's own sample."""
    env = gym.make("tflsim/Car-v0", path="indy", compiled=compiled).unwrapped
    env.action_space.seed(3)
    samples = [env.action_space.sample() * 0.1 for _ in range(4)]
    forms = {
        "float64": [np.array([0.01]), np.array([-0.02]), *samples],
        "list": [[0.01], [-0.02], *(s.tolist() for s in samples)],
        "float32 as float64": [np.array([np.float32(0.01)]), np.array([np.float32(-0.02)]), *samples],
        "float32": [np.array([0.01], dtype=np.float32), np.array([-0.02], dtype=np.float32), *samples],
    }
    traces = {}
    for name, actions in forms.items():
        obs, info = env.reset(seed=1)
        trace = [np.r_[obs, 0.0, False, False, info["true_state"]]]
        for action in actions:
            obs, reward, terminated, truncated, info = env.step(action)
            trace.append(np.r_[obs, reward, terminated, truncated, info["true_state"]])
        traces[name] = np.array(trace)
    np.testing.assert_array_equal(traces["float64"], traces["list"])
    np.testing.assert_array_equal(traces["float32 as float64"], traces["float32"])
    assert not np.array_equal(traces["float64"], traces["float32"])  # float32's 0.01 is not float64's


def test_both_envs_take_the_same_task_options_and_resolve_them_alike():
    from tflsim.envs.task import TaskOptions
    from tflsim.envs.vector import PathFollowingVectorEnv

    given = {"control_period": 0.02, "time_limit": 12.0, "error_weight": 3.0, "lookahead": (0.0, 10.0)}
    single = gym.make("tflsim/Car-v0", **given).unwrapped
    batched = PathFollowingVectorEnv(2, "car", **given)
    assert single.task.options == batched.task.options == TaskOptions(**given)
    assert single.task.time_limit == batched.task.time_limit == 12.0
    assert (
        single.task.reward_parameters == batched.task.reward_parameters == (3.0, 0.0, single.path.tube_radius / 10, 5.0)
    )
    np.testing.assert_array_equal(single.task.lookahead, batched.task.lookahead)
    assert single.observation_space.shape == batched.single_observation_space.shape
    # The defaults resolve from the vehicle: 1.5 laps' time at the nominal speed.
    default = gym.make("tflsim/Car-v0").unwrapped.task
    assert default.options == TaskOptions()
    assert default.time_limit == pytest.approx(1.5 * default.path.length / default.nominal_speed)
    assert default.nominal_speed == pytest.approx(50.0, rel=1e-9)  # the car's v, on the path


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"eror_weight": 1.0}, r"unknown options \['eror_weight'\].*error_weight"),
        ({"control_period": 0.0}, "control_period must be > 0"),
        ({"control_period": "fast"}, "control_period must be > 0"),
        ({"time_limit": -1.0}, "time_limit must be > 0"),
        ({"offset_range": float("nan")}, "offset_range must be a finite number"),
        ({"error_weight": -1.0}, "error_weight must be a finite number >= 0"),
        ({"random_start": True, "heading_range": True}, "heading_range must be a finite number"),
        ({"lookahead": [0.0, float("inf")]}, "lookahead must be a sequence of finite distances"),
    ],
)
def test_bad_task_options_are_refused_by_both_envs_naming_the_option(options, message):
    from tflsim.envs.env import PathFollowingEnv
    from tflsim.envs.vector import PathFollowingVectorEnv

    with pytest.raises((TypeError, ValueError), match=message):
        PathFollowingEnv("unicycle", **options)
    with pytest.raises((TypeError, ValueError), match=message):
        PathFollowingVectorEnv(2, "unicycle", **options)


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("env_id", IDS)
def test_infos_hold_small_values_only(env_id, compiled):
    """A vector env copies (DummyVecEnv) or pickles (SubprocVecEnv) every info every step: numbers,
    short strings and arrays of a state's size, a few hundred bytes; the path and its projection
    are the env's (the info carried the path once, 205 KB pickled)."""
    import pickle

    env = gym.make(env_id, compiled=compiled)
    _, info = env.reset(seed=1)
    infos = [info]
    for _ in range(3):
        infos.append(env.step(env.action_space.sample() * 0.1)[4])
    for info in infos:
        for key, value in info.items():
            assert isinstance(value, (int, float, bool, str, np.ndarray)), (key, type(value))
            if isinstance(value, np.ndarray):
                assert value.size <= 16, key
        assert len(pickle.dumps(info)) < 1024
    assert env.unwrapped.projection.distance == pytest.approx(info["cross_track_error"])
    env.close()

"""The batched vector environment: gymnasium's vector API, the single env's numbers, autoreset."""

import multiprocessing
import os
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import tflsim  # noqa: F401  (registers the ids)
from models import PhysicsOptions
from paths.projection import cold_project
from tflsim.envs.vector import PathFollowingVectorEnv, _outcome, _take_actions
from tflsim.kernels import closed_loop as loop
from tflsim.kernels.env_batch import EnvBatch, ShardedStep, project_points
from tflsim.runs.simulation import InitialCondition
from tflsim.sim.rules import TIME_LIMIT


def make(count, **options):
    return gym.make_vec("tflsim/Car-v0", num_envs=count, vectorization_mode="vector_entry_point", **options)


def test_make_vec_gives_the_batched_env():
    envs = make(4, path="circle:radius=100")
    assert isinstance(envs, PathFollowingVectorEnv)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, 9) and envs.single_observation_space.contains(obs[0])
    assert envs.action_space.shape == (4, 1)


def test_observations_equal_the_single_envs():
    starts = {
        "s": np.array([0.0, 40.0, 90.0]),
        "offset": np.array([0.5, -0.3, 0.0]),
        "heading_offset": np.array([0.02, 0.0, -0.03]),
    }
    envs = make(3, path="indy", control_period=1e-3)
    batched, _ = envs.reset(seed=0, options=starts)
    actions = np.array([[0.02], [-0.01], [0.0]])
    singles = []
    for i in range(3):
        # The vector env's vehicles are a fleet's (joint servos): the single env on the same physics.
        env = gym.make("tflsim/Car-v0", path="indy", control_period=1e-3, physics=PhysicsOptions(actuation="joint"))
        obs, _ = env.reset(seed=0, options={key: float(value[i]) for key, value in starts.items()})
        trace = [obs]
        for _ in range(40):
            obs, *_ = env.step(actions[i])
            trace.append(obs)
        singles.append(np.array(trace))
    trace = [batched]
    for _ in range(40):
        batched, rewards, terminated, truncated, _ = envs.step(actions)
        assert not (terminated | truncated).any() and np.all(np.isfinite(rewards))
        trace.append(batched)
    trace = np.array(trace)
    for i in range(3):
        assert np.allclose(trace[:, i], singles[i], rtol=1e-9, atol=1e-9), i


def test_the_same_seed_gives_the_same_batch():
    a, b = make(5, path="circle:radius=100"), make(5, path="circle:radius=100")
    first, _ = a.reset(seed=11)
    again, _ = b.reset(seed=11)
    assert np.array_equal(first, again)
    for _ in range(20):
        first, ra, *_ = a.step(np.full((5, 1), 0.01))
        again, rb, *_ = b.step(np.full((5, 1), 0.01))
    assert np.array_equal(first, again) and np.array_equal(ra, rb)


def test_random_starts_are_one_draw_and_one_placing_per_vehicle():
    # The batch draws and places all its starts at once: the numbers, states and projections of
    # one draw per vehicle and quantity (as the single env draws) placed one at a time.
    envs = make(6, path="indy", offset_range=0.8, heading_range=0.05)
    envs.reset(seed=21)
    rng, _ = gym.utils.seeding.np_random(21)
    path, vehicle = envs.unwrapped.path, envs.unwrapped.vehicle
    (_, batch), *_ = envs.unwrapped._batches
    for i in range(6):
        offset, heading, s = rng.uniform(-0.8, 0.8), rng.uniform(-0.05, 0.05), rng.uniform(0.0, path.length)
        x = InitialCondition(s=s, offset=offset, heading_offset=heading).resolve(vehicle, path)
        p = path.project(vehicle.output(x), near_s=s)
        assert np.allclose(batch.x[i], x, rtol=0, atol=1e-9)
        assert batch.s_last[i] == pytest.approx(p.s, abs=1e-9) and batch.dist[i] == pytest.approx(p.distance, abs=1e-9)
        assert batch.slip_limit[i] == pytest.approx(
            batch.task.max_slip_ratio * np.hypot(*vehicle.fgh(x)[0][:2]), rel=1e-12
        )


def test_a_finished_sub_env_resets_on_the_next_step():
    envs = gym.make_vec(
        "tflsim/Unicycle-v0",
        num_envs=2,
        vectorization_mode="vector_entry_point",
        path="circle:radius=2",
        offset_range=0.2,
        heading_range=0.0,
    )
    envs.reset(seed=0, options={"offset": np.array([0.0, -1.9]), "heading_offset": np.array([0.0, -1.5])})
    steps = 0
    while steps < 200:
        obs, rewards, terminated, truncated, _ = envs.step(np.zeros((2, 1)))
        steps += 1
        if terminated[1]:
            break
    assert terminated[1] and not terminated[0] and not truncated.any() and steps < 50
    obs, rewards, terminated, truncated, _ = envs.step(np.zeros((2, 1)))
    assert rewards[1] == 0.0 and not (terminated[1] or truncated[1]) and abs(obs[1, 0]) <= 0.2  # a fresh start


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="num_envs"):
        PathFollowingVectorEnv(0)
    envs = make(2, path="circle:radius=100")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        envs.step(np.array([[np.nan], [0.0]]))
    with pytest.raises(ValueError, match="unknown"):
        envs.reset(options={"speed": [1, 2]})
    with pytest.raises(ValueError, match="'offset' needs 2 numbers, one per sub-environment"):
        envs.reset(options={"offset": [0.1, 0.2, 0.3]})
    column, _ = envs.reset(seed=1, options={"offset": np.array([[0.1], [-0.2]])})  # (N, 1) is N numbers
    flat, _ = envs.reset(seed=1, options={"offset": np.array([0.1, -0.2])})
    assert np.array_equal(column, flat)


@pytest.fixture(params=["numba threads", "python threads"])
def thread_kind(request, monkeypatch):
    """Shards on numba's threads, or on Python's (where numba's layer is not thread-safe)."""
    if request.param == "python threads":
        monkeypatch.setattr(ShardedStep, "usable", staticmethod(lambda: False))
    return request.param


def test_threads_give_the_same_batch(thread_kind):
    one, two = make(7, path="circle:radius=100"), make(7, path="circle:radius=100", threads=2)
    a, _ = one.reset(seed=3)
    b, _ = two.reset(seed=3)
    assert np.array_equal(a, b)
    for k in range(30):
        actions = np.full((7, 1), 0.02 * np.sin(k))
        a, ra, ta, _, _ = one.step(actions)
        b, rb, tb, _, _ = two.step(actions)
        assert np.array_equal(a, b) and np.array_equal(ra, rb) and np.array_equal(ta, tb)
    assert (two.unwrapped._sharded is None) == (thread_kind == "python threads")
    two.close()


def test_a_diverged_vehicles_last_observation_sees_its_motion():
    # A vehicle that diverges in a step is not projected again: its speed must still come from
    # the output point of its new state (a stale point gave 0).
    envs = make(3, path="circle:radius=100")
    envs.reset(seed=4)
    for _ in range(3):
        envs.step(np.zeros((3, 1)))
    ((_, batch),) = envs.unwrapped._batches
    batch.slip_limit[1] = 0.0  # any slip now ends its episode as diverged
    obs, _, terminated, _, _ = envs.step(np.zeros((3, 1)))
    assert terminated.tolist() == [False, True, False]
    assert obs[1, 2] == pytest.approx(obs[0, 2], rel=1e-3)  # ~50 m/s, like its neighbours


def test_a_failed_warm_start_is_projected_cold_in_the_step_with_shards_as_with_one_batch(thread_kind, monkeypatch):
    handed_back = []
    original = EnvBatch._hand_back
    monkeypatch.setattr(EnvBatch, "_hand_back", lambda self, count: (handed_back.append(count), original(self, count)))
    runs, feet = [], []
    for threads in (1, 2):
        # A step of one physics step: its foot is the one projected cold (with more, the later
        # physics steps of the period project warm from that foot).
        envs = make(4, path="indy", threads=threads, control_period=PhysicsOptions().timestep)
        envs.reset(seed=1, options={"s": np.array([0.0, 300.0, 600.0, 900.0]), "offset": np.zeros(4)})
        for _ in range(3):
            envs.step(np.zeros((4, 1)))
        # Vehicle 3's (the last shard's) warm start cannot converge: the step projects it cold.
        batch = envs.unwrapped._batches[-1][1]
        batch.u_path[-1] = np.nan
        runs.append([envs.step(np.full((4, 1), 0.01))])
        cold = cold_project(envs.unwrapped.path, *batch.y[-1])  # Python's search, from its output point
        feet.append((batch.u_path[-1], batch.seg[-1], batch.dist[-1], cold))
        runs[-1] += [envs.step(np.full((4, 1), 0.01)) for _ in range(4)]
    assert handed_back == []  # compiled: nothing goes back to Python
    for u, segment, distance, cold in feet:
        assert (u, segment, distance) == (cold.u, cold.segment, cold.distance)
    for (a, ra, ta, *_), (b, rb, tb, *_) in zip(*runs):
        assert np.array_equal(a, b) and np.array_equal(ra, rb) and np.array_equal(ta, tb)
    assert np.isfinite(runs[0][0][0]).all() and not runs[0][-1][2].any()  # it goes on from the cold foot


def test_start_projections_fall_back_to_python_and_refuse_bad_feet():
    envs = make(2, path="circle:radius=100")
    envs.reset(seed=0)
    task = envs.unwrapped._task
    y = np.array([[60.0, 30.0], [0.0, 0.0]])  # the centre: the compiled cold search declines it
    feet = project_points(task, y)
    for i, point in enumerate(y):
        p = cold_project(task.path, *point)
        assert (feet.u[i], feet.segment[i], feet.distance[i], feet.at_end[i]) == (p.u, p.segment, p.distance, p.at_end)
        assert feet.s[i] == p.s
    with pytest.raises(ValueError, match="both u and segment"):
        project_points(task, y, u=np.zeros(2))
    with pytest.raises(ValueError, match="one value a point"):
        project_points(task, y, u=np.zeros(3), segment=np.zeros(3, dtype=int))
    with pytest.raises(ValueError, match="segments must be below"):
        project_points(task, y, u=np.zeros(2), segment=np.array([0, 99]))


def test_the_loops_cold_fallback_is_pythons_or_leaves_the_vehicle_to_python():
    # follow, where the warm start fails (compiled loop and env step; here from no foot, NaN):
    # Python's cold foot and progress where the compiled search answers; nothing changed but the
    # output point where it declines (handed back). The car's output point is its position (x1, x2).
    envs = make(2, path="circle:radius=100")
    envs.reset(seed=0)
    task = envs.unwrapped._task
    circle = task.path
    params = np.array(list(task.vehicle.params.values()), dtype=float)
    u_path, seg, dist, at_end = np.full(2, np.nan), np.zeros(2, dtype=np.int64), np.zeros(2), np.zeros(2, dtype=bool)
    progress, s_last, y = np.array([5.0, 5.0]), np.array([10.0, 10.0]), np.zeros((2, 2))
    follow = task.module.follow
    assert follow(task.path_data, params, np.array([60.0, 30.0, 0.0, 0.0]), y, u_path, seg, dist, at_end, progress,
                  s_last, 0)  # fmt: skip
    cold = cold_project(circle, 60.0, 30.0)
    assert (u_path[0], seg[0], dist[0], at_end[0]) == (cold.u, cold.segment, cold.distance, cold.at_end)
    assert s_last[0] == cold.s and progress[0] == 5.0 + circle.travelled(10.0, cold.s)
    # The centre: the compiled cold search declines it.
    assert not follow(task.path_data, params, np.zeros(4), y, u_path, seg, dist, at_end, progress, s_last, 1)
    assert np.isnan(u_path[1]) and (seg[1], dist[1], progress[1], s_last[1]) == (0, 0.0, 5.0, 10.0)
    np.testing.assert_array_equal(y, [[60.0, 30.0], [0.0, 0.0]])


def _step_in_child(envs, connection):
    connection.send([envs.step(np.full((4, 1), 0.01))[0] for _ in range(5)])


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork()")
def test_a_forked_child_steps_the_env_on_python_threads(thread_kind):
    # GNU OpenMP terminates a forked child of a process that used it: the child must not use
    # numba's threads; and a thread pool the parent made has no threads in the child.
    envs = make(4, path="circle:radius=100", threads=2)
    envs.reset(seed=2)
    envs.step(np.zeros((4, 1)))
    context = multiprocessing.get_context("fork")
    mine, theirs = context.Pipe()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # fork() of a multi-threaded process (3.12+)
        child = context.Process(target=_step_in_child, args=(envs, theirs))
        child.start()
    got = mine.recv() if mine.poll(60) else None
    child.join(30)
    if child.exitcode is None:  # hung: do not leave it behind
        child.kill()
    assert child.exitcode == 0 and got is not None
    expected = [envs.step(np.full((4, 1), 0.01))[0] for _ in range(5)]
    assert all(np.array_equal(a, b) for a, b in zip(got, expected))
    assert (envs.unwrapped._sharded is not None) == (thread_kind == "numba threads")  # the parent's own way


def test_a_mujoco_warning_ends_only_its_sub_env_and_a_reset_starts_afresh():
    envs = make(3, path="circle:radius=100")
    first, _ = envs.reset(seed=4)
    for _ in range(3):
        envs.step(np.zeros((3, 1)))
    ((_, batch),) = envs.unwrapped._batches  # one thread: one fleet model
    batch.plant.data.qvel[batch.plant.dadr[1, 0]] = np.inf  # vehicle 1 blows up: MuJoCo warns
    _, _, terminated, truncated, _ = envs.step(np.zeros((3, 1)))
    assert terminated.tolist() == [False, True, False] and not truncated.any()
    for _ in range(5):  # the others go on (a warning is read once), vehicle 1 restarted
        _, _, terminated, truncated, _ = envs.step(np.zeros((3, 1)))
        assert not (terminated | truncated).any()
    again, _ = envs.reset(seed=4)
    assert np.array_equal(first, again)
    for _ in range(3):
        a = envs.step(np.full((3, 1), 0.01))[0]
    fresh = make(3, path="circle:radius=100")
    fresh.reset(seed=4)
    for _ in range(3):
        b = fresh.step(np.full((3, 1), 0.01))[0]
    np.testing.assert_array_equal(a, b)


def test_a_steps_outcome_is_the_shared_arrays_read_as_gymnasium_wants():
    code = np.arange(TIME_LIMIT + 1).repeat(3)  # every code the kernel gives
    rng = np.random.default_rng(0)
    reward, obs = rng.normal(size=len(code)), rng.normal(size=(len(code), 9))
    ends = (loop.RUNNING, loop.FINISHED, TIME_LIMIT)
    columns, factors = np.array([0, 1, 2, 4, 6]), np.array([1.0, 0.5, 2.0, 1.0, 0.25])
    observations, rewards, terminated, truncated = _outcome(code, reward, obs, columns, factors, ends)
    assert observations.dtype == np.float32 and np.array_equal(rewards, reward)
    assert np.array_equal(observations, (obs[:, columns] * factors).astype(np.float32))
    assert rewards is not reward and observations.flags.c_contiguous  # copies: the next step changes the shared
    assert np.array_equal(truncated, (code == loop.FINISHED) | (code == TIME_LIMIT))
    assert np.array_equal(terminated, (code != loop.RUNNING) & ~truncated)
    u = np.zeros(len(code))
    actions = np.arange(len(code), dtype=float)[:, None]  # (N, 1), checked by the step before
    assert _take_actions(actions, u, code, loop.RUNNING, 1.0, np.inf) == np.count_nonzero(code != loop.RUNNING)
    assert np.array_equal(u, actions[:, 0])
    _take_actions(actions / 10 - 1, u, code, loop.RUNNING, 3.0, 3.0)  # normalised: x 3, clipped to +-3
    assert np.array_equal(u, np.clip((actions[:, 0] / 10 - 1) * 3.0, -3.0, 3.0))


# Actions the batched action space (N, 1) does not contain, for N = 2: refused as gymnasium's
# Box.contains refuses them; (N,) too (the batched space's shape is (N,) + the single (1,)).
WRONG_SHAPES = {
    "one number per sub-env, flat": np.array([0.1, 0.2]),
    "too many sub-envs": np.zeros((3, 1)),
    "too few sub-envs": np.zeros((1, 1)),
    "too long rows": np.zeros((2, 2)),
    "3-D": np.zeros((2, 1, 1)),
    "empty": np.zeros(0),
    "scalar": 0.1,
    "list of too many rows": [[0.1], [0.2], [0.3]],
}


@pytest.mark.parametrize("actions", WRONG_SHAPES.values(), ids=WRONG_SHAPES.keys())
def test_actions_of_another_shape_are_refused_naming_both_shapes(actions):
    envs = make(2, path="circle:radius=100")
    envs.reset(seed=0)
    shape = np.shape(actions)
    expected = rf"actions must have the action space's shape \(2, 1\), got shape {re.escape(str(shape))}"
    with pytest.raises(ValueError, match=expected):
        envs.step(actions)


def test_a_flat_action_per_sub_env_is_told_how_to_reshape():
    envs = make(2, path="circle:radius=100")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"reshape it to \(2, 1\)"):
        envs.step(np.array([0.1, 0.2]))


@pytest.mark.parametrize("actions", [[["0.1"], ["0.2"]], np.zeros((2, 1), dtype=complex), [[None], [0.1]]], ids=repr)
def test_actions_that_are_not_real_numbers_are_refused(actions):
    envs = make(2, path="circle:radius=100")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be real numbers of the action space's shape \(2, 1\)"):
        envs.step(actions)


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("kind", ["float64", "float32", "list"])
def test_non_finite_actions_are_refused_naming_the_sub_env(value, kind):
    envs = make(3, path="circle:radius=100")
    envs.reset(seed=0)
    actions = [[0.0], [0.0], [value]] if kind == "list" else np.array([[0.0], [0.0], [value]], dtype=kind)
    with pytest.raises(ValueError, match=rf"actions\[2, 0\] = {value} is not a finite number; nothing was stepped"):
        envs.step(actions)


def test_refused_actions_change_nothing():
    plain, refused = make(3, path="indy"), make(3, path="indy")
    plain.reset(seed=0)
    refused.reset(seed=0)
    for k in range(5):
        actions = np.full((3, 1), 0.01 * k)
        a = plain.step(actions)
        for wrong in (np.zeros(3), np.zeros((3, 2)), np.array([[0.0], [np.nan], [0.0]]), np.zeros(0)):
            with pytest.raises(ValueError):
                refused.step(wrong)
        b = refused.step(actions)
        for x, y in zip(a[:4], b[:4]):
            np.testing.assert_array_equal(x, y)


def test_correct_actions_of_any_float_kind_give_the_numbers_of_a_float64_array():
    """Nested lists of Python floats, a float32 array (its values exactly), the space's own sample,
    a view that is not contiguous."""
    envs = make(3, path="indy")
    envs.action_space.seed(3)
    samples = [envs.action_space.sample() * 0.1 for _ in range(3)]
    base = np.array([[0.01], [-0.02], [0.0]])
    wide = np.repeat(base, 3, axis=1)  # wide[:, :1] is base as a strided view
    forms = {
        "float64": [base, *samples],
        "list": [base.tolist(), *(s.tolist() for s in samples)],
        "strided view": [wide[:, :1], *samples],
        "float32 as float64": [base.astype(np.float32).astype(np.float64), *samples],
        "float32": [base.astype(np.float32), *samples],
    }
    traces = {}
    for name, actions in forms.items():
        obs, _ = envs.reset(seed=1)
        trace = [np.c_[obs, np.zeros((3, 3))]]
        for action in actions:
            obs, reward, terminated, truncated, _ = envs.step(action)
            trace.append(np.c_[obs, reward, terminated, truncated])
        traces[name] = np.array(trace)
    np.testing.assert_array_equal(traces["float64"], traces["list"])
    np.testing.assert_array_equal(traces["float64"], traces["strided view"])
    np.testing.assert_array_equal(traces["float32 as float64"], traces["float32"])
    assert not np.array_equal(traces["float64"], traces["float32"])  # float32's 0.01 is not float64's

"""The envs as a reinforcement-learning benchmark: the reward ranks policies as the metrics do, SB3's
checker and learners take the envs, the learned policies act as controllers."""

import json
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import tflsim  # noqa: F401  (registers the ids)
from controllers import MissingExtraError, make_controller
from controllers.learned import LearnedPolicy, shipped_policy, shipped_vehicles
from models import get_vehicle
from paths import get_path
from tflsim.envs.policy import ControllerPolicy
from tflsim.runs.simulation import SimulationOptions, simulate

IDS = ["tflsim/Unicycle-v0", "tflsim/Car-v0", "tflsim/Hovercraft-v0", "tflsim/Trailer-v0"]


def _episodes(env_id, make_policy, seeds):
    """Mean (return, e_rms) of the policy's episodes on ``seeds``, the env as registered."""
    env = gym.make(env_id)
    policy = make_policy(env)
    returns, rms = [], []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        env.action_space.seed(seed)
        total, errors = 0.0, []
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs, info))
            total += reward
            errors.append(info["cross_track_error"])
            if terminated or truncated:
                break
        returns.append(total)
        rms.append(np.sqrt(np.mean(np.square(errors))))
    return float(np.mean(returns)), float(np.mean(rms))


@pytest.mark.parametrize(
    ("env_id", "slow_poles"), [("tflsim/Unicycle-v0", (-0.3, -0.4)), ("tflsim/Car-v0", (-0.3, -0.4, -0.5))]
)
def test_ordering_policies_by_return_orders_them_by_rms_error(env_id, slow_poles):
    """TFL, a detuned TFL (slow poles), pure pursuit and a random policy on fixed seeds: the
    registered episode (3,000 steps), the default reward. The random policy leaves the tube."""
    policies = {
        "tfl": lambda env: ControllerPolicy.for_env(env, "tfl"),
        "detuned tfl": lambda env: ControllerPolicy.for_env(env, "tfl", poles=slow_poles),
        "pure pursuit": lambda env: ControllerPolicy.for_env(env, "pure-pursuit"),
        "random": lambda env: lambda obs, info: env.action_space.sample(),
    }
    outcome = {name: _episodes(env_id, make, seeds=(0, 1)) for name, make in policies.items()}
    by_return = sorted(outcome, key=lambda name: -outcome[name][0])
    by_error = sorted(outcome, key=lambda name: outcome[name][1])
    assert by_return == by_error, outcome
    assert by_return[-1] == "random" and len(set(by_return)) == 4
    assert len({round(r, 6) for r, _ in outcome.values()}) == 4  # no ties: the order is the reward's


@pytest.mark.usefixtures("rl_installed")
@pytest.mark.parametrize("env_id", IDS)
def test_sb3_env_checker_passes_with_no_warning(env_id):
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id))


@pytest.mark.usefixtures("rl_installed")
def test_ppo_trains_through_the_sb3_adapter_of_the_vector_env():
    """The pipeline end to end (no claim of learning): PPO's rollouts, updates and its logged
    episodes through the batched env, with episodes short enough to end in the budget."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor

    from tflsim.envs.sb3 import BatchedVecEnv

    venv = VecMonitor(BatchedVecEnv.make("tflsim/Unicycle-v0", num_envs=4, max_episode_steps=50))
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.set_logger(Logger(None, []))  # SB3's default logger leaves a folder in the temp directory
    model.learn(512)
    assert model.num_timesteps == 512 and len(model.ep_info_buffer) >= 4
    assert all(episode["l"] <= 50 for episode in model.ep_info_buffer)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 1) and np.all(np.abs(action) <= 1)


@pytest.mark.usefixtures("rl_installed")
def test_the_adapter_gives_terminal_observations_and_time_limit_flags_as_sb3_expects():
    from tflsim.envs.sb3 import BatchedVecEnv

    venv = BatchedVecEnv.make("tflsim/Unicycle-v0", num_envs=3, max_episode_steps=5)
    venv.seed(3)
    first = venv.reset()
    again = BatchedVecEnv.make("tflsim/Unicycle-v0", num_envs=3, max_episode_steps=5)
    again.seed(3)
    assert np.array_equal(first, again.reset())  # seeded
    for _ in range(5):
        obs, rewards, dones, infos = venv.step(np.zeros((3, 1), dtype=np.float32))
        assert rewards.dtype == np.float32 and len(infos) == 3
        assert all(set(info) >= {"cross_track_error", "progress", "time"} for info in infos)
    assert dones.all()  # the step limit: truncated, not terminated
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True and info["time"] == pytest.approx(0.05)
        assert info["terminal_observation"].shape == obs[i].shape
        assert not np.array_equal(info["terminal_observation"], obs[i])  # obs is the new episode's
    assert all("terminal_observation" not in info for info in venv.step(np.zeros((3, 1)))[3])


def test_same_step_autoreset_puts_the_last_observation_in_the_info():
    envs = gym.make_vec(
        "tflsim/Car-v0", num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode="same_step",
        path="circle:radius=100", max_episode_steps=3,
    )  # fmt: skip
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    obs, infos = envs.reset(seed=0)
    for _ in range(3):
        last = obs
        obs, _, terminated, truncated, infos = envs.step(np.zeros((2, 1)))
    assert truncated.all() and not terminated.any()
    assert infos["_final_obs"].all() and infos["final_info"]["time"] == pytest.approx([0.03, 0.03])
    assert np.all(infos["time"] == 0.0)  # the new episodes'
    for i in range(2):
        assert infos["final_obs"][i].shape == obs[i].shape and not np.array_equal(infos["final_obs"][i], last[i])
    obs, _, terminated, truncated, infos = envs.step(np.zeros((2, 1)))  # the new episodes go on
    assert not (terminated | truncated).any() and "final_obs" not in infos


def test_the_vector_env_takes_the_registered_episode_length():
    envs = gym.make_vec("tflsim/Car-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert envs.max_episode_steps == 3000 and envs.task.time_limit == pytest.approx(30.0)
    unlimited = gym.make_vec("tflsim/Car-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=-1)
    assert unlimited.max_episode_steps is None and unlimited.task.time_limit == pytest.approx(1.5 * 2887.35 / 50, 1e-4)
    with pytest.raises(ValueError, match="autoreset_mode must be 'next_step' or 'same_step'"):
        gym.make_vec("tflsim/Car-v0", num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode="never")


def _random_policy_file(tmp_path, algorithm, *, env_id="tflsim/Car-v0", **options):
    """An untrained SB3 policy of ``algorithm`` saved with the description train.py writes."""
    from stable_baselines3 import PPO, SAC

    env = gym.make(env_id, **options)
    model = (PPO if algorithm == "ppo" else SAC)("MlpPolicy", env, seed=1, device="cpu")
    file = tmp_path / f"{algorithm}.zip"
    model.policy.save(str(file))
    base = env.unwrapped
    columns, factors = base.observation_layout
    description = {
        "algorithm": algorithm, "vehicle": base.vehicle.name, "control_period": base.control_period,
        "lookahead": base.task.lookahead.tolist(), "columns": columns.tolist(), "factors": factors.tolist(),
        "action_limit": base.task.action_limit, "transverse": True,
    }  # fmt: skip
    file.with_suffix(".json").write_text(json.dumps(description))
    return file, model


@pytest.mark.usefixtures("rl_installed")
@pytest.mark.parametrize("algorithm", ["ppo", "sac"])
def test_a_learned_controller_sees_the_envs_observation_and_acts_as_sb3_predicts(tmp_path, algorithm):
    """Through the env, the controller's own observation of the state equals the env's (float32),
    and its action SB3's deterministic predict() (to float32 rounding)."""
    file, model = _random_policy_file(tmp_path, algorithm, normalize_observation=True)
    env = gym.make("tflsim/Car-v0", normalize_observation=True)
    policy = ControllerPolicy.for_env(env, algorithm, policy=str(file))
    obs, info = env.reset(seed=4)
    for _ in range(200):
        action = policy(obs, info)
        np.testing.assert_allclose(policy.controller.last_observation, obs, rtol=2**-22, atol=1e-7)
        expected, _ = model.predict(obs, deterministic=True)
        assert action[0] == pytest.approx(float(expected[0]), abs=1e-6)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:  # an untrained policy may leave the tube
            break


@pytest.mark.usefixtures("rl_installed")
def test_a_learned_controller_holds_its_input_between_its_decisions(tmp_path):
    file, _ = _random_policy_file(tmp_path, "ppo")
    vehicle, path = get_vehicle("car"), get_path("indy")
    controller = make_controller("ppo", vehicle, path, policy=str(file))
    result = simulate(vehicle, path, controller, options=SimulationOptions(duration=0.2, control_period=0.002))
    inputs = result.inputs[~np.isnan(result.inputs)]
    assert len(inputs) == 100 and np.all(inputs.reshape(-1, 5) == inputs[::5, None])  # a decision per 10 ms
    for period in (0.003, 0.02):  # decisions every 12 and 20 ms: the speed observed is still the speed
        controller = make_controller("ppo", vehicle, path, policy=str(file))
        simulate(vehicle, path, controller, options=SimulationOptions(duration=0.2, control_period=period))
        assert controller.last_observation[2] == pytest.approx(50.0, rel=1e-3)


@pytest.mark.usefixtures("rl_installed")
def test_a_policy_file_of_another_vehicle_or_without_its_description_is_refused(tmp_path):
    file, _ = _random_policy_file(tmp_path, "ppo")
    with pytest.raises(ValueError, match="a policy for the car, not the unicycle"):
        make_controller("ppo", get_vehicle("unicycle"), get_path("circle:radius=5"), policy=str(file))
    with pytest.raises(ValueError, match="a ppo policy; use the controller 'ppo'"):
        make_controller("sac", get_vehicle("car"), get_path("indy"), policy=str(file))
    file.with_suffix(".json").write_text('{"algorithm": "ppo", "vehicle": NaN}')
    with pytest.raises(ValueError, match="not strict JSON"):
        make_controller("ppo", get_vehicle("car"), get_path("indy"), policy=str(file))
    file.with_suffix(".json").unlink()
    with pytest.raises(FileNotFoundError, match=r"ppo.json does not exist.*benchmarks/train.py"):
        make_controller("ppo", get_vehicle("car"), get_path("indy"), policy=str(file))


def test_without_stable_baselines3_the_names_say_which_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # as if not installed
    assert {cls.name for cls in LearnedPolicy.__subclasses__()} == {"ppo", "sac"}
    for name in ("ppo", "sac"):
        with pytest.raises(MissingExtraError, match=r"pip install 'tflsim\[rl\]'"):
            make_controller(name, get_vehicle("car"), get_path("indy"))


@pytest.mark.usefixtures("rl_installed")
@pytest.mark.parametrize("algorithm", ["ppo", "sac"])
def test_every_vehicle_has_a_shipped_policy_that_runs(algorithm):
    assert shipped_vehicles(algorithm) == ("car", "hovercraft", "trailer", "unicycle")
    import torch

    for vehicle_name in shipped_vehicles(algorithm):
        file = shipped_policy(algorithm, vehicle_name)
        # No pickled random generator: numpy 2's does not load in numpy 1.26 (the lowest admitted).
        saved = torch.load(file, weights_only=False)["data"]
        assert saved["observation_space"]._np_random is None and saved["action_space"]._np_random is None
        description = json.loads(file.with_suffix(".json").read_text())
        assert description["command"].startswith("python benchmarks/train.py") and description["commit"]
        vehicle = get_vehicle(vehicle_name)
        path = get_path({"unicycle": "circle:radius=5", "car": "indy"}.get(vehicle_name, "circle:radius=60"))
        result = simulate(vehicle, path, make_controller(algorithm, vehicle, path),
                          options=SimulationOptions(duration=1.0))  # fmt: skip
        assert result.reason != "singular" and np.isfinite(result.errors).all()


@pytest.mark.usefixtures("rl_installed")
def test_tflsim_run_and_bench_take_the_learned_controllers(tmp_path, capsys):
    from tflsim.bench.matrix import default_matrix
    from tflsim.cli import main

    out = tmp_path / "ppo.rrd"
    assert main(["run", "car", "indy", "--controller", "ppo", "--duration", "0.5", "--out", str(out)]) == 0
    assert "e_rms" in capsys.readouterr().out and out.is_file()
    cases = default_matrix(scenarios=["none"], seeds=[0])
    for name in ("ppo", "sac"):
        assert {c.vehicle for c in cases if c.controller == name} == set(shipped_vehicles(name))


_TRAIN_THEN_BENCH = """
import torch

from tflsim.bench.matrix import Case, run_matrix


def main():
    torch.set_num_threads(2)
    torch.triu(torch.randn(2048, 2048))  # torch's OpenMP team now exists in this process
    cases = [Case("car", "indy", "ppo", seed=seed, duration=0.05) for seed in (0, 1)]
    print(" ".join(row["status"] for row in run_matrix(cases, workers=2).rows))


if __name__ == "__main__":
    main()
"""


@pytest.mark.usefixtures("rl_installed")
def test_bench_workers_build_learned_policies_after_the_caller_used_torch_threads(tmp_path):
    """A bench worker forked from a process whose torch OpenMP team had run waited forever in
    torch's QR while building a learned policy (a training, then a bench, in one process)."""
    import subprocess

    script = tmp_path / "train_then_bench.py"
    script.write_text(_TRAIN_THEN_BENCH)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["ok", "ok"], done.stderr[-2000:]

"""Train PPO and SAC (stable-baselines3) on each vehicle's env, then compare them with TFL, MPC and the
baselines on fixed seeds. Needs ``pip install -e '.[rl]'`` (and ``'.[mpc]'`` for the MPC rows).

For each vehicle and algorithm: trains on ``tflsim/<Vehicle>-v0`` with its defaults and normalised
observations, through the batched vector env (:class:`tflsim.envs.sb3.BatchedVecEnv`; its vehicles
are a fleet's, on joint servos, against the single env's site servos: within the conformance
benchmark's slip of each other), logging the
learning curve (mean return and length of the last 20 episodes, every rollout); saves the policy as
``<out>/<algorithm>-<vehicle>.zip`` with its description ``.json`` (what the controller needs to act
as in training, the command and commit that made it, the budget). Then evaluates every applicable
controller and the new policies on the same seeded episodes of the env (its registered 3,000 steps,
30 s): the return, the RMS and mean cross-track error, the effort and how the episode ended.

    python benchmarks/train.py                          # every vehicle, PPO and SAC, the default budgets
    python benchmarks/train.py --vehicles car --algorithms ppo --ppo-steps 200000
    python benchmarks/train.py --evaluate-only          # compare the policies in --out

Writes the learning curves (``<curves>.csv`` and ``.png``) and the tables (``--report``, Markdown).
"""

from __future__ import annotations

import argparse
import functools
import platform
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from common import machine
from matplotlib.figure import Figure

import tflsim
from controllers import CONTROLLERS, make_controller
from controllers.learned import LearnedPolicy
from controllers.registry import applicable, controller_defaults
from tflsim.atomic import atomic_output, write_json_atomic, write_text_atomic
from tflsim.envs.policy import ControllerPolicy

VEHICLES = ("unicycle", "car", "hovercraft", "trailer")
#: Options of the env a policy trains in (the rest: the env's defaults).
TRAINING_OPTIONS = {"normalize_observation": True}


def env_id(vehicle: str) -> str:
    return f"tflsim/{vehicle.capitalize()}-v0"


class Curve:
    """The learning curve (an SB3 callback): a row at the first rollout end after every ``every``
    env steps."""

    def __init__(self, every: int) -> None:
        from stable_baselines3.common.callbacks import BaseCallback

        rows = self.rows = []
        started = time.perf_counter()

        class Log(BaseCallback):
            def _on_rollout_end(self) -> None:
                episodes = list(self.model.ep_info_buffer)[-20:]
                if episodes and (not rows or self.num_timesteps - rows[-1][0] >= every):
                    returns, lengths = [e["r"] for e in episodes], [e["l"] for e in episodes]
                    rows.append((self.num_timesteps, float(np.mean(returns)), float(np.mean(lengths)),
                                 time.perf_counter() - started))  # fmt: skip

            def _on_step(self) -> bool:
                return True

        self.callback = Log()


def train(vehicle: str, algorithm: str, *, steps: int, seed: int, envs: int, out: Path) -> tuple[list, float]:
    """Train ``algorithm`` on ``vehicle`` for ``steps`` env steps; save the policy and its description
    in ``out``. Returns (the learning curve's rows, wall time s)."""
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.vec_env import VecMonitor

    from tflsim.envs.sb3 import BatchedVecEnv

    torch.set_num_threads(1)
    count = envs if algorithm == "ppo" else 1
    venv = VecMonitor(BatchedVecEnv.make(env_id(vehicle), num_envs=count, **TRAINING_OPTIONS))
    venv.seed(seed)
    if algorithm == "ppo":
        # 16 x 256 steps a rollout: several 3,000-step episodes' worth of transitions per update.
        model = PPO("MlpPolicy", venv, n_steps=256, batch_size=256, seed=seed, device="cpu")
    else:
        model = SAC("MlpPolicy", venv, policy_kwargs={"net_arch": [64, 64]}, learning_starts=2000, seed=seed,
                    device="cpu")  # fmt: skip
    model.set_logger(Logger(None, []))  # the curve is logged here; SB3's default leaves a temp folder
    curve = Curve(every=max(1, steps // 200))
    started = time.perf_counter()
    model.learn(steps, callback=curve.callback)
    wall = time.perf_counter() - started
    base = venv.venv.env  # the batched env: its task, observation layout
    task = base.task
    file = out / f"{algorithm}-{vehicle}.zip"
    out.mkdir(parents=True, exist_ok=True)
    save_policy(model.policy, file)
    write_json_atomic(
        file.with_suffix(".json"),
        {
            "algorithm": algorithm,
            "vehicle": vehicle,
            "env_id": env_id(vehicle),
            "env_options": TRAINING_OPTIONS,
            "physics": "the vector env's fleet (joint servos)",
            "path": task.path.name,
            "control_period": task.options.control_period,
            "lookahead": task.lookahead.tolist(),
            "columns": base.observation_layout[0].tolist(),
            "factors": base.observation_layout[1].tolist(),
            "action_limit": task.action_limit,
            "transverse": True,
            "timesteps": int(model.num_timesteps),
            "train_seconds": round(wall, 1),
            "seed": seed,
            "command": "python " + " ".join(sys.argv),
            "commit": _commit(),
            "versions": {
                "tflsim": tflsim.__version__,
                "stable-baselines3": stable_baselines3.__version__,
                "torch": torch.__version__,
            },
        },
    )
    return curve.rows, wall


def save_policy(policy, file: Path) -> None:
    """Save an SB3 policy to ``file`` atomically, loadable under other numpy releases: its spaces'
    random generators are dropped first (a generator pickled by numpy 2 does not load in numpy 1.26;
    a space makes a new one when it is sampled)."""
    for space in (policy.observation_space, policy.action_space):
        space._np_random = None  # gymnasium's lazily made generator (Space.np_random)
    with atomic_output(file) as temporary:
        policy.save(str(temporary))


@functools.cache
def _commit() -> str:
    """The commit of the tree this process runs (read once, at its first call: at the start)."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def evaluate(vehicle: str, name: str, *, seeds: range, policy_dir: Path) -> list[dict]:
    """``name``'s episodes of ``vehicle``'s env on ``seeds``: return, errors, effort, end."""
    env = gym.make(env_id(vehicle))
    base = env.unwrapped
    options = controller_defaults(name, base.vehicle, base.path)
    if issubclass(CONTROLLERS[name], LearnedPolicy):
        options["policy"] = str(policy_dir / f"{name}-{vehicle}.zip")
    policy = ControllerPolicy(make_controller(name, base.vehicle, base.path, **options), env=env)
    episodes = []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        total, errors, inputs, started = 0.0, [], [], time.perf_counter()
        while True:
            action = policy(obs, info)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            errors.append(info["cross_track_error"])
            inputs.append(policy.last.u)
            if terminated or truncated:
                break
        errors, inputs = np.array(errors), np.array(inputs)
        episodes.append({
            "return": total, "steps": len(errors), "e_rms": float(np.sqrt(np.mean(errors**2))),
            "e_mean": float(np.mean(np.abs(errors))), "u_rms": float(np.sqrt(np.mean(inputs**2))),
            "left": bool(terminated), "decision_us": 1e6 * (time.perf_counter() - started) / len(errors),
        })  # fmt: skip
    env.close()
    return episodes


def plot_curves(curves: dict[tuple[str, str], list], stem: Path) -> None:
    """The learning curves as ``<stem>.csv`` and ``<stem>.png`` (one panel per vehicle)."""
    lines = ["vehicle,algorithm,timesteps,mean_return,mean_length,wall_s"]
    for (vehicle, algorithm), rows in curves.items():
        lines += [f"{vehicle},{algorithm},{t},{r:.3f},{n:.1f},{w:.1f}" for t, r, n, w in rows]
    write_text_atomic(stem.with_suffix(".csv"), "\n".join(lines) + "\n")
    vehicles = sorted({vehicle for vehicle, _ in curves}, key=VEHICLES.index)
    figure = Figure(figsize=(4 * len(vehicles), 3.6), layout="constrained")
    for k, vehicle in enumerate(vehicles):
        axis = figure.add_subplot(1, len(vehicles), k + 1)
        for (v, algorithm), rows in curves.items():
            if v == vehicle and rows:
                t, r = np.array(rows)[:, 0], np.array(rows)[:, 1]
                axis.plot(t, r, label=algorithm.upper())
        axis.set_title(vehicle)
        axis.set_xlabel("env steps")
        axis.set_ylabel("mean return (last 20 episodes)")
        axis.axhline(3000, color="0.6", lw=0.8, ls="--")  # the most an episode can return
        axis.legend()
    with atomic_output(stem.with_suffix(".png")) as temporary:
        figure.savefig(temporary, dpi=100, format="png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--vehicles", default=",".join(VEHICLES))
    parser.add_argument("--algorithms", default="ppo,sac")
    parser.add_argument("--ppo-steps", type=int, default=1_000_000)
    parser.add_argument("--sac-steps", type=int, default=100_000)
    parser.add_argument("--envs", type=int, default=16, help="PPO's batched sub-environments (SAC: 1)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-seeds", type=int, default=10, help="evaluation episodes (seeds 1000, 1001, ...)")
    parser.add_argument("--out", type=Path, default=Path("controllers/policies"))
    parser.add_argument("--curves", type=Path, default=Path("docs/bench/learning_curves"))
    parser.add_argument("--report", type=Path, default=None, help="write the tables here (Markdown)")
    parser.add_argument("--evaluate-only", action="store_true")
    args = parser.parse_args()
    _commit()  # the tree this process runs, before any later commit moves HEAD
    vehicles = args.vehicles.split(",")
    algorithms = args.algorithms.split(",")
    lines = [f"Machine: {machine()}; stable-baselines3 and torch on the CPU, one thread. Commit {_commit()}.", ""]
    if not args.evaluate_only:
        curves, trained = {}, []
        for vehicle in vehicles:
            for algorithm in algorithms:
                steps = args.ppo_steps if algorithm == "ppo" else args.sac_steps
                rows, wall = train(vehicle, algorithm, steps=steps, seed=args.seed, envs=args.envs, out=args.out)
                curves[vehicle, algorithm] = rows
                final = rows[-1] if rows else (steps, float("nan"), float("nan"), wall)
                trained.append(f"| {vehicle} | {algorithm.upper()} | {steps:,} | {wall / 60:.1f} | "
                               f"{steps / wall:,.0f} | {final[1]:.0f} | {final[2]:.0f} |")  # fmt: skip
                print(trained[-1], flush=True)
        plot_curves(curves, args.curves)
        lines += [
            "| vehicle | algorithm | env steps | minutes | steps/s | final mean return | final mean length |",
            "|---|---|---|---|---|---|---|",
            *trained,
            "",
        ]
    seeds = range(1000, 1000 + args.eval_seeds)
    lines += [
        f"Evaluation: {len(seeds)} seeded episodes each (seeds {seeds.start}-{seeds.stop - 1}), the env's defaults.",
        "",
        "| vehicle | controller | mean return | e_rms mean (m) | mean abs e (m) | u_rms | left the tube | us a step |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for vehicle in vehicles:
        probe = gym.make(env_id(vehicle)).unwrapped
        names = [n for n, cls in CONTROLLERS.items() if n != "tracking" and cls.available()]
        names = [n for n in names if applicable(n, probe.vehicle) or n in algorithms]
        names = [n for n in names if not issubclass(CONTROLLERS[n], LearnedPolicy) or
                 (args.out / f"{n}-{vehicle}.zip").is_file()]  # fmt: skip
        for name in names:
            episodes = evaluate(vehicle, name, seeds=seeds, policy_dir=args.out)
            mean = {key: float(np.mean([e[key] for e in episodes])) for key in episodes[0]}
            left = sum(e["left"] for e in episodes)
            lines.append(f"| {vehicle} | {name} | {mean['return']:.1f} | {mean['e_rms']:.3f} | {mean['e_mean']:.3f} | "
                         f"{mean['u_rms']:.3f} | {left}/{len(episodes)} | {mean['decision_us']:.0f} |")  # fmt: skip
            print(lines[-1], flush=True)
    text = "\n".join(lines) + "\n"
    if args.report:
        write_text_atomic(args.report, text)
    print(text)
    print(f"Python {platform.python_version()}")


if __name__ == "__main__":
    main()

"""What a learner pays for the env: SB3 PPO's training speed through the batched vector env's adapter
(:class:`tflsim.envs.sb3.BatchedVecEnv`) against SB3's DummyVecEnv of single envs, and the env's
share of a training step. Needs ``pip install -e '.[rl]'``.

    python benchmarks/learning_throughput.py [--steps 65536] [--envs 16] [--vehicle car]

Both runs: PPO's defaults but ``n_steps=256, batch_size=256`` (train.py's), torch on one thread,
after a warm-up run that compiles the env's kernels; the env's share is the wall time inside the
vector env's ``step_wait`` and ``reset`` over the whole ``learn``.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
from common import machine

import tflsim  # noqa: F401  (registers the ids)


class Timed:
    """A VecEnv wrapper that sums the wall time of ``step_wait`` and ``reset``."""

    def __init__(self, venv):
        from stable_baselines3.common.vec_env import VecEnvWrapper

        outer = self

        class Wrapper(VecEnvWrapper):
            def reset(self):
                start = time.perf_counter()
                obs = self.venv.reset()
                outer.seconds += time.perf_counter() - start
                return obs

            def step_wait(self):
                start = time.perf_counter()
                out = self.venv.step_wait()
                outer.seconds += time.perf_counter() - start
                return out

        self.seconds = 0.0
        self.venv = Wrapper(venv)


def training(make_venv, steps: int) -> tuple[float, float]:
    """(env steps per second of ``learn(steps)``, the env's share of its wall time)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    torch.set_num_threads(1)
    timed = Timed(make_venv())
    model = PPO("MlpPolicy", timed.venv, n_steps=256, batch_size=256, seed=0, device="cpu")
    model.set_logger(Logger(None, []))  # SB3's default logger leaves a folder in the temp directory
    start = time.perf_counter()
    model.learn(steps)
    wall = time.perf_counter() - start
    return steps / wall, timed.seconds / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=65536)
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--vehicle", default="car")
    args = parser.parse_args()
    from stable_baselines3.common.vec_env import DummyVecEnv

    from tflsim.envs.sb3 import BatchedVecEnv

    env_id = f"tflsim/{args.vehicle.capitalize()}-v0"
    makers = {
        f"BatchedVecEnv ({args.envs} vehicles, one compiled call a step)": lambda: BatchedVecEnv.make(
            env_id, num_envs=args.envs
        ),
        f"DummyVecEnv of {args.envs} gymnasium.make envs": lambda: DummyVecEnv(
            [lambda: gym.make(env_id) for _ in range(args.envs)]
        ),
    }
    for make in makers.values():  # warm-up: compile and load the kernels
        training(make, 2 * 256 * args.envs)
    rows = {name: training(make, args.steps) for name, make in makers.items()}
    (batched, batched_share), (dummy, dummy_share) = rows.values()
    print(f"Machine: {machine()}. PPO on {env_id}, {args.steps:,} env steps each, torch on one thread.\n")
    print("| vector env | env steps/s | env's share of training wall time |")
    print("|---|---|---|")
    for name, (fps, share) in rows.items():
        print(f"| {name} | {fps:,.0f} | {100 * share:.0f} % |")
    print(f"\nRatio: {batched / dummy:.1f}x the training speed; the env's share {100 * batched_share:.0f} % "
          f"against {100 * dummy_share:.0f} %.")  # fmt: skip


if __name__ == "__main__":
    main()

"""The batched vector env as a stable-baselines3 ``VecEnv`` (needs ``pip install 'tflsim[rl]'``).

SB3's learners take only its own ``VecEnv``; this adapter gives them
:class:`tflsim.envs.vector.PathFollowingVectorEnv`, N vehicles stepped in one compiled call, with
what SB3 expects of a step: a finished sub-environment resets in the same step, its last
observation is its info's ``terminal_observation``, and ``TimeLimit.truncated`` tells a truncation
from a termination (SB3 bootstraps the value of a truncated episode)::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from tflsim.envs.sb3 import BatchedVecEnv

    venv = VecMonitor(BatchedVecEnv.make("tflsim/Car-v0", num_envs=16))
    PPO("MlpPolicy", venv).learn(100_000)

Each info is small: ``cross_track_error`` (m), ``progress`` (m), ``time`` (s).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvObs, VecEnvStepReturn

from tflsim.envs.vector import PathFollowingVectorEnv


class BatchedVecEnv(VecEnv):
    """A :class:`PathFollowingVectorEnv` (with same-step autoreset) as an SB3 ``VecEnv``.

    Args:
      env: the batched env; its ``autoreset_mode`` must be same-step (:meth:`make` builds one).

    Seeding: SB3's ``seed(s)`` seeds the batch with ``s`` at the next reset (one generator draws
    every sub-environment's start, as the batched env's own ``reset(seed=s)``). Reset options
    (``set_options``) give ``s``, ``offset`` or ``heading_offset`` per sub-environment: every
    sub-environment gives the same keys.
    """

    def __init__(self, env: PathFollowingVectorEnv) -> None:
        if env.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError(
                "BatchedVecEnv needs the vector env's same-step autoreset (SB3 resets a finished "
                "sub-environment in the step that ends it): pass autoreset_mode='same_step', or use "
                "BatchedVecEnv.make"
            )
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None

    @classmethod
    def make(cls, env_id: str, *, num_envs: int, **options: Any) -> BatchedVecEnv:
        """``gymnasium.make_vec(env_id, num_envs, "vector_entry_point", autoreset_mode="same_step",
        **options)`` adapted: the registered ``max_episode_steps`` applies (override it in ``options``)."""
        env = gym.make_vec(
            env_id,
            num_envs=num_envs,
            vectorization_mode="vector_entry_point",
            autoreset_mode=AutoresetMode.SAME_STEP,
            **options,
        )
        return cls(env)

    def reset(self) -> VecEnvObs:
        seed = self._seeds[0]
        options = self._merged_options()
        observations, infos = self.env.reset(seed=seed, options=options)
        self.reset_infos = _split(infos, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return observations

    def _merged_options(self) -> dict[str, np.ndarray] | None:
        """SB3's per-sub-environment options as the batched reset's (N,) arrays."""
        if not any(self._options):
            return None
        keys = set(self._options[0])
        if any(set(options) != keys for options in self._options):
            raise ValueError("reset options: every sub-environment must give the same keys (s, offset, heading_offset)")
        return {key: np.array([options[key] for options in self._options], dtype=float) for key in keys}

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions).reshape(self.num_envs, 1)

    def step_wait(self) -> VecEnvStepReturn:
        observations, rewards, terminated, truncated, infos = self.env.step(self._actions)
        dones = terminated | truncated
        split = _split(infos, self.num_envs)
        final = infos.get("final_obs")
        final_info = _split(infos["final_info"], self.num_envs) if "final_info" in infos else None
        for i in np.flatnonzero(dones):
            self.reset_infos[i] = split[i]  # the new episode's, as SB3's DummyVecEnv keeps it
            split[i] = {**final_info[i], "terminal_observation": final[i]}
            split[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return observations, rewards.astype(np.float32), dones, split

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The batched env's attribute, once per index (the sub-environments share one object)."""
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the batched env's attribute (for every sub-environment: they share one object)."""
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any) -> list:
        """The batched env's method, called once; its result once per index."""
        result = getattr(self.env, method_name)(*method_args, **kwargs)
        return [result] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """No sub-environment is a wrapped gymnasium env."""
        return [False] * len(self._get_indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """The batched env does not render."""
        return [None] * self.num_envs


def _split(infos: dict[str, Any], count: int) -> list[dict[str, Any]]:
    """Gymnasium's vector infos (arrays with ``_key`` masks) as SB3's list of per-env dicts."""
    split: list[dict[str, Any]] = [{} for _ in range(count)]
    for key, values in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos.get(f"_{key}", np.ones(count, dtype=bool))
        for i in np.flatnonzero(mask):
            value = values[i]
            split[i][key] = value.item() if isinstance(value, np.generic) else value
    return split

"""Any registered controller as a policy of the gymnasium environment.

The environment's ``info`` carries the state as measured (``info["state"]``) and the
time, so a controller acts on exactly what it would see in :func:`tflsim.runs.simulation.simulate`,
with the same timing and physics::

    env = gymnasium.make("tflsim/Car-v0", control_period=1e-3)
    policy = ControllerPolicy.for_env(env, "tfl")
    obs, info = env.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        if terminated or truncated:
            break
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from controllers import Controller, make_controller
from controllers.registry import controller_defaults


class ControllerPolicy:
    """Acts with ``controller`` on the state in ``info``.

    Attributes:
      controller: the wrapped controller.
      last: the last :class:`~controllers.ControlOutput` (saturation, singular flags, xi).
    """

    def __init__(self, controller: Controller, *, env: gym.Env | None = None) -> None:
        """Args:
        controller: what acts. env: the env it acts in, whose output-point projection it reuses
          (:attr:`tflsim.envs.env.PathFollowingEnv.projection`); ``None``: the controller projects."""
        self.controller = controller
        self.last = None
        self._episode_time = None
        self._env = None if env is None else env.unwrapped

    @classmethod
    def for_env(cls, env: gym.Env, name: str, **options: Any) -> ControllerPolicy:
        """The controller ``name`` (with ``options``) for ``env``'s vehicle and path."""
        base = env.unwrapped
        options = {**controller_defaults(name, base.vehicle, base.path), **options}
        return cls(make_controller(name, base.vehicle, base.path, **options), env=env)

    def __call__(self, observation: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The action (1,) float64 for the state ``info["state"]`` at ``info["time"]``: the
        controller's input, as the env's normalised action where it has one (the input over the
        env's action limit; without ``env``, the input itself)."""
        if info["time"] == 0.0 and self._episode_time != 0.0:
            self.controller.reset()  # a new episode: forget projection hints and references
        self._episode_time = info["time"]
        self.controller.observe_speed(info.get("measured_speed_factor", 1.0))
        projection = None if self._env is None else self._env.projection
        if projection is not None:
            self.controller.offer_projection(projection, info.get("output"))
        self.last = self.controller.control(np.asarray(info["state"], dtype=float), info["time"])
        return np.array([self.last.u if self._env is None else self._env.task.action_of(self.last.u)])

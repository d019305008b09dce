"""A batched gymnasium vector environment: N vehicles in one process, stepped together.

``gymnasium.make_vec("tflsim/Car-v0", num_envs=N, vectorization_mode="vector_entry_point")``
gives this class: the physics of all N vehicles advances in one ``mujoco.rollout`` call per
step and the observations are computed with numpy over vehicles (:class:`tflsim.batch.BatchPlant`),
instead of N Python environments. Observations, actions, rewards and episode ends are those of
:class:`tflsim.env.PathFollowingEnv` (without ``include_state`` or scenarios); finished
sub-environments reset on the next step (gymnasium's next-step autoreset).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import sympy as sp
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from models import PhysicsOptions, get_vehicle
from paths import Path, get_path
from tflsim.batch import BatchPlant
from tflsim.env import DEFAULT_PATHS, curvature_table
from tflsim.simulation import InitialCondition


class PathFollowingVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`tflsim.env.PathFollowingEnv`'s task, batched.

    Args: as :class:`tflsim.env.PathFollowingEnv` (``vehicle``, ``path``, ``vehicle_params``,
    ``control_period``, ``physics``, ``time_limit``, ``offset_range``, ``heading_range``,
    ``random_start``, the reward weights, ``lookahead``), plus ``num_envs`` and
    ``projection_iterations`` (warm Newton steps per control period).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012 (gymnasium's convention)

    def __init__(
        self,
        num_envs: int,
        vehicle: str = "car",
        path: str | Path | None = None,
        *,
        vehicle_params: dict[str, float] | None = None,
        control_period: float = 0.01,
        physics: PhysicsOptions = PhysicsOptions(),
        time_limit: float | None = None,
        offset_range: float = 1.0,
        heading_range: float = 0.1,
        random_start: bool = True,
        progress_weight: float = 1.0,
        error_weight: float = 1.0,
        effort_weight: float = 0.01,
        lookahead: Sequence[float] | None = None,
        projection_iterations: int = 1,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        self.num_envs = num_envs
        self.vehicle = get_vehicle(vehicle, **(vehicle_params or {}))
        self.path = get_path(path if path is not None else DEFAULT_PATHS.get(vehicle, self.vehicle.spec.analysis_path))
        self.control_period = control_period
        self.plant = BatchPlant(
            self.vehicle,
            self.path,
            num_envs,
            control_period=control_period,
            physics=physics,
            projection_iterations=projection_iterations,
            relative_degree=3 if vehicle == "trailer" else None,
        )
        on_path = InitialCondition().resolve(self.vehicle, self.path)
        nominal = float(np.linalg.norm(self.vehicle.output_velocity(on_path)))
        self.lookahead = np.asarray(lookahead if lookahead is not None else [0.0, 1.0, 2.0, 4.0] * np.array(nominal))
        self._curvature_s, self._curvature = curvature_table(self.path)
        self.time_limit = time_limit if time_limit is not None else 1.5 * self.path.length / nominal
        self.offset_range, self.heading_range, self.random_start = offset_range, heading_range, random_start
        self.weights = (progress_weight, error_weight, effort_weight)
        self._lower, self._upper = self.vehicle.state_bounds()
        sym = self.vehicle.symbolic()
        velocity = sym.h.jacobian(sym.x) * sym.f
        self._velocity = sp.lambdify([list(sym.x), list(sym.params.values())], list(velocity), modules="numpy")
        limit = self.vehicle.input_limit
        r = self.plant.law.law.relative_degree
        self.single_action_space = gym.spaces.Box(-limit, limit, shape=(1,), dtype=np.float64)
        self.single_observation_space = gym.spaces.Box(
            -np.inf, np.inf, shape=(3 + len(self.lookahead) + r,), dtype=np.float64
        )
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._time = np.zeros(num_envs)
        self._previous = np.zeros((num_envs, 2))
        self._fresh = np.ones(num_envs, dtype=bool)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def _draw(self, which: np.ndarray, options: dict[str, Any]) -> np.ndarray:
        a = min(self.offset_range, self.path.tube_radius / 2)
        states = []
        for i in which:
            drawn = {
                "offset": float(self.np_random.uniform(-a, a)),
                "heading_offset": float(self.np_random.uniform(-self.heading_range, self.heading_range)),
                "s": float(self.np_random.uniform(0.0, self.path.length))
                if self.path.closed and self.random_start
                else 0.0,
            }
            given = {
                key: float(np.asarray(options[key])[i]) for key in ("s", "offset", "heading_offset") if key in options
            }
            states.append(InitialCondition(**{**drawn, **given}).resolve(self.vehicle, self.path))
        return np.array(states)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-environment; ``options`` may give ``s``, ``offset``, ``heading_offset`` as (N,)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"s", "offset", "heading_offset"}
        if unknown:
            raise ValueError(f"reset options {sorted(unknown)} unknown; use s, offset or heading_offset (each (N,))")
        which = np.arange(self.num_envs)
        self.plant.reset(self._draw(which, options))
        self._time[:] = 0.0
        self._fresh[:] = True
        self._autoreset[:] = False
        return self._observations(), {}

    def step(self, actions: np.ndarray):
        u = np.asarray(actions, dtype=float).reshape(self.num_envs)
        if not np.all(np.isfinite(u)):
            raise ValueError("actions must be finite numbers")
        limit = self.vehicle.input_limit
        u = np.clip(u, -limit, limit)
        restarting = np.flatnonzero(self._autoreset)
        before = self.plant.progress.copy()
        self.plant.step(u, frozen=self._autoreset.copy() if len(restarting) else None)
        self._time += self.control_period
        if len(restarting):  # gymnasium's next-step autoreset: these start over instead
            self.plant.reset(self._draw(restarting, {}), restarting)
            self._time[restarting] = 0.0
            self._fresh[restarting] = True
        w_progress, w_error, w_effort = self.weights
        e = self.plant.distance
        reward = (
            w_progress * (self.plant.progress - before) - (w_error * e * e + w_effort * u * u) * self.control_period
        )
        x = self.plant.x
        terminated = (
            (np.abs(e) >= self.path.tube_radius) | np.any(x < self._lower, axis=1) | np.any(x > self._upper, axis=1)
        )
        terminated |= ~np.all(np.isfinite(x), axis=1)
        truncated = self._time >= self.time_limit - 1e-9
        if not self.path.closed:  # the far end of an open path
            truncated |= self.path.s_of_u(self.plant.u_path) >= self.path.length - 1e-9
        reward[restarting] = 0.0
        terminated[restarting] = False
        truncated[restarting] = False
        truncated &= ~terminated
        self._autoreset = terminated | truncated
        return self._observations(), reward, terminated, truncated, {}

    def _observations(self) -> np.ndarray:
        plant = self.plant
        x = plant.x
        velocity = np.stack(
            [
                np.broadcast_to(np.asarray(v, dtype=float), (self.num_envs,))
                for v in self._velocity(list(x.T), list(self.vehicle.params.values()))
            ],
            axis=1,
        )
        d = self.path._derivs(plant.u_path, plant.segment, 1)
        tangent = d[:, 1] / np.hypot(d[:, 1, 0], d[:, 1, 1])[:, None]
        heading = np.arctan2(
            tangent[:, 0] * velocity[:, 1] - tangent[:, 1] * velocity[:, 0],
            tangent[:, 0] * velocity[:, 0] + tangent[:, 1] * velocity[:, 1],
        )
        moved = np.hypot(*(plant.y - self._previous).T) / self.control_period
        speed = np.where(self._fresh, np.hypot(velocity[:, 0], velocity[:, 1]), moved)
        self._previous = plant.y.copy()
        self._fresh[:] = False
        s = self.path.s_of_u(plant.u_path)
        ahead = s[:, None] + self.lookahead[None, :]
        ahead = np.mod(ahead, self.path.length) if self.path.closed else np.clip(ahead, 0.0, self.path.length)
        curvature = np.interp(ahead, self._curvature_s, self._curvature)
        xi, _, _, _ = plant.law.terms(x, plant.u_path, plant.segment, plant.distance)
        xi = np.nan_to_num(xi.T, nan=0.0, posinf=0.0, neginf=0.0)
        return np.column_stack([plant.distance, heading, speed, curvature, xi])

    def close_extras(self, **kwargs: Any) -> None:
        pass

"""A batched gymnasium vector environment: N vehicles in one process, stepped together.

``gymnasium.make_vec("tflsim/Car-v0", num_envs=N, vectorization_mode="vector_entry_point")``
gives this class: the N vehicles are copies in one :class:`models.fleet.Fleet` model (joint
servos, linear cost), and each step (servo targets, physics, projection, observations) runs
in the compiled functions of :mod:`tflsim.compiled_loop`, instead of N Python environments.
Observations, actions, rewards and episode ends are those of :class:`tflsim.env.PathFollowingEnv`
with ``physics=PhysicsOptions(actuation="joint")`` (without ``include_state`` or scenarios);
finished sub-environments reset on the next step (gymnasium's next-step autoreset).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from controllers.synthesis import abstract_law
from models import PhysicsOptions, get_vehicle
from paths import Path, get_path
from paths.compiled import path_data
from paths.projection import cold_project
from tflsim.compiled_loop import generated
from tflsim.compiled_run import Plant, fleet_plant
from tflsim.env import DEFAULT_PATHS, curvature_table
from tflsim.simulation import InitialCondition


class PathFollowingVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`tflsim.env.PathFollowingEnv`'s task, batched.

    Args: as :class:`tflsim.env.PathFollowingEnv` (``vehicle``, ``path``, ``vehicle_params``,
    ``control_period``, ``physics``, ``time_limit``, ``offset_range``, ``heading_range``,
    ``random_start``, the reward weights, ``lookahead``), plus ``num_envs`` and ``threads`` (fleet
    models stepped in parallel); the physics is always the fleet's joint servos
    (``physics.actuation`` is set to ``"joint"``).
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
        threads: int = 1,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        if not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads must be a whole number >= 1, got {threads!r}")
        self.num_envs = num_envs
        self.vehicle = get_vehicle(vehicle, **(vehicle_params or {}))
        self.path = get_path(path if path is not None else DEFAULT_PATHS.get(vehicle, self.vehicle.spec.analysis_path))
        self.control_period = control_period
        relative_degree = 3 if vehicle == "trailer" else None
        self._module = generated(self.vehicle.spec, relative_degree)
        self._r = abstract_law(self.vehicle.spec, relative_degree)[0].relative_degree
        self._physics = dataclasses.replace(physics, actuation="joint")
        self._substeps = max(1, round(control_period / self._physics.timestep))
        self._path_data = path_data(self.path)
        self._params = np.array(list(self.vehicle.params.values()), dtype=float)
        on_path = InitialCondition().resolve(self.vehicle, self.path)
        nominal = float(np.linalg.norm(self.vehicle.output_velocity(on_path)))
        self.lookahead = np.asarray(lookahead if lookahead is not None else [0.0, 1.0, 2.0, 4.0] * np.array(nominal))
        self._curvature_s, self._curvature = curvature_table(self.path)
        self.time_limit = time_limit if time_limit is not None else 1.5 * self.path.length / nominal
        self.offset_range, self.heading_range, self.random_start = offset_range, heading_range, random_start
        self.weights = (progress_weight, error_weight, effort_weight)
        self._lower, self._upper = self.vehicle.state_bounds()
        limit = self.vehicle.input_limit
        r = self._r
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
        self.threads = threads
        self._shards: list[tuple[slice, Plant]] | None = None
        self._pool = ThreadPoolExecutor(threads) if threads > 1 else None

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
        self._start(self._draw(which, options), which)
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
        before = self.progress.copy()
        active = ~self._autoreset
        self._map(lambda shard: self._advance(shard, u, active))
        for i in np.flatnonzero(self._cold):  # the warm start failed: the cold search, as Rollout does
            self._project(i)
        self._time += self.control_period
        if len(restarting):  # gymnasium's next-step autoreset: these start over instead
            self._start(self._draw(restarting, {}), restarting)
            self._time[restarting] = 0.0
            self._fresh[restarting] = True
        w_progress, w_error, w_effort = self.weights
        e = self.distance
        reward = w_progress * (self.progress - before) - (w_error * e * e + w_effort * u * u) * self.control_period
        x = self.x
        terminated = (
            (np.abs(e) >= self.path.tube_radius) | np.any(x < self._lower, axis=1) | np.any(x > self._upper, axis=1)
        )
        terminated |= ~np.all(np.isfinite(x), axis=1)
        truncated = self._time >= self.time_limit - 1e-9
        if not self.path.closed:  # the far end of an open path
            truncated |= self._s_last >= self.path.length - 1e-9
        reward[restarting] = 0.0
        terminated[restarting] = False
        truncated[restarting] = False
        truncated &= ~terminated
        self._autoreset = terminated | truncated
        return self._observations(), reward, terminated, truncated, {}

    def _start(self, x: np.ndarray, which: np.ndarray) -> None:
        """Put vehicles ``which`` at states ``x`` (k, n), moving as the twin does, projected afresh.

        Raises:
          ValueError: a start outside the path's tube.
        """
        if self._shards is None:  # the fleet models, built at the first reset, one per thread
            count = self.num_envs
            parts = [p for p in np.array_split(np.arange(count), min(self.threads, count)) if len(p)]
            self._shards = [
                (
                    slice(int(p[0]), int(p[-1]) + 1),
                    fleet_plant(self.vehicle, np.repeat(x[:1], len(p), axis=0), self._physics),
                )
                for p in parts
            ]
            sm = self._shards[0][1].state_map
            self._tables = (sm.joint_of_state, sm.state_of_joints, sm.position_states, sm.rate_states,
                            self._shards[0][1].rate_joints)  # fmt: skip
            self.x, self.y = np.zeros((count, self.vehicle.n)), np.zeros((count, 2))
            self.u_path, self.distance, self.progress = np.zeros(count), np.zeros(count), np.zeros(count)
            self._s_last, self.segment = np.zeros(count), np.zeros(count, dtype=np.int64)
            self._at_end, self._cold = np.zeros(count, dtype=np.bool_), np.zeros(count, dtype=np.bool_)
            self._targets = np.zeros((count, self._shards[0][1].qadr.shape[1]))
        xdot = np.array([self.vehicle.xdot(xi, 0.0) for xi in x])
        for rows, p in self._shards:
            mine = (which >= rows.start) & (which < rows.stop)
            p.fleet.set_states(p.data, x[mine], xdot[mine], which[mine] - rows.start)
        self.x[which] = x
        for i, xi in zip(which, x):
            self.y[i] = self.vehicle.output(xi)
            self._project(i, start=True)

    def _project(self, i: int, *, start: bool = False) -> None:
        """The cold projection of vehicle ``i``'s output point, and its progress (reset at a start)."""
        p = cold_project(self.path, float(self.y[i, 0]), float(self.y[i, 1]))
        if start and abs(p.distance) >= self.path.tube_radius:
            raise ValueError("a start is outside the path's tube; start closer")
        self.u_path[i], self.segment[i], self.distance[i], self._at_end[i] = p.u, p.segment, p.distance, p.at_end
        self.progress[i] = 0.0 if start else self.progress[i] + self.path.travelled(self._s_last[i], p.s)
        self._s_last[i] = p.s

    def _map(self, job) -> None:
        """``job(shard)`` for every shard, on the threads (the compiled calls hold no GIL)."""
        if self._pool is None:
            for shard in self._shards:
                job(shard)
        else:
            list(self._pool.map(job, self._shards))

    def _advance(self, shard: tuple[slice, Plant], u: np.ndarray, active: np.ndarray) -> None:
        rows, p = shard
        P, S, pos_states, rate_states, rate_joints = self._tables
        self._module.env_advance(
            p.model._address, p.data._address, p.data.qpos, p.data.qvel, p.data.ctrl, p.qadr, p.dadr, p.ctrl_ids,
            P, S, pos_states, rate_states, rate_joints, self._path_data, self._params, self._physics.timestep,
            self._substeps, u[rows], active[rows], self.u_path[rows], self.segment[rows], self.distance[rows],
            self._at_end[rows], self.y[rows], self.progress[rows], self._s_last[rows], self._targets[rows],
            self.x[rows], self._cold[rows],
        )  # fmt: skip

    def _observations(self) -> np.ndarray:
        obs = np.empty((self.num_envs, self.single_observation_space.shape[0]))

        def observe(shard: tuple[slice, Plant]) -> None:
            rows = shard[0]
            self._module.env_observe(
                self.x[rows], self._path_data, self._params, self.u_path[rows], self.segment[rows],
                self.distance[rows], self.y[rows], self._previous[rows], self._fresh[rows], self.control_period,
                self.lookahead, self._curvature_s, self._curvature, obs[rows],
            )  # fmt: skip

        self._map(observe)
        return obs

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()

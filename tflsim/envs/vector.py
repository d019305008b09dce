"""A batched gymnasium vector environment: N vehicles in one process, stepped together.

``gymnasium.make_vec("tflsim/Car-v0", num_envs=N, vectorization_mode="vector_entry_point")``
gives this class: the N vehicles are copies in :class:`models.fleet.Fleet` models (joint
servos, linear cost; one per thread), and each step (servo targets, physics, checks,
projection, rewards, episode ends, observations) is one compiled call per model
(:class:`tflsim.kernels.env_batch.EnvBatch`, the single environment's kernel), instead of N Python
environments.
Observations, actions, rewards and episode ends are those of :class:`tflsim.envs.env.PathFollowingEnv`
with ``physics=PhysicsOptions(actuation="joint")`` (without ``include_state`` or scenarios).
Finished sub-environments reset on the next step (gymnasium's next-step autoreset) or, with
``autoreset_mode="same_step"``, in the step that ends them (their last observation and info are
the info's ``final_obs`` and ``final_info``, as gymnasium's vector envs give them). For
stable-baselines3: :class:`tflsim.envs.sb3.BatchedVecEnv`.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, NamedTuple

import gymnasium as gym
import mujoco
import numba
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from controllers.numeric_law import numeric_law
from controllers.observation import OBSERVATION_BOUND
from paths import Path
from paths import compiled as compiled_paths
from paths.compiled import path_data
from tflsim.envs.task import TaskOptions, resolve_task
from tflsim.kernels import closed_loop as loop
from tflsim.kernels.drivers import fleet_plant
from tflsim.kernels.env_batch import (
    EnvBatch,
    Feet,
    ShardedStep,
    applied_input,
    checked_action,
    observed,
    observed_rows,
    project_points,
)
from tflsim.runs.simulation import place_beside
from tflsim.sim.rules import TIME_LIMIT


def _frame(row: list[float]) -> dict[str, Any]:
    """:func:`place_beside`'s frame from a row of :func:`paths.compiled.frames_at`."""
    tx, ty = row[compiled_paths.FRAME_TX], row[compiled_paths.FRAME_TY]
    point = (row[compiled_paths.FRAME_X], row[compiled_paths.FRAME_Y])
    return {"point": point, "T": (tx, ty), "N": (-ty, tx), "kappa": row[compiled_paths.FRAME_KAPPA]}


class _Starts(NamedTuple):
    """Starts of k vehicles: states (k, n), their motion at zero input f(x) (k, n), output points
    (k, 2), m, and those points' projections."""

    states: np.ndarray
    drifts: np.ndarray
    outputs: np.ndarray
    feet: Feet


class PathFollowingVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`tflsim.envs.env.PathFollowingEnv`'s task, batched.

    Args: as :class:`tflsim.envs.env.PathFollowingEnv` (``vehicle``, ``path``, ``vehicle_params``
    and the task's keywords, :class:`tflsim.envs.task.TaskOptions`), plus ``num_envs`` and ``threads`` (fleet
    models stepped in parallel, in one compiled call on numba's threads: a few us a step, so they
    pay off from tens of vehicles a thread; where numba has no thread-safe layer (OpenMP or TBB),
    and in a forked child of a process that used them, on Python threads, ~0.13 ms a step); the
    physics is always the fleet's joint servos (``physics.actuation`` is set to ``"joint"``).

    ``max_episode_steps``: steps after which a sub-environment's episode is truncated (what
    ``gymnasium.make_vec`` passes from the registry, :data:`tflsim.envs.defaults.EPISODE_STEPS`);
    ``None`` or -1: the task's ``time_limit`` alone. ``autoreset_mode``: ``"next_step"`` (default) or
    ``"same_step"`` (gymnasium's :class:`~gymnasium.vector.AutoresetMode` or its value), declared
    in :attr:`metadata`.

    :meth:`step` takes actions of the batched action space's shape ``(num_envs, 1)``, as gymnasium's
    vector API does, not ``(num_envs,)``; another shape or a non-finite action is a ``ValueError``
    and steps nothing.

    Infos (arrays of N, each with gymnasium's ``_key`` mask): ``cross_track_error`` (m),
    ``progress`` (m), ``time`` (s) after the step; with same-step autoreset, ``final_obs`` (N,
    objects: a finished sub-environment's last observation, else None) and ``final_info`` (those
    three of its last step).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012 (gymnasium's convention; per instance below)

    def __init__(
        self,
        num_envs: int,
        vehicle: str = "car",
        path: str | Path | None = None,
        *,
        vehicle_params: dict[str, float] | None = None,
        threads: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **task_options: Any,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        if not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads must be a whole number >= 1, got {threads!r}")
        if max_episode_steps == -1:  # gymnasium's "no step limit"
            max_episode_steps = None
        if max_episode_steps is not None and not (
            isinstance(max_episode_steps, int | np.integer) and not isinstance(max_episode_steps, bool)
        ):
            raise ValueError(f"max_episode_steps must be a whole number of steps or None, got {max_episode_steps!r}")
        modes = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
        modes.update({key: mode for mode in list(modes.values()) for key in (mode, mode.value)})
        if not isinstance(autoreset_mode, str | AutoresetMode) or autoreset_mode not in modes:
            raise ValueError(
                f"autoreset_mode must be 'next_step' or 'same_step' (or gymnasium's AutoresetMode), "
                f"got {autoreset_mode!r} "
                "(a disabled autoreset is not offered: a finished sub-environment would need a partial reset)"
            )
        self.autoreset_mode = modes[autoreset_mode]
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        options = TaskOptions.from_keywords(task_options, owner="PathFollowingVectorEnv")
        task = resolve_task(vehicle, path, vehicle_params=vehicle_params, options=options)
        if max_episode_steps is not None:
            if max_episode_steps < 1:
                raise ValueError(f"max_episode_steps must be at least 1 (or None), got {max_episode_steps}")
            task = dataclasses.replace(
                task, time_limit=min(task.time_limit, int(max_episode_steps) * options.control_period)
            )
        self.task = task
        self.max_episode_steps = max_episode_steps
        self.num_envs = num_envs
        self.vehicle, self.path, self.control_period = self.task.vehicle, self.task.path, options.control_period
        relative_degree = self.vehicle.spec.approximate_relative_degree
        r = numeric_law(self.vehicle.spec, relative_degree).relative_degree
        self._physics = dataclasses.replace(options.physics, actuation="joint")
        self._task = self.task.compiled(path_data=path_data(self.path), observe_xi=r, observe_state=False, info=False)
        self.single_action_space = self.task.action_space()
        self._action_mapping = self.task.action_mapping
        self.observation_layout = self.task.observation_layout(observe_xi=r, observe_state=False)
        size = self.observation_layout[0].shape
        bound = OBSERVATION_BOUND
        self.single_observation_space = gym.spaces.Box(-bound, bound, shape=size, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._action_shape = self.action_space.shape
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.threads = threads
        self._batches: list[tuple[slice, EnvBatch]] | None = None
        self._shared: dict[str, np.ndarray] = {}  # the batches' SHAREABLE arrays, (N, ...): row blocks each
        self._sharded: ShardedStep | None = None  # the shards stepped in one call on numba's threads
        self._pool: ThreadPoolExecutor | None = None  # else on Python threads (see _advance)
        self._pool_pid = 0  # the process whose threads the pool has

    def _draw(self, which: np.ndarray, options: dict[str, Any]) -> _Starts:
        """Starts for sub-environments ``which`` (k,), their output points projected by Newton from
        the foot each was placed beside (the cold search where it fails). The path's frames and the
        projections are compiled calls for all of them, the twin's drifts and output points one
        vectorised call; only the placing goes vehicle by vehicle. (The compiled frames agree with
        :meth:`InitialCondition.resolve`'s :meth:`paths.Path.frenet` to ~1e-11 m, not bit for bit.)"""
        low, high = self.task.start_limits()
        # One (k, 2 or 3) draw: the numbers one draw per vehicle and quantity gives, in that order.
        drawn = self.np_random.uniform(low, high, size=(len(which), len(low)))
        starts = {"offset": drawn[:, 0], "heading_offset": drawn[:, 1]}
        starts["s"] = drawn[:, 2] if drawn.shape[1] == 3 else np.zeros(len(which))
        for key in starts.keys() & options.keys():
            given = np.asarray(options[key], dtype=float)
            if given.size != self.num_envs:
                raise ValueError(
                    f"reset option {key!r} needs {self.num_envs} numbers, one per sub-environment, "
                    f"got shape {given.shape}"
                )
            starts[key] = given.reshape(-1)[which]
        frames = np.empty((len(which), 7))
        compiled_paths.frames_at(self._task.path_data, np.ascontiguousarray(starts["s"]), frames)
        offsets, headings = starts["offset"].tolist(), starts["heading_offset"].tolist()
        placed = [
            place_beside(self.vehicle, _frame(row), offset=offset, heading_offset=heading)
            for row, offset, heading in zip(frames.tolist(), offsets, headings)
        ]
        states = np.array(placed).reshape(len(which), self.vehicle.n)
        drifts, outputs = self.vehicle.drifts_and_outputs(states)
        u, segments = frames[:, compiled_paths.FRAME_U], frames[:, compiled_paths.FRAME_SEGMENT].astype(np.int64)
        feet = project_points(self._task, outputs, u=u, segment=segments)
        return _Starts(states, drifts, outputs, feet)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-environment; ``options`` may give ``s``, ``offset``, ``heading_offset`` as (N,)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"s", "offset", "heading_offset"}
        if unknown:
            raise ValueError(f"reset options {sorted(unknown)} unknown; use s, offset or heading_offset (each (N,))")
        which = np.arange(self.num_envs)
        for _, batch in self._batches or ():  # the same seed, the same episodes: MuJoCo's data afresh too
            mujoco.mj_resetData(batch.plant.model, batch.plant.data)
        self._start(self._draw(which, options), which)
        return self._observations(), self._infos()

    def step(self, actions: np.ndarray):
        if self._batches is None:
            raise RuntimeError("call reset() before step()")
        u = checked_action(actions, self._action_shape, "actions")
        shared = self._shared
        scale, bound = self._action_mapping
        restarts = _take_actions(u, shared["u"], shared["code"], loop.RUNNING, scale, bound)
        restarting = np.flatnonzero(shared["code"] != loop.RUNNING) if restarts else None
        self._advance()
        if restarting is not None:  # gymnasium's next-step autoreset: these start over instead
            self._start(self._draw(restarting, {}), restarting)
        ends = (loop.RUNNING, loop.FINISHED, TIME_LIMIT)
        observations, rewards, terminated, truncated = _outcome(
            shared["code"], shared["reward"], shared["obs"], *self.observation_layout, ends
        )
        infos = self._infos()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            ended = np.flatnonzero(terminated | truncated)
            if len(ended):  # their last observation and info into final_*, then a new start
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in ended:
                    final_obs[i] = observations[i].copy()
                mask = terminated | truncated
                infos["final_obs"], infos["_final_obs"] = final_obs, mask
                infos["final_info"] = {key: value.copy() for key, value in infos.items() if key in _INFO_KEYS}
                infos["final_info"].update({f"_{key}": mask.copy() for key in _INFO_KEYS})
                infos["_final_info"] = mask.copy()
                self._start(self._draw(ended, {}), ended)
                observations[ended] = self._observations()[ended]
                fresh = self._infos()
                for key in _INFO_KEYS:
                    infos[key][ended] = fresh[key][ended]
        return observations, rewards, terminated, truncated, infos

    def _infos(self) -> dict[str, np.ndarray]:
        """The sub-environments' infos now (:data:`_INFO_KEYS`, each with its all-True mask)."""
        infos = {}
        for key, attribute in _INFO_KEYS.items():
            parts = [getattr(batch, attribute) for _, batch in self._batches]
            values = np.concatenate(parts) if len(parts) > 1 else parts[0].copy()
            if key == "time":
                values = values * self.control_period
            infos[key], infos[f"_{key}"] = values, np.ones(self.num_envs, dtype=bool)
        return infos

    def _start(self, starts: _Starts, which: np.ndarray) -> None:
        """Put vehicles ``which`` (k,) at :meth:`_draw`'s ``starts``, moving as the twin does at zero input.

        Raises:
          ValueError: a start outside the path's tube.
        """
        if self._batches is None:  # the fleet models, built at the first reset, one per thread
            count = self.num_envs
            parts = [p for p in np.array_split(np.arange(count), min(self.threads, count)) if len(p)]
            self._shared = {
                "u": np.zeros(count), "code": np.zeros(count, dtype=np.int64), "reward": np.zeros(count),
                "obs": np.zeros((count, self._task.row_width)),
            }  # fmt: skip
            self._batches = []
            for p in parts:
                rows = slice(int(p[0]), int(p[-1]) + 1)
                plant = fleet_plant(self.vehicle, np.repeat(starts.states[:1], len(p), axis=0), self._physics)
                shared = {name: array[rows] for name, array in self._shared.items()}
                self._batches.append((rows, EnvBatch(self._task, plant, shared=shared)))
            if len(self._batches) > 1:
                self._sharded = ShardedStep([batch for _, batch in self._batches])
        x, drifts = starts.states, starts.drifts
        for rows, batch in self._batches:
            mine = (which >= rows.start) & (which < rows.stop)
            if mine.any():
                local = which[mine] - rows.start
                batch.plant.fleet.set_states(batch.plant.data, x[mine], drifts[mine], local)
                feet = Feet(*(column[mine] for column in starts.feet))
                batch.start(local, x[mine], feet=feet, drifts=drifts[mine], outputs=starts.outputs[mine])

    def _observations(self) -> np.ndarray:
        """Every sub-environment's observation now (N, m) float32."""
        return observed(self._shared["obs"], *self.observation_layout)

    def _advance(self) -> None:
        """One control period of every shard: in one call on numba's threads, or where they are not
        usable (:meth:`ShardedStep.usable`) on a pool of Python threads, whose hand-off costs ~0.13 ms
        a step."""
        if self._sharded is not None:
            if ShardedStep.usable():  # checked each step: the env may be stepped in a forked child
                self._sharded.step()
                return
            self._sharded = None
        if len(self._batches) == 1:
            self._batches[0][1].step()
            return
        if self._pool is None or self._pool_pid != os.getpid():  # a forked child inherits no pool threads
            self._pool, self._pool_pid = ThreadPoolExecutor(len(self._batches) - 1), os.getpid()
        # The first shard on the calling thread: one hand-off less a step.
        others = [self._pool.submit(batch.step) for _, batch in self._batches[1:]]
        self._batches[0][1].step()
        for future in others:
            future.result()

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown()


#: The vector env's info keys and the batch arrays they are read from (``time``: steps x period).
_INFO_KEYS = {"cross_track_error": "dist", "progress": "progress", "time": "steps"}


# A step's array work around the compiled call, compiled too: as numpy calls, ~40 us a step at 1,000
# vehicles (each ~4x its cost in a warm loop: the physics has just evicted numpy's code and data).
# The codes are arguments: numba's cache would keep constants of other files after they changed.
@numba.njit(cache=True, nogil=True)
def _take_actions(
    actions: np.ndarray, u: np.ndarray, code: np.ndarray, running: int, scale: float, bound: float
) -> int:
    """``actions`` (N, 1) into the inputs ``u`` (N,) (:func:`controllers.observation.applied_input` with
    ``scale`` and ``bound``); returns how many sub-environments restart this step (``code`` not
    ``running``)."""
    restarts = 0
    for i in range(actions.shape[0]):
        u[i] = applied_input(actions[i, 0], scale, bound)
        restarts += code[i] != running
    return restarts


@numba.njit(cache=True, nogil=True)
def _outcome(
    code: np.ndarray,
    reward: np.ndarray,
    obs: np.ndarray,
    columns: np.ndarray,
    factors: np.ndarray,
    ends: tuple[int, int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A step's (observations (N, m) float32, rewards, terminated, truncated), fresh arrays, from the
    shared ``code`` (N,), ``reward`` (N,) and full rows ``obs`` (N, >= m): each observation is the
    rows' ``columns`` (m,) times ``factors`` (m,) (:meth:`tflsim.envs.task.Task.observation_layout`);
    ``ends``: the codes of a running sub-environment and of the two truncations (the path done, the
    time limit)."""
    running, finished, time_limit = ends
    count, size = code.shape[0], columns.shape[0]
    observations, rewards = np.empty((count, size), dtype=np.float32), reward.copy()
    terminated, truncated = np.empty(count, dtype=np.bool_), np.empty(count, dtype=np.bool_)
    observed_rows(obs, columns, factors, observations)
    for i in range(count):
        ended = code[i] == finished or code[i] == time_limit
        truncated[i], terminated[i] = ended, code[i] != running and not ended
    return observations, rewards, terminated, truncated

"""Sub-environments of one task in one MuJoCo model, stepped by one compiled call each step.

:class:`EnvBatch` holds the per-vehicle arrays of :mod:`tflsim.kernels.env_step`, packed once
(:mod:`tflsim.kernels.packing`) so a step costs one call with one argument. The single environment
(:class:`tflsim.envs.env.PathFollowingEnv`) drives a batch of one on the vehicle's own model; the
vector environment one batch per thread on fleet models.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numba
import numpy as np

from controllers import observation
from models import Vehicle
from paths import Path
from paths import compiled as compiled_paths
from paths.compiled import PathData
from paths.projection import Projection, cold_project
from tflsim.kernels import closed_loop as loop
from tflsim.kernels import env_step
from tflsim.kernels.drivers import Plant, project_cold, warning_counters
from tflsim.kernels.env_step import AT_END, DIST, FOOT_X, FOOT_Y, SEGMENT, U_PATH
from tflsim.kernels.packing import TABLE, TABLES, as_kind, pack
from tflsim.kernels.source import compiling
from tflsim.sim import rules


class Feet(NamedTuple):
    """Projections of k output points, as arrays (k,): parameter, segment, signed distance (m),
    beyond an open end (bool), arc length (m)."""

    u: np.ndarray
    segment: np.ndarray
    distance: np.ndarray
    at_end: np.ndarray
    s: np.ndarray

    @classmethod
    def of(cls, projections: Sequence[Projection]) -> Feet:
        """The arrays of ``projections``."""
        return cls(
            np.array([p.u for p in projections], dtype=float),
            np.array([p.segment for p in projections], dtype=np.int64),
            np.array([p.distance for p in projections], dtype=float),
            np.array([p.at_end for p in projections], dtype=bool),
            np.array([p.s for p in projections], dtype=float),
        )


def project_points(
    task: EnvTask, y: np.ndarray, *, u: np.ndarray | None = None, segment: np.ndarray | None = None
) -> Feet:
    """Projections of points ``y`` (k, 2), m, onto ``task``'s path: Newton from the feet ``(u,
    segment)`` (k,) where given, else (or where it fails) the cold search, as
    :meth:`paths.Path.project` does (compiled, ~1 us a point from a nearby foot; scipy's part of the
    cold search, where it is needed, in Python).

    Raises:
      ValueError: only one of ``u`` and ``segment``, or either of another length than ``y``, or a
        segment the path does not have.
    """
    y = np.ascontiguousarray(y, dtype=float).reshape(-1, 2)
    if (u is None) != (segment is None):
        raise ValueError("give the feet as both u and segment, or neither (the cold search)")
    if u is None:
        u, segment = np.zeros(len(y)), np.full(len(y), -1, dtype=np.int64)
    u, segment = np.ascontiguousarray(u, dtype=float), np.ascontiguousarray(segment, dtype=np.int64)
    if u.shape != (len(y),) or segment.shape != (len(y),):
        raise ValueError(f"u and segment need one value a point, {len(y)}, got shapes {u.shape} and {segment.shape}")
    if np.any(segment >= len(task.path.breaks) - 1):
        raise ValueError(f"segments must be below the path's {len(task.path.breaks) - 1} (or < 0: none)")
    out = np.empty((len(y), 6))
    task.module.project_starts(task.path_data, y, u, segment, out)
    feet = Feet(
        out[:, compiled_paths.FOOT_U],
        out[:, compiled_paths.FOOT_SEGMENT].astype(np.int64),
        out[:, compiled_paths.FOOT_DISTANCE],
        out[:, compiled_paths.FOOT_AT_END] != 0.0,
        out[:, compiled_paths.FOOT_S],
    )
    for i in np.flatnonzero(out[:, compiled_paths.FOOT_FOUND] == 0.0):
        p = cold_project(task.path, float(y[i, 0]), float(y[i, 1]))
        for column, value in zip(feet, (p.u, p.segment, p.distance, p.at_end, p.s)):
            column[i] = value
    return feet


@dataclass(frozen=True)
class EnvTask:
    """What every sub-environment of an environment shares.

    Attributes:
      vehicle, path: what runs where; ``path_data`` the path packed for compiled code.
      module: the vehicle's generated module (:func:`tflsim.kernels.source.generated`).
      period: control period, s. reward: :func:`tflsim.sim.rules.step_reward`'s (error weight,
        effort weight, error scale m, effort's input scale).
      time_limit: s. lookahead: (L,) m. curvature: (s, kappa) table, m and 1/m.
      observe_xi: transverse coordinates observed (their count, else 0). observe_state: the state too.
      info: each row of :attr:`EnvBatch.obs` carries the state twice and the output point after the
        observation (a one-vehicle env's info; a vector env reads the observation alone).
      max_slip_ratio: a servo slip above this fraction of the speed diverges.
    """

    vehicle: Vehicle
    path: Path
    path_data: PathData
    module: object
    period: float
    reward: tuple[float, float, float, float]
    time_limit: float
    lookahead: np.ndarray
    curvature: tuple[np.ndarray, np.ndarray]
    observe_xi: int
    observe_state: bool
    info: bool = True
    max_slip_ratio: float = 0.1

    @property
    def observation_size(self) -> int:
        """Length of one observation."""
        return 3 + len(self.lookahead) + self.observe_xi + (self.vehicle.n if self.observe_state else 0)

    @property
    def row_width(self) -> int:
        """Length of a row of :attr:`EnvBatch.obs`: the observation, then with :attr:`info` the state
        twice and the output point."""
        return self.observation_size + (2 * self.vehicle.n + 2 if self.info else 0)


#: The batch's arrays a caller may give (:class:`EnvBatch`'s ``shared``): what a vector env reads
#: and writes each step, so that its batches' rows are one array's and need no gathering.
SHAREABLE = ("u", "code", "reward", "obs")


class EnvBatch:
    """``N`` sub-environments of ``task`` on ``plant`` (its model holds N vehicles), all finished
    until :meth:`start`; ``rows``: capacity of the row log (one vehicle only; 0: no log);
    ``shared``: arrays of :data:`SHAREABLE` to use as the batch's own (C-contiguous, of the
    batch's shape and dtype; e.g. row blocks of a vector env's arrays)."""

    def __init__(
        self, task: EnvTask, plant: Plant, *, rows: int = 0, shared: dict[str, np.ndarray] | None = None
    ) -> None:
        count, n, vehicle = plant.qadr.shape[0], task.vehicle.n, task.vehicle
        if rows and count != 1:
            raise ValueError("a row log is kept for a batch of one vehicle only")
        self.task, self.count = task, count
        self.u, self.steps = np.zeros(count), np.zeros(count, dtype=np.int64)
        self.u_path, self.seg, self.dist = np.zeros(count), np.zeros(count, dtype=np.int64), np.zeros(count)
        self.at_end, self.fresh = np.zeros(count, dtype=np.bool_), np.ones(count, dtype=np.bool_)
        self.y, self.previous = np.zeros((count, 2)), np.zeros((count, 2))
        self.progress, self.s_last = np.zeros(count), np.zeros(count)
        self.open_target, self.slip_limit, self.slip = np.zeros(count), np.zeros(count), np.zeros(count)
        self.end_time = np.full(count, np.nan)  # where an episode ended within a step, s
        self.tg, self.x = np.zeros(plant.qadr.shape), np.zeros((count, n))
        self.code = np.full(count, loop.FINISHED, dtype=np.int64)
        self.reward, self.pending = np.zeros(count), np.zeros(count, dtype=np.bool_)
        self.obs = np.zeros((count, task.row_width))  # see env_step.observe
        self.rows, self.row_count = np.full((rows, 10 + n), np.nan), np.zeros(1, dtype=np.int64)
        self.report, self.scratch = np.zeros((count, env_step.REPORT_WIDTH)), np.zeros(env_step.SCRATCH)
        for name, array in (shared or {}).items():
            own = getattr(self, name) if name in SHAREABLE else None
            if own is None or array.shape != own.shape or array.dtype != own.dtype or not array.flags.c_contiguous:
                raise ValueError(
                    f"shared array {name!r} must be one of {SHAREABLE}, C-contiguous, "
                    f"{own.dtype if own is not None else ''} of shape {own.shape if own is not None else ''}"
                )
            array[...] = own  # the batch's starting values (every sub-environment finished)
            setattr(self, name, array)
        lower, upper = vehicle.state_bounds()
        sm = plant.state_map
        self._constants = {
            "P": sm.joint_of_state, "S": sm.state_of_joints, "pos_states": sm.position_states,
            "rate_states": sm.rate_states, "rate_joints": plant.rate_joints, "path": task.path_data,
            "params": np.array(list(vehicle.params.values()), dtype=float), "lower": lower, "upper": upper,
            "lookahead": task.lookahead, "curve_s": task.curvature[0],
            "curve_k": task.curvature[1],
        }  # fmt: skip
        timestep = plant.model.opt.timestep
        self.config = np.array([timestep, task.period, vehicle.input_limit, *task.reward, task.time_limit])
        substeps = rules.physics_steps(task.period, timestep)
        flags = [plant.mode, substeps, task.observe_xi, int(task.observe_state), int(task.info), 0]
        self.flags = np.array(flags, dtype=np.int64)
        self.use(plant)

    def use(self, plant: Plant) -> None:
        """Step ``plant`` from now on (e.g. a new ``MjData`` at a reset): repacks the call."""
        self.plant = plant
        data = plant.data
        read_only = {
            "qadr": plant.qadr, "dadr": plant.dadr, "ctrl_ids": plant.ctrl_ids, "servo_targets": plant.servo_targets,
            **self._constants,
        }  # fmt: skip
        kinds = dict(env_step.ARGUMENTS)
        arrays = {
            name: value if kinds[name] == "path" else as_kind(kinds[name], value) for name, value in read_only.items()
        }
        arrays |= {
            "m": plant.model._address, "d": data._address, "qpos": data.qpos, "qvel": data.qvel,
            "qacc": data.qacc, "ctrl": data.ctrl, "act_vel": data.actuator_velocity, "warnings": warning_counters(data),
        }  # fmt: skip
        arrays.update({name: getattr(self, name) for name, _ in env_step.ARGUMENTS if name not in arrays})
        self._keep = arrays  # the table holds addresses: keep what they point to
        self._table, self._scalars = pack(env_step.ARGUMENTS, arrays)
        self._step_packed = self.task.module.env_step_packed
        with compiling(self.task.module, "env_step_packed", what=f"the {self.task.vehicle.name}'s env step"):
            self._step_packed.compile((TABLE,))  # here, not at the first step: its wait is announced

    def start(
        self,
        which: np.ndarray,
        x: np.ndarray,
        *,
        feet: Feet | None = None,
        drifts: np.ndarray | None = None,
        outputs: np.ndarray | None = None,
    ) -> None:
        """Start vehicles ``which`` (k,) at states ``x`` (k, n), already placed in the model, with
        their output points' projections ``feet`` (cold ones when not given); fills their observations.

        Args:
          drifts, outputs: (k, n) ``f(x)`` (their motion at zero input) and (k, 2) ``h(x)`` of the twin
            at those states, where the caller has them (placing them needed them); else computed here.

        Raises:
          ValueError: a start outside the path's tube.
        """
        task = self.task
        if drifts is None or outputs is None:
            drifts, outputs = task.vehicle.drifts_and_outputs(x)
        if feet is None:
            feet = project_points(task, outputs)
        if np.any(np.abs(feet.distance) >= task.path.tube_radius):  # before changing anything
            raise ValueError("a start is outside the path's tube; start closer")
        self.x[which], self.y[which] = x, outputs
        self.u_path[which], self.seg[which], self.dist[which], self.at_end[which] = feet[:4]
        self.s_last[which] = feet.s
        self.progress[which], self.steps[which], self.slip[which], self.reward[which] = 0.0, 0, 0.0, 0.0
        self.open_target[which] = task.path.length - feet.s
        self.slip_limit[which] = task.max_slip_ratio * np.hypot(drifts[:, 0], drifts[:, 1])
        self.fresh[which], self.code[which], self.pending[which] = True, loop.RUNNING, True
        self.row_count[0] = 0  # a batch with a log has one vehicle: its log starts over
        self._finish(score=False)

    def step(self) -> None:
        """One control period of the running sub-environments under :attr:`u` (their rewards,
        codes and observations into :attr:`reward`, :attr:`code`, :attr:`obs`, :attr:`report`)."""
        handed_back = self._step_packed(self._table)
        if handed_back:  # rare: a cold search the compiled one declined, or a full row log
            self._hand_back(handed_back)

    def _hand_back(self, handed_back: int) -> None:
        if handed_back >= env_step.ROWS_FULL:
            self._grow_rows()
        if handed_back % env_step.ROWS_FULL == 0:
            return
        for i in np.flatnonzero(self.code == loop.NEEDS_COLD):
            project_cold(self.task.path, self, i)
            self.pending[i] = True
        self._finish(score=True)

    def row_table(self) -> np.ndarray:
        """The rows logged, (k, 10 + n)."""
        return self.rows[: self.row_count[0]]

    def _finish(self, *, score: bool) -> None:
        self.flags[env_step.FINISH] = 1 if score else 2
        try:
            self._step_packed(self._table)
        finally:
            self.flags[env_step.FINISH] = 0

    def _grow_rows(self) -> None:
        rows = np.full((2 * len(self.rows), self.rows.shape[1]), np.nan)
        rows[: len(self.rows)] = self.rows
        self.rows = rows
        self.use(self.plant)


class ShardedStep:
    """:meth:`EnvBatch.step` of several batches of one task (a fleet model each) in one compiled
    call, on numba's threads (:func:`tflsim.kernels.env_step.env_step_shards`: as many at once as
    numba has threads). Step only where :meth:`usable` says so."""

    def __init__(self, batches: list[EnvBatch]) -> None:
        self.batches = batches
        self._handed_back = np.zeros(len(batches), dtype=np.int64)
        self._sources: list[np.ndarray] = []
        self._tables = np.zeros((0, 0), dtype=np.int64)
        self._step = batches[0].task.module.env_step_shards
        task = batches[0].task
        with compiling(task.module, "env_step_shards", what=f"the {task.vehicle.name}'s threaded env step"):
            self._step.compile((TABLES, TABLE))

    def step(self) -> None:
        """One control period of every batch (as :meth:`EnvBatch.step` on each)."""
        tables = [batch._table for batch in self.batches]
        if len(tables) != len(self._sources) or any(a is not b for a, b in zip(tables, self._sources)):
            self._tables, self._sources = np.stack(tables), tables  # a batch repacked (EnvBatch.use)
        self._step(self._tables, self._handed_back)
        for batch, handed_back in zip(self.batches, self._handed_back.tolist()):
            if handed_back:
                batch._hand_back(handed_back)

    @staticmethod
    def usable() -> bool:
        """numba's threads may step shards in this process: its threading layer is thread-safe
        (OpenMP or TBB; its fallback, the workqueue, aborts the process on a concurrent call) and
        this process is not a fork of one that started them (GNU OpenMP terminates such a child).
        The first call in a process starts numba's threads, under a lock."""
        pid = os.getpid()
        if _numba_threads.pid != pid:
            with _numba_threads.lock:
                if _numba_threads.pid is None:
                    _start_threads(np.zeros(2))  # numba picks its layer here, once
                    _numba_threads.safe = numba.threading_layer() != "workqueue"
                elif _numba_threads.pid != pid:  # a forked child of the process that started them
                    _numba_threads.safe = False
                _numba_threads.pid = pid
        return _numba_threads.safe


@dataclass
class _NumbaThreads:
    """The process that started numba's threads (inherited by a forked child) and whether they are usable."""

    pid: int | None = None
    safe: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)


_numba_threads = _NumbaThreads()


@numba.njit(parallel=True, cache=True)
def _start_threads(values: np.ndarray) -> None:
    for i in numba.prange(values.shape[0]):
        values[i] = i


# Module globals: one lookup each a step, not an attribute lookup more.
#: :func:`controllers.observation.observed_rows` and :func:`controllers.observation.applied_input`,
#: compiled: what both envs make of a step's rows and of an action.
observed_rows = numba.njit(observation.observed_rows, cache=True, nogil=True)
applied_input = numba.njit(observation.applied_input, cache=True, nogil=True)


def observed(rows: np.ndarray, columns: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """The observations (N, m) float32 of full rows (N, >= m) (:data:`observed_rows`)."""
    out = np.empty((rows.shape[0], len(columns)), dtype=np.float32)
    observed_rows(rows, columns, factors, out)
    return out


_FLOAT64, _FLOAT32, _NDARRAY, _isfinite = np.dtype(np.float64), np.dtype(np.float32), np.ndarray, math.isfinite


def checked_action(action: Any, shape: tuple[int, ...], name: str = "action") -> np.ndarray:
    """``action`` as an array of the action space's ``shape``: ``action`` itself where it already is
    a float64 or float32 one (no copy: the step is the hot path; both steps read float32 exactly as
    float64), else a float64 copy.

    Refused as gymnasium's ``Box.contains`` refuses them: another shape, a scalar for a (1,) space,
    values that are not real numbers (strings, complex, objects). Non-finite values are refused too:
    a NaN action is a bug of the caller, and a benchmark's numbers must not hide it.

    Raises:
      ValueError: naming the expected shape and what was given; nothing has been stepped.
    """
    if (
        type(action) is not _NDARRAY
        or (action.dtype is not _FLOAT64 and action.dtype is not _FLOAT32)
        or action.shape != shape
    ):
        action = _converted(action, shape, name)
    if not (_isfinite(action.item()) if action.size == 1 else _all_finite(action)):
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(action))[0])
        raise ValueError(
            f"{name}[{', '.join(map(str, where))}] = {action[where]} is not a finite number; nothing was stepped"
        )
    return action


def _converted(action: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """:func:`checked_action`'s way for anything but a float64 or float32 array of ``shape``."""
    try:
        array = np.asarray(action)
    except ValueError:  # ragged nested sequences
        array = np.empty(0, dtype=object)
    if array.dtype.kind not in "biuf":
        raise ValueError(f"{name} must be real numbers of the action space's shape {shape}, got {_shown(action)}")
    if array.shape != shape:
        hint = f" (reshape it to {shape})" if array.size == math.prod(shape) else ""
        raise ValueError(
            f"{name} must have the action space's shape {shape}, got shape {array.shape}{hint}: {_shown(action)}"
        )
    return array.astype(np.float64, copy=False)


def _shown(value: Any) -> str:
    """``value`` for an error message, cut short."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


@numba.njit(cache=True, nogil=True)
def _all_finite(values: np.ndarray) -> bool:
    for value in values.flat:  # noqa: SIM110 (a loop numba compiles to a few instructions a value)
        if not math.isfinite(value):
            return False
    return True


def projection_of(report: list[float], path: Path) -> Projection:
    """The :class:`~paths.projection.Projection` in a row of :attr:`EnvBatch.report` (as a list)."""
    foot = (report[FOOT_X], report[FOOT_Y])
    # tuple.__new__: a NamedTuple's constructor parses its arguments, a cost an env step notices.
    return _new_tuple(Projection, (report[U_PATH], int(report[SEGMENT]), report[DIST], foot, report[AT_END] > 0, path))


_new_tuple = tuple.__new__

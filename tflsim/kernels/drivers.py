"""A run of the compiled closed loop (:mod:`tflsim.kernels.closed_loop`): its per-vehicle arrays, the start
(projection, progress), the calls that advance it and the cold searches it hands back.

Shared by :func:`tflsim.runs.simulation.simulate` (one vehicle, either actuation) and
:func:`tflsim.runs.fleet.simulate_fleet` (N vehicles in a fleet model).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from controllers.gains import check_hurwitz
from controllers.numeric_law import numeric_law
from controllers.tfl import thesis_gains
from models import PhysicsOptions, Vehicle, VehiclePhysics
from models.fleet import Fleet
from models.state_map import StateMap
from paths import Path
from paths.compiled import path_data
from paths.projection import cold_project
from tflsim.kernels import closed_loop as loop
from tflsim.kernels.packing import as_kind, pack
from tflsim.kernels.source import compiling, generated
from tflsim.sim import rules


@dataclass(frozen=True)
class Plant:
    """What the loop steps: a model and its data, and how to read and drive each vehicle in it.

    Attributes:
      mode: ``loop.SITE`` or ``loop.JOINT``. model, data: MuJoCo's.
      qadr, dadr: (N, k) qpos and qvel addresses of each vehicle's joints.
      ctrl_ids: (N, c) SITE: the input actuator, then the servos; JOINT: each joint's servo.
      servo_targets: (k,) SITE: the servos' targets. state_map: the joint table.
      rate_joints: (r,) joints (columns of ``qadr``) whose velocity is a state.
      fleet: JOINT: the fleet model's names and state writes; SITE: ``None``.
    """

    mode: int
    model: mujoco.MjModel
    data: mujoco.MjData
    qadr: np.ndarray
    dadr: np.ndarray
    ctrl_ids: np.ndarray
    servo_targets: np.ndarray
    state_map: StateMap
    rate_joints: np.ndarray
    fleet: Fleet | None = None


def warning_counters(data: mujoco.MjData) -> np.ndarray:
    """MuJoCo's warning statistics of ``data`` as one int32 array (the (lastinfo, number) pairs), a
    view: any non-zero entry is a warning (:func:`tflsim.kernels.closed_loop.warning_state` reads and clears them)."""
    pairs = np.ctypeslib.ctypes.c_int32 * (2 * len(data.warning.number))
    return np.ctypeslib.as_array(pairs.from_address(data.warning.lastinfo.ctypes.data))


def fleet_plant(vehicle: Vehicle, x0: np.ndarray, physics: PhysicsOptions, *, drawing: bool = False) -> Plant:
    """A fleet model of ``len(x0)`` copies at states ``x0`` (N, n), moving as the twin does with u = 0."""
    fleet = Fleet.build(vehicle, len(x0), options=physics, drawing=drawing)
    data = mujoco.MjData(fleet.model)
    fleet.set_states(data, x0, np.array([vehicle.xdot(x, 0.0) for x in x0]), np.arange(len(x0)))
    mujoco.mj_forward(fleet.model, data)
    return joint_plant(fleet, data)


def joint_plant(fleet: Fleet, data: mujoco.MjData) -> Plant:
    """The :class:`Plant` of ``fleet``'s model with ``data``."""
    return Plant(
        mode=loop.JOINT,
        model=fleet.model,
        data=data,
        qadr=fleet.qpos_adr,
        dadr=fleet.dof_adr,
        ctrl_ids=fleet.servo,
        servo_targets=np.zeros(0),
        state_map=fleet.state_map,
        rate_joints=fleet.rate_joints,
        fleet=fleet,
    )


def site_plant(vehicle: Vehicle, x0: np.ndarray, physics: PhysicsOptions) -> Plant:
    """One vehicle's own (site-servo) model at state ``x0`` (n,), as :class:`tflsim.sim.rollout.Plant` starts it."""
    compiled = VehiclePhysics.build(vehicle, options=physics)
    return own_model_plant(compiled, compiled.make_data(np.asarray(x0, dtype=float)))


def own_model_plant(physics: VehiclePhysics, data: mujoco.MjData) -> Plant:
    """The :class:`Plant` of one vehicle's own (site-servo) model ``physics`` with ``data``."""
    sm = physics.state_map
    return Plant(
        mode=loop.SITE,
        model=physics.model,
        data=data,
        qadr=sm.qpos_adr[None],
        dadr=sm.dof_adr[None],
        ctrl_ids=np.r_[physics.input_actuator, physics.servo_actuators][None].astype(np.int64),
        servo_targets=physics.servo_targets.astype(float),
        state_map=sm,
        rate_joints=np.array([list(sm.dof_adr).index(d) for d in sm.rate_dofs], dtype=np.int64),
    )


class FootArrays(Protocol):
    """Per-vehicle arrays of a run or a batch of sub-environments: output point ``y`` (N, 2), m; foot
    (``u_path``, ``seg``, signed distance ``dist`` (m), ``at_end``); progress and foot's arc length, m."""

    y: np.ndarray
    u_path: np.ndarray
    seg: np.ndarray
    dist: np.ndarray
    at_end: np.ndarray
    progress: np.ndarray
    s_last: np.ndarray


def project_cold(path: Path, feet: FootArrays, i: int) -> None:
    """Vehicle ``i``'s warm start failed and the compiled search declined (its derivative-free part
    is Python's): its foot by Python's cold search from its output point, and its progress, as
    :class:`tflsim.sim.rollout.Rollout` moves them."""
    p = cold_project(path, float(feet.y[i, 0]), float(feet.y[i, 1]))
    feet.u_path[i], feet.seg[i], feet.dist[i], feet.at_end[i] = p.u, p.segment, p.distance, p.at_end
    feet.progress[i] += path.travelled(feet.s_last[i], p.s)
    feet.s_last[i] = p.s


class CompiledRun:
    """N vehicles under TFL from states ``x0`` (N, n) already set in ``plant.data``.

    Args:
      gains, relative_degree, tolerance: the law's (as :class:`controllers.tfl.TFLController`).
      period: control period, s; ``substeps`` physics steps each. k_end: the last row's step.
      every: a row every this many steps. max_slip_ratio: slip above this fraction of the speed diverges.
      laps: on a closed path, the laps that complete the run (``None``: it runs to ``k_end``).
      near_s: (N,) per vehicle the arc length (m) it was placed beside, or ``None``: where its first
        projection starts from (:meth:`paths.Path.project`; none given: the cold search).

    Raises:
      ValueError: a start outside the path's tube.
      TypeError: a path without compiled geometry.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        x0: np.ndarray,
        plant: Plant,
        *,
        gains,
        relative_degree: int | None,
        tolerance: float,
        period: float,
        substeps: int,
        k_end: int,
        every: int = 1,
        max_slip_ratio: float = 0.1,
        laps: float | None = None,
        near_s: Sequence[float | None] | None = None,
    ) -> None:
        self.vehicle, self.path, self.plant = vehicle, path, plant
        self.k_end, self.every, self.period, self.substeps = k_end, every, period, substeps
        self.laps = laps
        self.lap_target = laps * path.length if path.closed and laps is not None else -1.0
        count = len(x0)
        self._module = generated(vehicle.spec, relative_degree)
        self.run = self._module.run_packed
        self.r = numeric_law(vehicle.spec, relative_degree).relative_degree
        self.width = 12 + vehicle.n + self.r  # RowLog's columns, then the foot's unit tangent
        gains = np.array(check_hurwitz(thesis_gains(self.r) if gains is None else gains, relative_degree=self.r))
        lower, upper = vehicle.state_bounds()
        sm = plant.state_map
        kinds = dict(loop.RUN_ARGUMENTS)
        read_only = {
            "qadr": plant.qadr, "dadr": plant.dadr, "ctrl_ids": plant.ctrl_ids, "servo_targets": plant.servo_targets,
            "P": sm.joint_of_state, "S": sm.state_of_joints, "pos_states": sm.position_states,
            "rate_states": sm.rate_states, "rate_joints": plant.rate_joints,
            "params": np.array(list(vehicle.params.values()), dtype=float), "gains": gains, "lower": lower,
            "upper": upper,
        }  # fmt: skip
        # The packed call holds addresses only (run_packed): these arrays, in run's kinds, live here.
        self._read_only = {name: as_kind(kinds[name], value) for name, value in read_only.items()}
        self._path_data = path_data(path)
        self.tolerance = tolerance
        self.y = np.zeros((count, 2))
        self.u_path, self.dist, self.s_last = np.zeros(count), np.zeros(count), np.zeros(count)
        self.seg, self.at_end = np.zeros(count, dtype=np.int64), np.zeros(count, dtype=np.bool_)
        for i, x in enumerate(x0):
            self.y[i] = vehicle.output(x)
            p = path.project(self.y[i], near_s=None if near_s is None else near_s[i])
            if abs(p.distance) >= path.tube_radius:
                which = "the initial output point" if count == 1 else f"start {i}'s output point"
                raise ValueError(
                    f"{which} is {abs(p.distance):.3g} m from path {path.name!r}, outside its tube "
                    f"(radius {path.tube_radius:.3g} m); start closer"
                )
            self.u_path[i], self.seg[i], self.dist[i], self.at_end[i], self.s_last[i] = (
                p.u, p.segment, p.distance, p.at_end, p.s
            )  # fmt: skip
        self.open_target = path.length - self.s_last
        speeds = np.array([math.hypot(*vehicle.fgh(x)[0][:2]) for x in x0])
        self.slip_limit = max_slip_ratio * speeds
        self.progress, self.slip = np.zeros(count), np.zeros(count)
        self.status = np.zeros(count, dtype=np.int64)
        self.stop_time = np.full(count, np.nan)
        self.resume = np.zeros(1, dtype=np.int64)  # the physics step to go on from within a period
        self.targets = np.zeros(plant.qadr.shape)
        self.metrics = np.zeros((count, 5))  # sum e^2, max |e|, rows, max slip, saturated rows
        self._work = {
            "x": np.zeros((count, vehicle.n)),
            "u": np.zeros(count),
            "work": np.zeros(13 + self.r + vehicle.n),
        }
        self._warnings = warning_counters(plant.data)

    def slots(self) -> int:
        """Row slots of the whole run: ``ceil(k_end / every) + 1``."""
        return -(-self.k_end // self.every) + 1

    def advance(self, k0: int, rows: np.ndarray, slot0: int) -> int:
        """Run from step ``k0`` while rows fit in ``rows`` (B, N, width), whose first slot is ``slot0``;
        returns the next step (past ``k_end`` when done). The cold searches the compiled one declines
        (its derivative-free part) are done here."""
        # A step whose period ends the run writes its last row into the next step's slot: stop at
        # the last step whose next slot is in ``rows`` (at least one step).
        k_stop = min(self.k_end + 1, max((slot0 + len(rows) - 1) * self.every, k0 + 1))
        k = self._call(k0, k_stop, rows, slot0)
        for i in np.flatnonzero(self.status == loop.NEEDS_COLD):
            self._cold(i)
        return k

    def compile(self, *, on_first_compile: Callable[[], None] | None = None) -> None:
        """Compile (or load from the cache) outside any timing: a call that runs no step.
        ``on_first_compile``: called as a compile for the loop's first use starts (not on a load)."""
        what = f"the {self.vehicle.name}'s closed loop"
        with compiling(self._module, "run_packed", what=what, on_first_compile=on_first_compile):
            self._call(self.k_end + 1, self.k_end + 1, np.zeros((1, len(self.status), self.width)), 0)

    def _call(self, k0: int, k_stop: int, rows: np.ndarray, slot0: int) -> int:
        p = self.plant
        values = {
            **self._read_only,
            "mode": p.mode, "m": p.model._address, "d": p.data._address, "qpos": p.data.qpos, "qvel": p.data.qvel,
            "qacc": p.data.qacc, "ctrl": p.data.ctrl, "act_vel": p.data.actuator_velocity, "warnings": self._warnings,
            "path": self._path_data, "limit": self.vehicle.input_limit, "tolerance": self.tolerance,
            "timestep": p.model.opt.timestep, "period": self.period, "substeps": self.substeps, "k0": k0,
            "k_stop": k_stop, "k_end": self.k_end, "every": self.every, "slot0": slot0, "lap_target": self.lap_target,
            "open_target": self.open_target, "slip_limit": self.slip_limit, "u_path": self.u_path, "dist": self.dist,
            "progress": self.progress, "s_last": self.s_last, "seg": self.seg, "at_end": self.at_end, "y": self.y,
            "slip_now": self.slip, "status": self.status, "stop_time": self.stop_time,
            "resume": self.resume, "tg": self.targets,
            "metrics": self.metrics, "rows": rows, **self._work,
        }  # fmt: skip
        table, _scalars = pack(loop.RUN_ARGUMENTS, values)  # the table addresses _scalars: keep it to the call
        return self.run(table)

    def _cold(self, i: int) -> None:
        """:func:`project_cold` for vehicle ``i``, which then runs on."""
        project_cold(self.path, self, i)
        self.status[i] = loop.RUNNING

    def reason(self, i: int) -> tuple[str, str]:
        """(status, reason) of vehicle ``i`` as :func:`tflsim.runs.simulation.simulate` words them."""
        code = int(self.status[i])
        if code == loop.RUNNING:
            return "ok", "duration reached"
        if code == loop.FINISHED and self.path.closed:
            return "ok", f"completed {self.laps:g} lap(s)"
        why = rules.reason(code, t=float(self.stop_time[i]), e=abs(self.dist[i]), slip=self.slip[i])
        return ("ok" if code == loop.FINISHED else "failed"), why

"""One vehicle on one path, stepped at the control rate: the core the simulator and the environments share.

A :class:`Rollout` owns the plant (MuJoCo model or symbolic twin), the projection of
the output point onto the path, the progress along it, the disturbances and the log
of rows from which a :class:`~tflsim.runs.simulation.Result` is built. Whoever decides the
input (a controller in :func:`tflsim.runs.simulation.simulate`, an agent in the gymnasium
environment) calls :meth:`Rollout.apply` once per control period; both therefore see
the same physics, timing and disturbances, step for step.

Row convention: row k holds the state at ``t_k = k * period`` and the input applied
on ``[t_k, t_k+1)``; the last row (the state the run ended in) has no input (NaN).
"""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np

from models import PhysicsOptions, Vehicle, VehiclePhysics
from models.fleet import Fleet
from paths import Path
from paths.projection import Projection
from tflsim.sim import rules
from tflsim.sim.ideal import rk4_step
from tflsim.sim.result import RowLog
from tflsim.sim.scenarios import Disturbances, ScenarioError


def speed_parameter(vehicle: Vehicle) -> str:
    """Name of the parameter the drive servos hold (the speed), e.g. ``"v"``."""
    name = vehicle.spec.speed_parameter
    if name is None:
        targets = {s.target for s in vehicle.spec.servos if s.target}
        raise ValueError(f"{vehicle.name}: expected one speed parameter among servo targets, found {targets}")
    return name


class Plant:
    """The vehicle's dynamics behind one interface: ``mujoco`` or ``ode`` (RK4 of the twin).

    Args:
      vehicle: the parametrised vehicle.
      backend: ``"mujoco"`` or ``"ode"``.
      period: control period, s (the input is held over it).
      physics: MuJoCo options (mujoco backend).
      ode_step: largest RK4 step, s (ode backend).
    """

    def __init__(
        self, vehicle: Vehicle, *, backend: str, period: float, physics: PhysicsOptions, ode_step: float
    ) -> None:
        if backend not in ("mujoco", "ode"):
            raise ValueError(f"backend must be 'mujoco' or 'ode', got {backend!r}")
        self.vehicle, self.backend, self.period = vehicle, backend, period
        self._speed_name = speed_parameter(vehicle)
        self._speed_factor = 1.0
        self._twin = vehicle  # the ode backend's model at the current speed
        self.fleet = None
        if backend == "mujoco" and physics.actuation == "joint":
            self.fleet = Fleet.build(vehicle, 1, options=physics)
            self.substeps = rules.physics_steps(period, physics.timestep)
            self._u = 0.0
        elif backend == "mujoco":
            self.physics = VehiclePhysics.build(vehicle, options=physics)
            self.substeps = rules.physics_steps(period, physics.timestep)
            model = self.physics.model
            self._drive = np.array(
                [model.actuator(s.actuator).id for s in vehicle.spec.servos if s.target == self._speed_name]
            )
            self._drive_bias = model.actuator_biasprm[self._drive, 0].copy()
            servo_ids = list(self.physics.servo_actuators)
            self._drive_servos = np.array([servo_ids.index(a) for a in self._drive])
            self._targets = self.physics.servo_targets.copy()  # what the servos hold now
        else:
            self.substeps = max(1, math.ceil(period / ode_step))
        self.x = np.zeros(vehicle.n)

    def reset(self, x: np.ndarray) -> None:
        """Put the plant at state ``x`` (n,), at nominal speed."""
        self.set_speed_factor(1.0)
        self.x = np.array(x, dtype=float)
        if self.fleet is not None:
            self.data = mujoco.MjData(self.fleet.model)
            self._u = 0.0
            self._place()
            self._warnings = self.data.warning.number
        elif self.backend == "mujoco":
            self.data = self.physics.make_data(self.x)
            self._warnings = self.data.warning.number  # a live view; iterating data.warning is slow

    def set_state(self, x: np.ndarray) -> None:
        """Move the plant to ``x`` (a sudden push), keeping the model's velocities consistent."""
        self.x = np.array(x, dtype=float)
        if self.fleet is not None:
            self._place()
        elif self.backend == "mujoco":
            u = float(self.data.ctrl[self.physics.input_actuator])
            self.physics.set_state(self.data, self.x, u0=u)

    @property
    def speed_factor(self) -> float:
        """The speed held now over nominal."""
        return self._speed_factor

    def set_speed_factor(self, factor: float) -> None:
        """Hold the speed at ``factor`` x nominal (the drive servos' target, or the twin's parameter)."""
        if factor == self._speed_factor:
            return
        self._speed_factor = factor
        if self.backend == "mujoco" and self.fleet is None:
            self.physics.model.actuator_biasprm[self._drive, 0] = self._drive_bias * factor
            self._targets[self._drive_servos] = self.physics.servo_targets[self._drive_servos] * factor
        else:
            params = dict(self.vehicle.params)
            params[self._speed_name] *= factor
            self._twin = replace(self.vehicle, params=params)

    def substep(self, u: float) -> tuple[float, bool]:
        """Advance one physics step (mujoco) or RK4 step (ode) with ``u`` held; returns (largest servo
        slip m/s, MuJoCo warned). ``substeps`` of them make a control period."""
        if self.fleet is not None:
            return self._substep_joint_servos(u)
        if self.backend == "mujoco":
            data, model = self.data, self.physics.model
            data.ctrl[self.physics.input_actuator] = u
            mujoco.mj_step(model, data)
            self.x = self.physics.state(data)
            slip = float(np.max(np.abs(self.physics.constraint_error(data, targets=self._targets))))
            return slip, bool(self._warnings.any())
        with np.errstate(all="ignore"):  # a diverging state is reported by the caller, not warned
            self.x = rk4_step(self._twin, self.x, u, self.period / self.substeps)
        return 0.0, False

    def _place(self) -> None:
        """Put the fleet model at ``self.x``, moving as the twin does under the input held now."""
        mujoco.mj_resetData(self.fleet.model, self.data)
        xdot = self._twin.xdot(self.x, self._u)
        self.fleet.set_states(self.data, self.x[None], xdot[None], np.array([0]))
        mujoco.mj_forward(self.fleet.model, self.data)

    def _substep_joint_servos(self, u: float) -> tuple[float, bool]:
        """:meth:`substep` on the fleet model: the servo targets from the twin before the physics step."""
        fleet, data = self.fleet, self.data
        self._u = u
        x = fleet.states(data)
        targets = fleet.targets(x, self._twin.xdot(x[0], u)[None])[0]
        data.ctrl[fleet.servo[0]] = targets
        mujoco.mj_step(fleet.model, data)
        self.x = fleet.states(data)[0]
        slip = float(np.max(np.abs(data.qvel[fleet.dof_adr[0]] - targets)))
        return slip, bool(self._warnings.any())


class Rollout:
    """A run in progress: plant, projection, progress, disturbances and the row log.

    Args:
      vehicle, path: what runs where.
      backend, period, physics, ode_step: see :class:`Plant`.
      disturbances: the scenarios acting on the run.
      seed: seeds the disturbances' random draws (noise, gust directions).
      max_slip_ratio: a servo slip above this fraction of the speed counts as divergence.
      laps: laps of a closed path that complete the run (``None``: none, a time limit ends it); within
        a period, a completed run is no longer checked against the tube (:meth:`apply`).
    """

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        *,
        backend: str = "mujoco",
        period: float = 1e-3,
        physics: PhysicsOptions = PhysicsOptions(),
        ode_step: float = 0.005,
        disturbances: Disturbances = Disturbances(),
        seed: int | None = None,
        max_slip_ratio: float = 0.1,
        laps: float | None = None,
    ) -> None:
        self.vehicle, self.path, self.period = vehicle, path, period
        self.lap_target = laps * path.length if laps is not None and path.closed else -1.0
        self.disturbances = disturbances
        if backend == "ode" and disturbances.physics(physics) != physics:
            raise ScenarioError(
                f"scenario {disturbances.spec!r} changes MuJoCo's servos; the ode backend has none: "
                "use the mujoco backend"
            )
        self.plant = Plant(
            vehicle, backend=backend, period=period, physics=disturbances.physics(physics), ode_step=ode_step
        )
        self.seed = seed
        self.max_slip_ratio = max_slip_ratio
        self.log = RowLog(vehicle.n)

    @property
    def x(self) -> np.ndarray:
        """The true state (n,)."""
        return self.plant.x

    @property
    def t(self) -> float:
        """Simulation time, s (between control updates where a run ended within a period)."""
        return rules.physics_time(self.step_count, self.substep, self.plant.substeps, self.period)

    def reset(self, x0: np.ndarray, *, near_s: float | None = None) -> Projection:
        """Start at ``x0`` (n,); returns the output point's projection (``near_s``: the arc length, m,
        the vehicle was placed beside, a start for the projection: see :meth:`paths.Path.project`).

        Raises:
          ValueError: the output point is outside the path's tube.
        """
        self.rng = np.random.default_rng(self.seed)
        self.memory: dict[str, float] = {}
        self.plant.reset(x0)
        y = self.vehicle.output(self.plant.x)
        self.projection = self.path.project(y, near_s=near_s)
        if abs(self.projection.distance) >= self.path.tube_radius:
            raise ValueError(
                f"the initial output point is {abs(self.projection.distance):.3g} m from path {self.path.name!r}, "
                f"outside its tube (radius {self.path.tube_radius:.3g} m); start closer"
            )
        self.y = y
        self.start_s = self.projection.s
        self.progress, self.slip, self.step_count, self.substep = 0.0, 0.0, 0, 0
        self.code = rules.RUNNING
        self.speed = float(np.hypot(*self.vehicle.fgh(self.plant.x)[0][:2]))  # the steered point's, in the twin
        self.log = RowLog(self.vehicle.n)
        return self.projection

    @property
    def target_progress(self) -> float:
        """Progress (m) that completes an open path: its remaining length from the start."""
        return self.path.length - self.start_s

    def measured_state(self) -> np.ndarray:
        """The state as a controller sees it (with any measurement noise), (n,)."""
        return self.disturbances.measure(self.plant.x, self.vehicle, self.rng)

    def row(self, u: float, *, saturated: bool = False, singular: bool = False, xi: tuple[float, ...] = ()) -> tuple:
        """The row of the current state with the input ``u`` applied from now (NaN: none), as
        :meth:`tflsim.sim.result.RowLog.append` takes it."""
        return (
            self.t,
            self.plant.x,
            u,
            self.projection.distance,
            self.progress,
            saturated,
            singular,
            self.slip,
            self.y,
            self.projection.s,
            xi,
        )

    def record(self, u: float, *, saturated: bool = False, singular: bool = False, xi: tuple[float, ...] = ()) -> None:
        """Append :meth:`row` to the log."""
        self.log.append(*self.row(u, saturated=saturated, singular=singular, xi=xi))

    def apply(self, u: float, *, saturated: bool = False, singular: bool = False, xi: tuple[float, ...] = ()) -> str:
        """Apply the commanded ``u`` for one period (through any actuator disturbance), logging the
        current row with the input the vehicle got. The rules of :mod:`tflsim.sim.rules` run after every
        physics step: returns ``""``, or why the run ended within the period, at the physics step it
        ended at (:attr:`t`); :attr:`code` says which ending (``tflsim.sim.rules``)."""
        t, dt = self.t, self.period
        applied = self.disturbances.actuate(u, self.vehicle.input_limit, dt, self.memory)
        self.record(applied, saturated=saturated, singular=singular, xi=xi)
        push = self.disturbances.push(t, dt, self.rng)
        if push:
            x = self.plant.x.copy()
            x[:2] += push * np.asarray(self.projection.normal)
            self.plant.set_state(x)
        self.plant.set_speed_factor(self.disturbances.speed_factor(t))
        limit = self.max_slip_ratio * self.speed * self.plant.speed_factor
        if self.plant.backend != "mujoco":
            limit = math.inf  # the ode backend has no servos to slip
        for sub in range(1, self.plant.substeps + 1):
            self.slip, warned = self.plant.substep(applied)
            self.substep = sub
            x = self.plant.x
            last = sub == self.plant.substeps  # the slip is judged at the period's end (tflsim.sim.rules)
            self.code = rules.divergence(bool(np.all(np.isfinite(x))), warned, self.slip, limit if last else math.inf)
            if self.code != rules.RUNNING:
                return rules.reason(self.code, t=self.t, slip=self.slip)
            s_before = self.projection.s
            self.y = self.vehicle.output(x)
            self.projection = self.path.project(self.y, hint=self.projection)
            self.progress += self.path.travelled(s_before, self.projection.s)
            if not self._completed():
                self.code = self._off_path()
                if self.code != rules.RUNNING:
                    return rules.reason(self.code, t=self.t, e=abs(self.projection.distance))
        self.step_count += 1
        self.substep = 0
        return ""

    def _completed(self) -> bool:
        """:func:`tflsim.sim.rules.completed` for this run (``lap_target``: see :meth:`reset`)."""
        p = self.projection
        return rules.completed(
            self.path.closed, self.path.length, self.lap_target, self.target_progress, self.progress, p.at_end, p.s
        )

    def _off_path(self) -> int:
        p = self.projection
        return rules.off_path(self.path.tube_radius, self.path.length, p.distance, p.at_end, p.s)

    def completed(self, laps: float) -> str:
        """Why the run is complete (``laps`` of a closed path, or an open path's far end), else ``""``."""
        p = self.projection
        lap_target = laps * self.path.length
        if not rules.completed(
            self.path.closed, self.path.length, lap_target, self.target_progress, self.progress, p.at_end, p.s
        ):
            return ""
        return f"completed {laps:g} lap(s)" if self.path.closed else rules.REASONS[rules.FINISHED]

    def left_tube(self) -> str:
        """Why the output point is out of the path's tube (or back before an open path's start), else ``""``."""
        code = self._off_path()
        return "" if code == rules.RUNNING else rules.reason(code, t=self.t, e=abs(self.projection.distance))

"""Closed-loop simulation: a vehicle, a path and a controller from an initial condition to a result.

Two backends share this loop: ``"mujoco"`` (the MJCF model, constraints enforced by
actuators) and ``"ode"`` (the symbolic twin, RK4 with the input held over each control
period: the ideal reference). A run never raises on divergence: a non-finite state,
a MuJoCo warning, leaving the path's tube or a singular controller ends it with
``status = "failed"`` and a reason.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers import Controller
from models import PhysicsOptions, Vehicle, VehiclePhysics
from paths import Path
from tflsim.ideal import rk4_step


@dataclass(frozen=True)
class InitialCondition:
    """Where a run starts.

    Attributes:
      s: arc length of the start on the path, m.
      offset: lateral offset of the output point, m (left positive).
      heading_offset: added to the heading state(s), rad.
      state: an explicit state instead (n,), overriding the others.
    """

    s: float = 0.0
    offset: float = 0.0
    heading_offset: float = 0.0
    state: tuple[float, ...] | None = None

    def resolve(self, vehicle: Vehicle, path: Path) -> np.ndarray:
        """The initial state (n,)."""
        if self.state is not None:
            if len(self.state) != vehicle.n:
                raise ValueError(f"initial state needs {vehicle.n} numbers ({', '.join(vehicle.spec.state_names)})")
            return np.array(self.state, dtype=float)
        f = path.frenet(np.array(self.s))
        heading = math.atan2(f["T"][1], f["T"][0])
        x = vehicle.state_on_path(path.position(np.array(self.s)), heading, float(f["kappa"]))
        x[:2] += self.offset * np.asarray(f["N"])  # shift the whole vehicle sideways
        for i, state in enumerate(vehicle.spec.states):
            if state.unit == "rad" and "heading" in state.description:
                x[i] += self.heading_offset
        return x


@dataclass(frozen=True)
class SimulationOptions:
    """How to run.

    Attributes:
      backend: ``"mujoco"`` or ``"ode"``.
      duration: simulated time, s; ``None``: until the end of an open path or ``laps`` of a closed one.
      laps: laps of a closed path when ``duration`` is ``None``.
      control_period: s between control updates; ``None``: every physics step.
      physics: MuJoCo time step and servo rate.
      ode_step: largest RK4 step of the ode backend, s.
    """

    backend: str = "mujoco"
    duration: float | None = None
    laps: float = 1.0
    control_period: float | None = None
    physics: PhysicsOptions = field(default_factory=PhysicsOptions)
    ode_step: float = 0.005


@dataclass
class Result:
    """A run's series (one row per control update) and outcome.

    Attributes:
      times: (k,) s. states: (k, n). inputs: (k,) the applied u.
      errors: (k,) signed cross-track error of the output point, m. progress: (k,) arc
      length travelled, m (unwrapped over laps). saturated, singular: (k,) bool.
      max_slip: (k,) largest constraint-servo velocity error, m/s (mujoco; zeros for ode).
      output_points: (k, 2) the output point y = h(x), m. path_s: (k,) its closest point's arc
      length, m. target_progress: the progress that completes the run, m.
      status: ``"ok"`` or ``"failed"``; reason: why the run ended.
      wall_time: s.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    errors: np.ndarray
    progress: np.ndarray
    saturated: np.ndarray
    singular: np.ndarray
    max_slip: np.ndarray
    output_points: np.ndarray
    path_s: np.ndarray
    target_progress: float
    status: str
    reason: str
    wall_time: float


def simulate(
    vehicle: Vehicle,
    path: Path,
    controller: Controller,
    *,
    initial: InitialCondition = InitialCondition(),
    options: SimulationOptions = SimulationOptions(),
) -> Result:
    """Run ``controller`` on ``vehicle`` along ``path`` (see the module docstring)."""
    if options.backend not in ("mujoco", "ode"):
        raise ValueError(f"backend must be 'mujoco' or 'ode', got {options.backend!r}")
    x = initial.resolve(vehicle, path)
    hint = path.project(vehicle.output(x))
    if abs(hint.distance) >= path.tube_radius:
        raise ValueError(
            f"the initial output point is {abs(hint.distance):.3g} m from path {path.name!r}, outside its tube "
            f"(radius {path.tube_radius:.3g} m); start closer"
        )
    dt_physics = options.physics.timestep
    period = options.control_period or dt_physics
    if options.duration is not None:
        duration = options.duration
    else:
        speed = float(np.hypot(*vehicle.fgh(x)[0][:2]))  # the steered point's speed in the twin
        duration = (options.laps if path.closed else 1.0) * path.length / speed * 1.5
    target_progress = options.laps * path.length if path.closed else path.length - hint.s
    controller.reset()
    if options.backend == "mujoco":
        physics = VehiclePhysics.build(vehicle, options=options.physics)
        data = physics.make_data(x)
        warnings = data.warning.number  # a live view; iterating data.warning costs ~60 us
        substeps = max(1, round(period / dt_physics))
    else:
        substeps = max(1, math.ceil(period / options.ode_step))
    rows: list[tuple] = []
    progress, s_last = 0.0, hint.s
    status, reason = "ok", "duration reached"
    start = time.perf_counter()
    t = 0.0
    while t < duration - 1e-12:
        out = controller.control(x, t)
        if out.singular:
            status, reason = "failed", f"controller singular at t = {t:.3f} s"
            break
        slip = 0.0
        if options.backend == "mujoco":
            data.ctrl[physics.input_actuator] = out.u
            for _ in range(substeps):
                mujoco.mj_step(physics.model, data)
            slip = float(np.max(np.abs(physics.constraint_error(data))))
            x = physics.state(data)
            warned = bool(warnings.any())
        else:
            for _ in range(substeps):
                x = rk4_step(vehicle, x, out.u, period / substeps)
            warned = False
        t += period
        if not np.all(np.isfinite(x)) or warned:
            status, reason = "failed", f"simulation diverged at t = {t:.3f} s" + (" (MuJoCo warning)" if warned else "")
            break
        y = vehicle.output(x)  # once per step: the projection and the record share it
        hint = path.project(y, hint=hint)
        s_now = hint.s
        ds = s_now - s_last
        if path.closed:
            ds = (ds + path.length / 2) % path.length - path.length / 2
        progress += ds
        s_last = s_now
        rows.append((t, x.copy(), out.u, hint.distance, progress, out.saturated, out.singular, slip, y, s_now))
        if abs(hint.distance) >= path.tube_radius:
            status, reason = "failed", f"left the path's tube (|e| = {abs(hint.distance):.3g} m) at t = {t:.3f} s"
            break
        if progress >= target_progress or (hint.at_end and not path.closed):
            reason = f"completed {options.laps:g} lap(s)" if path.closed else "reached the end of the path"
            break
    wall = time.perf_counter() - start
    if not rows:
        rows.append((0.0, x.copy(), 0.0, hint.distance, 0.0, False, True, 0.0, vehicle.output(x), hint.s))
    columns = list(zip(*rows))
    return Result(
        times=np.array(columns[0]),
        states=np.array(columns[1]),
        inputs=np.array(columns[2]),
        errors=np.array(columns[3]),
        progress=np.array(columns[4]),
        saturated=np.array(columns[5], dtype=bool),
        singular=np.array(columns[6], dtype=bool),
        max_slip=np.array(columns[7]),
        output_points=np.array(columns[8]),
        path_s=np.array(columns[9]),
        target_progress=target_progress,
        status=status,
        reason=reason,
        wall_time=wall,
    )

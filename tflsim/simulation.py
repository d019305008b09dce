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
from collections.abc import Callable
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

    @property
    def on_path(self) -> bool:
        """Whether this starts on Gamma* (no offsets, no explicit state)."""
        return self.state is None and self.offset == 0.0 and self.heading_offset == 0.0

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
      max_slip_ratio: a constraint servo velocity error above this fraction of the vehicle's
        speed ends the run as diverged (mujoco): the constraints no longer hold.
    """

    backend: str = "mujoco"
    duration: float | None = None
    laps: float = 1.0
    control_period: float | None = None
    physics: PhysicsOptions = field(default_factory=PhysicsOptions)
    ode_step: float = 0.005
    max_slip_ratio: float = 0.1


@dataclass
class Result:
    """A run's series (one row per control update, the first at t = 0) and outcome.

    Row k holds the state at ``times[k]`` and the input applied from then on.

    Attributes:
      times: (k,) s. states: (k, n). inputs: (k,) u (the vehicle's input unit).
      errors: (k,) signed cross-track error of the output point, m (left of the path positive).
      progress: (k,) arc length travelled, m (unwrapped over laps).
      saturated, singular: (k,) bool, the controller's flags.
      max_slip: (k,) largest constraint-servo velocity error, m/s (mujoco; zeros for ode).
      output_points: (k, 2) the output point y = h(x), m. path_s: (k,) its closest point's arc length, m.
      speeds: (k,) speed of the output point, m/s (finite difference over the control period).
      heading_errors: (k,) direction of the output point's motion minus the path's tangent, rad.
      xi: (k, r) transverse coordinates (alpha, L_f alpha, ...) of TFL laws, (k, 0) for others.
      target_progress: the progress that completes the run, m.
      path_length: m. path_closed: whether the path is a loop.
      started_on_path: the run started on Gamma* (its largest error is the invariance error).
      status: ``"ok"`` or ``"failed"``; reason: why the run ended. wall_time: s.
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
    speeds: np.ndarray
    heading_errors: np.ndarray
    xi: np.ndarray
    target_progress: float
    path_length: float
    path_closed: bool
    started_on_path: bool
    status: str
    reason: str
    wall_time: float


def motion_series(times: np.ndarray, points: np.ndarray, tangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speed (k,) m/s and heading error (k,) rad of a point's motion from its samples.

    Args:
      times: (k,) s. points: (k, 2) m. tangents: (k, 2) unit path tangents at the points' projections.

    Each sample uses the motion from the previous one (the first, the motion to the second).
    """
    if len(times) < 2:
        return np.zeros(len(times)), np.zeros(len(times))
    motion = np.diff(points, axis=0)
    motion = np.vstack([motion[:1], motion])
    dt = np.diff(times)
    dt = np.r_[dt[:1], dt]
    speeds = np.hypot(motion[:, 0], motion[:, 1]) / dt
    cross = motion[:, 0] * tangents[:, 1] - motion[:, 1] * tangents[:, 0]
    dot = np.einsum("ij,ij->i", motion, tangents)
    return speeds, np.arctan2(-cross, dot)


def _padded(rows: tuple[tuple[float, ...], ...]) -> np.ndarray:
    """(k, r) array of rows of up to r numbers, NaN where a row is shorter."""
    width = max(len(row) for row in rows)
    out = np.full((len(rows), width), np.nan)
    for k, row in enumerate(rows):
        out[k, : len(row)] = row
    return out


def simulate(
    vehicle: Vehicle,
    path: Path,
    controller: Controller,
    *,
    initial: InitialCondition = InitialCondition(),
    options: SimulationOptions = SimulationOptions(),
    on_progress: Callable[[float], None] | None = None,
) -> Result:
    """Run ``controller`` on ``vehicle`` along ``path`` (see the module docstring).

    Args:
      on_progress: called now and then with the fraction of the run done, in [0, 1]
        (for a progress bar; the simulation itself does no I/O).

    Raises:
      ValueError: an unknown backend, or a start outside the path's tube.
    """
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
    speed = float(np.hypot(*vehicle.fgh(x)[0][:2]))  # the steered point's speed in the twin
    max_slip = options.max_slip_ratio * speed
    if options.duration is not None:
        duration = options.duration
    else:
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
    progress, s_last, slip = 0.0, hint.s, 0.0
    status, reason = "ok", "duration reached"
    start = time.perf_counter()
    step = 0
    while True:
        t = step * period
        y = vehicle.output(x)  # once per step: the projection and the record share it
        if step:
            hint = path.project(y, hint=hint)
            ds = hint.s - s_last
            if path.closed:
                ds = (ds + path.length / 2) % path.length - path.length / 2
            progress += ds
            s_last = hint.s
        out = controller.control(x, t)
        rows.append((t, x, out.u, hint.distance, progress, out.saturated, out.singular, slip, y, hint.s, out.xi))
        if on_progress is not None and step % 1000 == 0:
            on_progress(min(1.0, max(t / duration, progress / target_progress if target_progress > 0 else 0.0)))
        # Completion first: past an open path's end the laws are undefined, which is no failure.
        if progress >= target_progress - 1e-9 or (step and hint.at_end and not path.closed):
            reason = f"completed {options.laps:g} lap(s)" if path.closed else "reached the end of the path"
            break
        if abs(hint.distance) >= path.tube_radius:
            status, reason = "failed", f"left the path's tube (|e| = {abs(hint.distance):.3g} m) at t = {t:.3f} s"
            break
        if out.singular:
            status, reason = "failed", f"controller singular at t = {t:.3f} s"
            break
        if t >= duration - 1e-9:
            break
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
        step += 1
        if not np.all(np.isfinite(x)) or warned or slip > max_slip:
            t = step * period
            why = " (MuJoCo warning)" if warned else f" (constraint slip {slip:.3g} m/s)" if slip > max_slip else ""
            status, reason = "failed", f"simulation diverged at t = {t:.3f} s{why}"
            break
    wall = time.perf_counter() - start
    if on_progress is not None:
        on_progress(1.0)
    columns = list(zip(*rows))
    times, points, path_s = np.array(columns[0]), np.array(columns[8]), np.array(columns[9])
    tangents = path.frenet(np.mod(path_s, path.length) if path.closed else path_s)["T"].reshape(-1, 2)
    speeds, heading_errors = motion_series(times, points, tangents)
    return Result(
        times=times,
        states=np.array(columns[1]),
        inputs=np.array(columns[2], dtype=float),
        errors=np.array(columns[3], dtype=float),
        progress=np.array(columns[4], dtype=float),
        saturated=np.array(columns[5], dtype=bool),
        singular=np.array(columns[6], dtype=bool),
        max_slip=np.array(columns[7], dtype=float),
        output_points=points,
        path_s=path_s,
        speeds=speeds,
        heading_errors=heading_errors,
        xi=_padded(columns[10]),
        target_progress=target_progress,
        path_length=path.length,
        path_closed=path.closed,
        started_on_path=initial.on_path,
        status=status,
        reason=reason,
        wall_time=wall,
    )

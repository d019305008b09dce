"""Closed-loop simulation: a vehicle, a path and a controller from an initial condition to a result.

Two backends share this loop: ``"mujoco"`` (the MJCF model, constraints enforced by
actuators) and ``"ode"`` (the symbolic twin, RK4 with the input held over each control
period: the ideal reference), stepped by :class:`tflsim.sim.rollout.Rollout`, which the
gymnasium environments share. A run never raises on divergence: a non-finite state,
a MuJoCo warning, leaving the path's tube or a singular controller ends it with
``status = "failed"`` and a reason.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from controllers import Controller
from models import PhysicsOptions, Vehicle
from paths import Path
from tflsim.kernels.fast_path import compiled_loop_applies
from tflsim.sim import rules
from tflsim.sim.result import ChunkStream, Result, RowLog, build_result
from tflsim.sim.rollout import Rollout
from tflsim.sim.scenarios import get_scenario

__all__ = ["InitialCondition", "Result", "SimulationOptions", "place_beside", "simulate", "start_offset_limit"]


@dataclass(frozen=True)
class InitialCondition:
    """Where a run starts.

    Attributes:
      s: arc length of the start on the path, m.
      offset: lateral offset of the output point, m (left positive).
      heading_offset: added to the heading state(s), rad: the vehicle turns about its output point.
      state: an explicit state instead (n,), overriding the others.
    """

    s: float = 0.0
    offset: float = 0.0
    heading_offset: float = 0.0
    state: tuple[float, ...] | None = None

    @property
    def near_s(self) -> float | None:
        """The arc length (m) the start is placed beside, where its projection starts from (see
        :meth:`paths.Path.project`); ``None`` for an explicit state."""
        return self.s if self.state is None else None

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
        frame = path.frenet(np.array(self.s))
        return place_beside(vehicle, frame, offset=self.offset, heading_offset=self.heading_offset)


def start_offset_limit(offset_range: float, tube_radius: float) -> float:
    """The largest sideways offset (m) a random start is drawn with: ``offset_range``, but half the
    tube radius at most (a start nearer the tube's edge would end before the controller acts)."""
    return min(offset_range, tube_radius / 2)


def place_beside(vehicle: Vehicle, frame: Mapping[str, Any], *, offset: float, heading_offset: float) -> np.ndarray:
    """The state (n,) moving along a path where :meth:`paths.Path.frenet` gave ``frame`` (one arc
    length's ``point``, ``T``, ``N`` (2,), m and unit, arrays or pairs, and ``kappa``, 1/m), shifted
    ``offset`` m along ``N`` and turned ``heading_offset`` rad about its output point:
    :meth:`InitialCondition.resolve` for frames looked up elsewhere (a vector env's restarts look up
    all of theirs in one compiled call)."""
    heading = math.atan2(frame["T"][1], frame["T"][0])
    x = vehicle.state_on_path(frame["point"], heading, float(frame["kappa"]))
    x[:2] += offset * np.asarray(frame["N"])  # shift the whole vehicle sideways
    if heading_offset:
        y = vehicle.output(x)
        x[list(vehicle.spec.heading_states)] += heading_offset
        # Turn the vehicle about its output point (a trailer's axle would otherwise swing by L dtheta).
        x[:2] += y - vehicle.output(x)
    return x


#: Control steps from which ``SimulationOptions(compiled=None)`` takes the compiled loop: about
#: where the time its faster steps save pays for loading it (numba's import and cached code).
AUTO_COMPILED_STEPS = 5000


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
      scenario: disturbances, a spec of :func:`tflsim.sim.scenarios.get_scenario` (``"none"``).
      seed: seeds the disturbances' random draws.
      compiled: run TFL (distance function, no scenario, mujoco) in the compiled loop of
        :mod:`tflsim.kernels.closed_loop`, which gives the Python loop's rows (to 1e-9) many times
        faster; ``None``: where it applies and the run has ``AUTO_COMPILED_STEPS`` control steps
        or more (shorter runs would not pay for loading it); ``True``: wherever it applies (else Python);
        ``False``: always the Python loop.
    """

    backend: str = "mujoco"
    duration: float | None = None
    laps: float = 1.0
    control_period: float | None = None
    physics: PhysicsOptions = field(default_factory=PhysicsOptions)
    ode_step: float = 0.005
    max_slip_ratio: float = 0.1
    scenario: str = "none"
    seed: int | None = 0
    compiled: bool | None = None


def simulate(
    vehicle: Vehicle,
    path: Path,
    controller: Controller,
    *,
    initial: InitialCondition = InitialCondition(),
    options: SimulationOptions = SimulationOptions(),
    on_progress: Callable[[float], None] | None = None,
    on_chunk: Callable[[Result], None] | None = None,
    keep_rows: bool = True,
    on_first_compile: Callable[[], None] | None = None,
) -> Result:
    """Run ``controller`` on ``vehicle`` along ``path`` (see the module docstring).

    Args:
      on_progress: called now and then with the fraction of the run done, in [0, 1]
        (for a progress bar; the simulation itself does no I/O).
      on_chunk: called with the rows as they are made, in consecutive chunks (Results with status
        ``"running"``), e.g. a :class:`~tflsim.recording.writer.RecordingWriter`'s ``add``. In the compiled
        loop it runs on a worker thread beside the loop (one chunk at a time, in order); an error
        it raises surfaces at the next chunk or at the end.
      keep_rows: ``False``: the returned Result holds only the last chunk's rows (memory stays flat
        however long the run; stream the rest through ``on_chunk``).
      on_first_compile: called once, as the compiled loop starts compiling for the vehicle's first
        use (not where this process or numba's cache has it, nor in the Python loop): e.g. to
        start other compiles on a spare core meanwhile.

    Raises:
      ValueError: an unknown backend, or a start outside the path's tube.
      tflsim.sim.scenarios.ScenarioError: a bad scenario spec.
    """
    period = options.control_period or options.physics.timestep
    if options.duration is not None and period > options.duration:
        raise ValueError(
            f"the control period {period:g} s is longer than the run ({options.duration:g} s): the input would "
            "never be updated; give a shorter control period or a longer duration"
        )
    if options.compiled is not False and compiled_loop_applies(
        vehicle, path, controller, backend=options.backend, scenario=options.scenario
    ):
        x0 = initial.resolve(vehicle, path)
        start = path.project(vehicle.output(x0), near_s=initial.near_s)
        duration = options.duration
        if duration is None:
            speed = math.hypot(*vehicle.fgh(x0)[0][:2])
            duration = (options.laps if path.closed else 1.0) * path.length / speed * 1.5
        k_end = end_step(duration, period)
        if options.compiled or k_end >= AUTO_COMPILED_STEPS:
            from tflsim.kernels.fast_path import simulate_compiled  # imports numba: only when used

            return simulate_compiled(
                vehicle,
                path,
                controller,
                x0,
                duration=duration,
                k_end=k_end,
                period=period,
                physics=options.physics,
                laps=options.laps if options.duration is None else None,
                target=options.laps * path.length if path.closed else path.length - start.s,
                started_on_path=initial.on_path,
                near_s=initial.near_s,
                max_slip_ratio=options.max_slip_ratio,
                on_progress=on_progress,
                on_chunk=on_chunk,
                keep_rows=keep_rows,
                on_first_compile=on_first_compile,
            )
    rollout = Rollout(
        vehicle,
        path,
        backend=options.backend,
        period=period,
        physics=options.physics,
        ode_step=options.ode_step,
        disturbances=get_scenario(options.scenario),
        seed=options.seed,
        max_slip_ratio=options.max_slip_ratio,
        laps=options.laps if options.duration is None else None,
    )
    rollout.reset(initial.resolve(vehicle, path), near_s=initial.near_s)
    if options.duration is not None:
        duration = options.duration
    else:
        duration = (options.laps if path.closed else 1.0) * path.length / rollout.speed * 1.5
    target = options.laps * path.length if path.closed else rollout.target_progress
    stream = None
    if on_chunk is not None:
        stream = ChunkStream(vehicle.n, path, on_chunk, target_progress=target, started_on_path=initial.on_path)
    rollout.log = RowLog(vehicle.n, on_chunk=stream, keep=keep_rows)
    controller.reset()
    status, reason = "ok", ""
    solves: list[tuple[float, float, float]] = []  # (t, wall s, failed) of the controller's optimisations
    start = time.perf_counter()
    while True:
        t = rollout.t
        if on_progress is not None and rollout.step_count % 1000 == 0:
            on_progress(min(1.0, max(t / duration, rollout.progress / target if target > 0 else 0.0)))
        # Completion first: past an open path's end the laws are undefined, which is no failure.
        # A given duration runs its full time on a closed path (laps only bound the default).
        laps_done = rollout.completed(options.laps) if options.duration is None or not path.closed else ""
        reason = laps_done or ("duration reached" if t >= duration - 1e-9 else "")
        if reason:
            rollout.record(math.nan)
            break
        controller.observe_speed(rollout.disturbances.measured_speed_factor(t))
        measured = rollout.measured_state()
        if measured is rollout.x:  # no measurement noise: the loop's projection is the controller's too
            controller.offer_projection(rollout.projection, rollout.y)
        out = controller.control(measured, t)
        if not math.isnan(out.solve_time):
            solves.append((t, out.solve_time, float(out.solve_failed)))
        if out.singular:
            status, reason = "failed", rules.reason(rules.SINGULAR, t=t)
            rollout.record(math.nan, saturated=out.saturated, singular=True, xi=out.xi)
            break
        reason = rollout.apply(out.u, saturated=out.saturated, singular=out.singular, xi=out.xi)
        if reason:
            status = "failed"
            if rollout.code in (rules.LEFT_TUBE, rules.BACK_PAST_START):
                rollout.record(math.nan)  # the state it ended in (a diverged state has no row)
            break
    wall = time.perf_counter() - start
    rollout.log.flush()
    if stream is not None:
        stream.close()
    if on_progress is not None:
        on_progress(1.0)
    return build_result(
        rollout.log,
        path,
        target_progress=target,
        started_on_path=initial.on_path,
        status=status,
        reason=reason,
        wall_time=wall,
        previous=None if keep_rows or stream is None else stream.previous_before_last,
        solves=np.array(solves).reshape(-1, 3),
    )


def end_step(duration: float, period: float) -> int:
    """The first step ``k`` with ``k * period >= duration - 1e-9``, where :func:`simulate` stops."""
    k = max(0, math.ceil((duration - 1e-9) / period))
    while k > 0 and (k - 1) * period >= duration - 1e-9:
        k -= 1
    while k * period < duration - 1e-9:
        k += 1
    return k

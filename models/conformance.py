"""How far the actuator-enforced MuJoCo model departs from the ideal symbolic twin.

The same open-loop input history drives (a) the MuJoCo model through
``mujoco.rollout`` and (b) a scipy ODE integration of ``x' = f(x) + g(x) u``
at tight tolerance. :func:`compare` reports the differences after the run and
the largest constraint violation (slip) seen at each servo.

The inputs are sampled at the middle of each physics step, which matches the
continuous input the ODE sees to second order in the time step.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout
from scipy.integrate import solve_ivp

from models.physics import PhysicsOptions, VehiclePhysics
from models.spec import Vehicle

InputFunction = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class InputHistory:
    """An open-loop experiment.

    Attributes:
      name: short label.
      x0: initial state (n,).
      u: vectorised input, times (k,) s -> inputs (k,).
      breakpoints: times (s) where ``u`` is discontinuous; the ODE restarts there.
    """

    name: str
    x0: np.ndarray
    u: InputFunction
    breakpoints: tuple[float, ...] = ()


@dataclass(frozen=True)
class Conformance:
    """Differences between MuJoCo and the ideal model after one input history.

    Attributes:
      position_error_m: |y_mujoco - y_ode| at the end, output point, m.
      distance_m: path length travelled by the output point (ideal model), m.
      heading_error_rad: largest |difference| of the angle states at the end, rad.
      max_slip_mps: per servo, the largest |velocity - target| over the run, m/s.
      speed_mps: |v|, for normalising.
    """

    vehicle: str
    history: str
    duration_s: float
    timestep_s: float
    servo_rate: float
    position_error_m: float
    distance_m: float
    heading_error_rad: float
    max_slip_mps: dict[str, float]
    speed_mps: float

    @property
    def relative_position_error(self) -> float:
        """Position error over distance travelled."""
        return self.position_error_m / self.distance_m

    @property
    def relative_slip(self) -> float:
        """Largest slip at any servo over the speed."""
        return max(self.max_slip_mps.values()) / self.speed_mps


def mujoco_rollout(physics: VehiclePhysics, x0: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Open-loop MuJoCo run with ``mujoco.rollout``.

    Args:
      physics: the compiled vehicle.
      x0: initial state (n,).
      u: input at each physics step (nstep,).

    Returns:
      states (nstep, n) after each step, and servo velocity errors (nstep, k)
      at the state each step started from.
    """
    model = physics.model
    data = physics.make_data(x0, u0=float(u[0]))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, initial, spec)
    control = np.zeros((len(u), model.nu))
    control[:, physics.input_actuator] = u
    state, sensordata = rollout.rollout(model, data, initial, control[None])
    state, sensordata = state[0], sensordata[0]
    qpos = state[:, 1 : 1 + model.nq]  # FULLPHYSICS layout: time, qpos, qvel, ...
    qvel = state[:, 1 + model.nq : 1 + model.nq + model.nv]
    errors = sensordata[:, physics.servo_sensors] - physics.servo_targets
    return physics.state_map.to_state(qpos, qvel), errors


def ode_solution(vehicle: Vehicle, history: InputHistory, times: np.ndarray, *, rtol: float = 1e-11) -> np.ndarray:
    """The ideal model's states (len(times), n) under ``history`` (scipy, DOP853)."""

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        return vehicle.xdot(x, float(history.u(np.array([t]))[0]))

    edges = [0.0, *sorted(b for b in history.breakpoints if 0 < b < times[-1]), float(times[-1])]
    out = np.empty((len(times), vehicle.n))
    x = np.asarray(history.x0, dtype=float)
    for start, stop in itertools.pairwise(edges):
        inside = (times >= start) & (times <= stop)
        sol = solve_ivp(
            rhs,
            (start, stop),
            x,
            method="DOP853",
            rtol=rtol,
            atol=rtol,
            t_eval=times[inside],
            dense_output=True,
        )
        if not sol.success:
            raise RuntimeError(f"ODE integration failed: {sol.message}")
        out[inside] = sol.y.T
        x = sol.sol(stop)
    return out


def compare(
    vehicle: Vehicle,
    history: InputHistory,
    *,
    duration: float = 60.0,
    options: PhysicsOptions = PhysicsOptions(),
) -> Conformance:
    """Run ``history`` on MuJoCo and on the twin for ``duration`` seconds and compare."""
    physics = VehiclePhysics.build(vehicle, options=options)
    dt = options.timestep
    nstep = round(duration / dt)
    midpoints = (np.arange(nstep) + 0.5) * dt
    states, errors = mujoco_rollout(physics, history.x0, history.u(midpoints))
    # The ideal output path, sampled finely enough to measure its length.
    sample = np.linspace(0.0, nstep * dt, 20_001)
    ideal = ode_solution(vehicle, history, sample)
    outputs = np.array([vehicle.output(x) for x in ideal])
    angles = [i for i, s in enumerate(vehicle.spec.states) if s.unit == "rad"]
    return Conformance(
        vehicle=vehicle.name,
        history=history.name,
        duration_s=nstep * dt,
        timestep_s=dt,
        servo_rate=options.servo_rate,
        position_error_m=float(np.linalg.norm(vehicle.output(states[-1]) - outputs[-1])),
        distance_m=float(np.sum(np.linalg.norm(np.diff(outputs, axis=0), axis=1))),
        heading_error_rad=float(np.max(np.abs(states[-1, angles] - ideal[-1, angles]))),
        max_slip_mps={name: float(np.max(np.abs(errors[:, i]))) for i, name in enumerate(physics.servo_names)},
        speed_mps=abs(vehicle.v),
    )


def standard_histories(vehicle: Vehicle, *, seed: int = 0, hold: float = 2.0) -> list[InputHistory]:
    """Three open-loop experiments of the vehicle's typical size: a steady turn, a slalom, random steps.

    With ``shapes_state`` (car, hovercraft) the shapes apply to the state that
    ``u`` drives (steering angle, yaw rate), so it stays bounded; ``u`` is then
    the shape's derivative over that state's input gain. The steps are ramps
    between random levels, each ``hold`` seconds long, drawn from ``seed``.
    """
    typical = vehicle.spec.typical_manoeuvre
    amplitude = typical.amplitude
    levels = amplitude * np.random.default_rng(seed).uniform(-1.0, 1.0, size=64)
    breaks = tuple(hold * k for k in range(1, len(levels) - 1))
    omega = 2 * math.pi / 10.0  # slalom period 10 s

    def segment(t: np.ndarray) -> np.ndarray:
        return np.minimum((t // hold).astype(int), len(levels) - 2)

    x0 = np.zeros(vehicle.n)
    if not typical.shapes_state:
        return [
            InputHistory("turn", x0, lambda t: np.full_like(t, amplitude)),
            InputHistory("slalom", x0, lambda t: amplitude * np.sin(omega * t)),
            InputHistory("steps", x0, lambda t: levels[segment(t)], breaks),
        ]
    _, g, _ = vehicle.fgh(x0)
    driven = int(np.flatnonzero(g)[0])
    gain = float(g[driven])  # constant for the vehicles that shape a state

    def with_driven(value: float) -> np.ndarray:
        x = x0.copy()
        x[driven] = value
        return x

    return [
        InputHistory("turn", with_driven(amplitude), lambda t: np.zeros_like(t)),
        InputHistory("slalom", x0, lambda t: amplitude * omega * np.cos(omega * t) / gain),
        InputHistory(
            "steps",
            with_driven(levels[0]),
            lambda t: (levels[segment(t) + 1] - levels[segment(t)]) / hold / gain,
            breaks,
        ),
    ]

"""Many vehicles of one kind on one path, stepped together: the TFL law, the projection and the
physics vectorised over vehicles.

Physics: ``mujoco.rollout`` advances N independent ``MjData`` of the vehicle's model
(joint and site servos per vehicle, so the cost stays linear in N) one control period
per call. Control: the sympy-derived law lambdified over numpy arrays, with the
signed-distance jet from a batched warm-started projection. The row convention and
the failure statuses are those of :func:`tflsim.simulation.simulate`; a vehicle that
fails is frozen (its later rows repeat its last state) while the others go on.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np
import sympy as sp
from mujoco import rollout

from controllers.gains import check_hurwitz
from controllers.synthesis import abstract_law
from controllers.tfl import thesis_gains
from models import PhysicsOptions, Vehicle, VehiclePhysics
from paths import Path
from paths.frenet import frenet
from paths.implicit import THIRD_INDEX
from paths.projection import project_many
from tflsim.simulation import InitialCondition


@dataclass
class BatchResult:
    """N runs, one row per control update (the first at t = 0).

    Attributes:
      times: (k,) s. states: (k, N, n). inputs: (k, N). errors: (k, N) m. progress: (k, N) m.
      status, reason: per vehicle (``"ok"`` / ``"failed"``). wall_time: s.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    errors: np.ndarray
    progress: np.ndarray
    status: list[str]
    reason: list[str]
    wall_time: float

    @property
    def vehicle_steps_per_s(self) -> float:
        """Vehicle control steps per wall-clock second."""
        return self.errors.size / self.wall_time if self.wall_time > 0 else math.nan


def _distance_jets(tangent: np.ndarray, kappa: np.ndarray, dkappa: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`paths.implicit.distance_jet` for N points at once: (N, 10)."""
    tx, ty = tangent[:, 0], tangent[:, 1]
    nx, ny = -ty, tx
    c = 1.0 - kappa * d
    q = kappa / c
    a = dkappa / c**3
    b = kappa * kappa / (c * c)
    gq = (a * tx + b * nx, a * ty + b * ny)
    w = q * kappa / c
    t, n = (tx, ty), (nx, ny)
    third = [-gq[k] * t[i] * t[j] - w * (n[i] * t[j] + t[i] * n[j]) * t[k] for i, j, k in THIRD_INDEX]
    return np.stack([d, nx, ny, -q * tx * tx, -q * tx * ty, -q * ty * ty, *third], axis=1)


class BatchTFL:
    """The TFL law of :class:`controllers.tfl.TFLController` (distance implicit function) for N states."""

    def __init__(self, vehicle: Vehicle, path: Path, *, gains=None) -> None:
        law, _ = abstract_law(vehicle.spec)
        self.law, self.path, self.vehicle = law, path, vehicle
        self.gains = np.array(
            check_hurwitz(
                thesis_gains(law.relative_degree) if gains is None else gains, relative_degree=law.relative_degree
            )
        )
        self._fn = sp.lambdify(law.args, [list(law.xi), law.drift, law.gain], modules="numpy", cse=True)
        sym = vehicle.symbolic()
        self._output = sp.lambdify([list(sym.x), list(sym.params.values())], list(sym.h), modules="numpy")
        self._params = list(vehicle.params.values())
        self._jet_length = len(law.args[2])
        self.limit = vehicle.input_limit
        self._lower, self._upper = vehicle.state_bounds()

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """Output points (N, 2) of states (N, n)."""
        y = self._output(list(x.T), self._params)
        return np.stack([np.broadcast_to(np.asarray(c, dtype=float), (len(x),)) for c in y], axis=1)

    def control(self, x: np.ndarray, u_path: np.ndarray, seg: np.ndarray, distance: np.ndarray):
        """(u (N,), singular (N,)) at states (N, n) whose output points project to (u_path, seg)."""
        d = self.path._derivs(u_path, seg, 4)
        geometry = frenet(d)
        jets = _distance_jets(geometry["T"], geometry["kappa"], geometry["dkappa"], distance)
        xi, drift, gain = self._fn(list(x.T), self._params, list(jets[:, : self._jet_length].T))
        xi = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (len(x),)) for v in xi])
        gain = np.broadcast_to(np.asarray(gain, dtype=float), (len(x),))
        with np.errstate(divide="ignore", invalid="ignore"):
            raw = (-np.asarray(drift) - self.gains @ xi) / gain
        singular = ~np.isfinite(raw) | (np.abs(gain) < 1e-9)
        singular |= np.any(x < self._lower, axis=1) | np.any(x > self._upper, axis=1)
        singular |= np.abs(geometry["kappa"] * distance) >= 1.0  # at or beyond the centre of curvature
        return np.clip(np.nan_to_num(raw, nan=0.0), -self.limit, self.limit), singular


def simulate_batch(
    vehicle: Vehicle,
    path: Path,
    initials: list[InitialCondition],
    *,
    duration: float,
    control_period: float = 1e-3,
    physics: PhysicsOptions = PhysicsOptions(),
    projection_iterations: int = 1,
) -> BatchResult:
    """Run TFL on ``len(initials)`` copies of ``vehicle`` along ``path`` for ``duration`` s (MuJoCo).

    Args:
      projection_iterations: warm-started Newton steps per control period (more for those not yet
        converged, as in :func:`paths.projection.project_many`).

    Raises:
      ValueError: a start outside the path's tube.
    """
    law = BatchTFL(vehicle, path)
    physics_model = VehiclePhysics.build(vehicle, options=physics)
    model = physics_model.model
    substeps = max(1, round(control_period / physics.timestep))
    x = np.array([ic.resolve(vehicle, path) for ic in initials])
    count = len(x)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    nstate = mujoco.mj_stateSize(model, spec)
    state = np.zeros((count, nstate))
    scratch = mujoco.MjData(model)
    for i, xi in enumerate(x):
        physics_model.set_state(scratch, xi)
        mujoco.mj_getState(model, scratch, state[i], spec)
    qpos = slice(1, 1 + model.nq)  # FULLPHYSICS = (time, qpos, qvel, act, ...)
    qvel = slice(1 + model.nq, 1 + model.nq + model.nv)
    control = np.zeros((count, substeps, model.nu))  # u held over the period
    runner = rollout.Rollout(nthread=1)
    models, datas = [model] * count, [scratch]  # skip_checks wants the tiled lists
    y = law.outputs(x)
    u_path, seg, distance = project_many(path, y, None, 0)
    if np.any(np.abs(distance) >= path.tube_radius):
        raise ValueError("a start is outside the path's tube; start closer")
    steps = round(duration / control_period)
    rows_x = np.empty((steps + 1, count, vehicle.n))
    rows_u = np.full((steps + 1, count), np.nan)
    rows_e = np.empty((steps + 1, count))
    rows_p = np.empty((steps + 1, count))
    progress = np.zeros(count)
    s_last = path.s_of_u(u_path)
    alive = np.ones(count, dtype=bool)
    status, reason = ["ok"] * count, ["duration reached"] * count
    out_state = np.empty((count, substeps, nstate))
    out_sensor = np.empty((count, substeps, model.nsensordata))
    start = time.perf_counter()
    for k in range(steps + 1):
        rows_x[k], rows_e[k], rows_p[k] = x, distance, progress
        if k == steps:
            break
        u, singular = law.control(x, u_path, seg, distance)
        out = np.abs(distance) >= path.tube_radius
        for i in np.flatnonzero(alive & (singular | out)):
            alive[i] = False
            status[i] = "failed"
            reason[i] = (
                f"left the path's tube at t = {k * control_period:.3f} s"
                if out[i]
                else f"controller singular at t = {k * control_period:.3f} s"
            )
        u = np.where(alive, u, 0.0)
        rows_u[k] = np.where(alive, u, np.nan)
        control[:, :, physics_model.input_actuator] = u[:, None]
        runner.rollout(
            models, datas, state, control, nstep=substeps, skip_checks=True, state=out_state, sensordata=out_sensor
        )
        new = out_state[:, -1]
        state = np.where(alive[:, None], new, state)
        x = physics_model.state_map.to_state(state[:, qpos], state[:, qvel])
        y = law.outputs(x)
        u_path, seg, distance = project_many(path, y, u_path, projection_iterations, seg)
        s_now = path.s_of_u(u_path)
        ds = s_now - s_last
        if path.closed:
            ds = (ds + path.length / 2) % path.length - path.length / 2
        progress = progress + np.where(alive, ds, 0.0)
        s_last = s_now
    wall = time.perf_counter() - start
    return BatchResult(
        times=np.arange(steps + 1) * control_period,
        states=rows_x,
        inputs=rows_u,
        errors=rows_e,
        progress=rows_p,
        status=status,
        reason=reason,
        wall_time=wall,
    )

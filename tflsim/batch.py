"""Many vehicles of one kind on one path, stepped together with numpy: the TFL law, the projection
and the physics vectorised over vehicles. The engine of the vector environment; for speed,
:func:`tflsim.fleet.simulate_fleet` runs TFL compiled.

Physics: ``mujoco.rollout`` advances N independent ``MjData`` of the vehicle's model
(joint and site servos per vehicle, so the cost stays linear in N) one control period
per call. Control: the sympy-derived law lambdified over numpy arrays, with the
signed-distance jet from a batched warm-started projection. The row convention and
the failure statuses are those of :func:`tflsim.simulation.simulate`; a vehicle that
fails is frozen (its later rows repeat its last state) while the others go on.
"""

from __future__ import annotations

import time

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
from paths.implicit import distance_jet
from paths.projection import project_many
from tflsim.result import BatchResult
from tflsim.simulation import InitialCondition


class BatchTFL:
    """The TFL law of :class:`controllers.tfl.TFLController` (distance implicit function) for N states."""

    def __init__(self, vehicle: Vehicle, path: Path, *, gains=None, relative_degree: int | None = None) -> None:
        law, _ = abstract_law(vehicle.spec, relative_degree)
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

    def terms(self, x: np.ndarray, u_path: np.ndarray, seg: np.ndarray, distance: np.ndarray):
        """(xi (r, N), L_f^r alpha (N,), L_g L_f^(r-1) alpha (N,), curvature at the feet (N,))."""
        geometry = frenet(self.path._derivs(u_path, seg, 4))
        tangent = geometry["T"]
        # distance_jet's arithmetic works element-wise on arrays: the same formula, N points at once.
        jets = np.stack(
            np.broadcast_arrays(
                *distance_jet((tangent[:, 0], tangent[:, 1]), geometry["kappa"], geometry["dkappa"], distance)
            ),
            axis=1,
        )
        xi, drift, gain = self._fn(list(x.T), self._params, list(jets[:, : self._jet_length].T))
        count = len(x)
        xi = np.stack([np.broadcast_to(np.asarray(v, dtype=float), (count,)) for v in xi])
        drift = np.broadcast_to(np.asarray(drift, dtype=float), (count,))
        gain = np.broadcast_to(np.asarray(gain, dtype=float), (count,))
        return xi, drift, gain, geometry["kappa"]

    def control(self, x: np.ndarray, u_path: np.ndarray, seg: np.ndarray, distance: np.ndarray):
        """(u (N,), singular (N,)) at states (N, n) whose output points project to (u_path, seg)."""
        xi, drift, gain, kappa = self.terms(x, u_path, seg, distance)
        geometry = {"kappa": kappa}
        with np.errstate(divide="ignore", invalid="ignore"):
            raw = (-np.asarray(drift) - self.gains @ xi) / gain
        singular = ~np.isfinite(raw) | (np.abs(gain) < 1e-9)
        singular |= np.any(x < self._lower, axis=1) | np.any(x > self._upper, axis=1)
        singular |= np.abs(geometry["kappa"] * distance) >= 1.0  # at or beyond the centre of curvature
        return np.clip(np.nan_to_num(raw, nan=0.0), -self.limit, self.limit), singular


class BatchPlant:
    """N copies of a vehicle in MuJoCo with their output points projected on a path.

    Attributes:
      x: (N, n) states. y: (N, 2) output points. u_path, segment, distance: (N,) their projections
      (the path's parameter, its segment, the signed cross-track error in m). progress: (N,) m.
    """

    def __init__(
        self,
        vehicle: Vehicle,
        path: Path,
        count: int,
        *,
        control_period: float,
        physics: PhysicsOptions,
        projection_iterations: int = 1,
        relative_degree: int | None = None,
    ) -> None:
        self.vehicle, self.path, self.count = vehicle, path, count
        self.law = BatchTFL(vehicle, path, relative_degree=relative_degree)
        self.physics = VehiclePhysics.build(vehicle, options=physics)
        model = self.physics.model
        self.substeps = max(1, round(control_period / physics.timestep))
        self._spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        nstate = mujoco.mj_stateSize(model, self._spec)
        self.state = np.zeros((count, nstate))
        self._scratch = mujoco.MjData(model)
        self._qpos = slice(1, 1 + model.nq)  # FULLPHYSICS = (time, qpos, qvel, act, ...)
        self._qvel = slice(1 + model.nq, 1 + model.nq + model.nv)
        self._control = np.zeros((count, self.substeps, model.nu))  # u held over the period
        self._runner = rollout.Rollout(nthread=1)
        self._models, self._datas = [model] * count, [self._scratch]  # skip_checks wants tiled lists
        self._out_state = np.empty((count, self.substeps, nstate))
        self._out_sensor = np.empty((count, self.substeps, model.nsensordata))
        self.iterations = projection_iterations
        self.x = np.zeros((count, vehicle.n))

    def reset(self, x: np.ndarray, which: np.ndarray | None = None) -> None:
        """Put vehicles ``which`` (default all) at states ``x`` (k, n), projecting them afresh.

        Raises:
          ValueError: a start outside the path's tube.
        """
        which = np.arange(self.count) if which is None else np.asarray(which)
        model = self.physics.model
        for i, xi in zip(which, x):
            self.physics.set_state(self._scratch, xi)
            mujoco.mj_getState(model, self._scratch, self.state[i], self._spec)
        self.x[which] = x
        y = self.law.outputs(np.atleast_2d(x))
        u, seg, d = project_many(self.path, y, None, 0)
        if np.any(np.abs(d) >= self.path.tube_radius):
            raise ValueError("a start is outside the path's tube; start closer")
        if not hasattr(self, "u_path"):
            self.y, self.u_path = np.zeros((self.count, 2)), np.zeros(self.count)
            self.segment, self.distance = np.zeros(self.count, dtype=int), np.zeros(self.count)
            self.progress, self._s_last = np.zeros(self.count), np.zeros(self.count)
        self.y[which], self.u_path[which], self.segment[which], self.distance[which] = y, u, seg, d
        self.progress[which] = 0.0
        self._s_last[which] = self.path.s_of_u(u)

    def step(self, u: np.ndarray, frozen: np.ndarray | None = None) -> None:
        """Advance every vehicle one control period with inputs ``u`` (N,); ``frozen`` ones stay put."""
        self._control[:, :, self.physics.input_actuator] = u[:, None]
        self._runner.rollout(
            self._models,
            self._datas,
            self.state,
            self._control,
            nstep=self.substeps,
            skip_checks=True,
            state=self._out_state,
            sensordata=self._out_sensor,
        )
        new = self._out_state[:, -1]
        self.state = new.copy() if frozen is None else np.where(frozen[:, None], self.state, new)
        self.x = self.physics.state_map.to_state(self.state[:, self._qpos], self.state[:, self._qvel])
        self.y = self.law.outputs(self.x)
        self.u_path, self.segment, self.distance = project_many(
            self.path, self.y, self.u_path, self.iterations, self.segment
        )
        s_now = self.path.s_of_u(self.u_path)
        ds = s_now - self._s_last
        if self.path.closed:
            ds = (ds + self.path.length / 2) % self.path.length - self.path.length / 2
        self.progress = self.progress + (ds if frozen is None else np.where(frozen, 0.0, ds))
        self._s_last = s_now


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
    count = len(initials)
    plant = BatchPlant(
        vehicle,
        path,
        count,
        control_period=control_period,
        physics=physics,
        projection_iterations=projection_iterations,
    )
    plant.reset(np.array([ic.resolve(vehicle, path) for ic in initials]))
    steps = round(duration / control_period)
    rows_x = np.empty((steps + 1, count, vehicle.n))
    rows_u = np.full((steps + 1, count), np.nan)
    rows_e = np.empty((steps + 1, count))
    rows_p = np.empty((steps + 1, count))
    alive = np.ones(count, dtype=bool)
    status, reason = ["ok"] * count, ["duration reached"] * count
    start = time.perf_counter()
    for k in range(steps + 1):
        rows_x[k], rows_e[k], rows_p[k] = plant.x, plant.distance, plant.progress
        if k == steps:
            break
        u, singular = plant.law.control(plant.x, plant.u_path, plant.segment, plant.distance)
        out = np.abs(plant.distance) >= path.tube_radius
        for i in np.flatnonzero(alive & (singular | out)):
            alive[i] = False
            status[i] = "failed"
            t = k * control_period
            reason[i] = f"left the path's tube at t = {t:.3f} s" if out[i] else f"controller singular at t = {t:.3f} s"
        u = np.where(alive, u, 0.0)
        rows_u[k] = np.where(alive, u, np.nan)
        plant.step(u, frozen=~alive)
    wall = time.perf_counter() - start
    return BatchResult(
        times=np.arange(steps + 1) * control_period,
        states=rows_x,
        inputs=rows_u,
        errors=rows_e,
        progress=rows_p,
        status=status,
        reason=reason,
        e_rms_m=np.sqrt(np.mean(rows_e**2, axis=0)),
        e_max_m=np.max(np.abs(rows_e), axis=0),
        saturated_steps=np.sum(np.abs(rows_u) >= vehicle.input_limit, axis=0),
        max_slip_mps=np.full(count, np.nan),  # not measured here
        control_steps=rows_e.size,
        wall_time=wall,
    )

"""Many copies of a vehicle in ONE MuJoCo model whose cost grows linearly with their number.

The vehicles' own MJCF models hold their constraints with velocity servos on sites
(forward and lateral speeds in the body frame). A site actuator's transmission is a
Jacobian over every degree of freedom of the model, so N vehicles in one model cost
O(N^2) per step. Here every joint of every copy gets a velocity servo of its own
(a joint transmission, O(1)), and the body-frame constraints reach the servos through
their targets: the joint velocities the symbolic twin gives, ``P (f(x) + g(x) u)``
(``P``: the vehicle's joint table), written before each physics step. A rate state (the
hovercraft's yaw rate) is a joint velocity itself; its servo holds ``x_i + h x_i'``, a
semi-implicit Euler step of its equation.

With the same servo bandwidth as the site model and ``implicitfast``, the copies follow
the twin to within the servos' lag, as the site model does; each copy keeps its
vehicle's bodies, inertias and joint limits (and, with ``drawing=True``, its geoms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from models.physics import PhysicsOptions, build_mjspec, skip_idle_stages
from models.spec import Vehicle
from models.state_map import StateMap


def _add_copy(parent: mujoco.MjSpec, source: mujoco.MjModel, prefix: str, drawing: bool, gains: np.ndarray) -> None:
    """Add the body tree of ``source`` under ``prefix``, with one velocity servo per joint."""
    bodies = {0: parent.worldbody}
    for b in range(1, source.nbody):
        body = bodies[int(source.body_parentid[b])].add_body(
            name=prefix + source.body(b).name,
            pos=source.body_pos[b],
            quat=source.body_quat[b],
            mass=source.body_mass[b],
            ipos=source.body_ipos[b],
            iquat=source.body_iquat[b],
            inertia=source.body_inertia[b],
            explicitinertial=True,
        )
        bodies[b] = body
        for j in range(source.body_jntadr[b], source.body_jntadr[b] + source.body_jntnum[b]):
            body.add_joint(
                name=prefix + source.joint(j).name,
                type=mujoco.mjtJoint(source.jnt_type[j]),
                axis=source.jnt_axis[j],
                pos=source.jnt_pos[j],
                range=source.jnt_range[j],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE
                if source.jnt_limited[j]
                else mujoco.mjtLimited.mjLIMITED_FALSE,
            )
        if drawing:
            for g in range(source.body_geomadr[b], source.body_geomadr[b] + source.body_geomnum[b]):
                body.add_geom(
                    name=prefix + source.geom(g).name,
                    type=mujoco.mjtGeom(source.geom_type[g]),
                    size=source.geom_size[g],
                    pos=source.geom_pos[g],
                    quat=source.geom_quat[g],
                    rgba=source.geom_rgba[g],
                    contype=0,
                    conaffinity=0,
                )
    for j in range(source.njnt):
        name = prefix + source.joint(j).name
        parent.add_actuator(
            name=f"{name}_servo",
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            target=name,
            gainprm=np.r_[gains[j], np.zeros(9)],
            biastype=mujoco.mjtBias.mjBIAS_AFFINE,
            biasprm=np.r_[0.0, 0.0, -gains[j], np.zeros(7)],
        )


def _empty_spec(options: PhysicsOptions) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = "fleet"
    spec.compiler.degree = False  # joint ranges are copied in radians
    spec.option.timestep = options.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, 0.0]
    # No contacts between vehicles; a diverging copy must not reset the others.
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_AUTORESET
    return spec


def fleet_spec(vehicle: Vehicle, count: int, *, options: PhysicsOptions, drawing: bool = False) -> mujoco.MjSpec:
    """The ``MjSpec`` of ``count`` copies named ``v<i>/<joint>`` (one copy: the vehicle's own names).

    Servo gains: ``kv = servo_rate * m_eff`` per joint, ``m_eff = 1 / (M^-1)_jj`` at ``qpos0``, so
    each servo's bandwidth is ``servo_rate`` (1/s), as in :mod:`models.physics`.
    """
    if not (isinstance(count, int) and count >= 1):
        raise ValueError(f"a fleet needs a whole number of vehicles >= 1, got {count!r}")
    source = build_mjspec(vehicle, options=options).compile()
    probe = _empty_spec(options)
    _add_copy(probe, source, "", False, np.ones(source.njnt))
    model = probe.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    inverse = np.zeros((model.nv, model.nv))
    mujoco.mj_solveM(model, data, inverse, np.eye(model.nv))
    dofs = [model.joint(source.joint(j).name).dofadr[0] for j in range(source.njnt)]
    gains = options.servo_rate / np.diag(inverse)[dofs]
    spec = _empty_spec(options)
    spec.memory = max(1 << 22, count * (16 << 10))  # MuJoCo's arena: its own guess fails past ~5,000 copies
    for i in range(count):
        _add_copy(spec, source, "" if count == 1 else f"v{i}/", drawing, gains)
    return spec


@dataclass(frozen=True)
class Fleet:
    """A compiled fleet model with every copy's addresses resolved by name.

    Attributes:
      vehicle: the parametrised vehicle. count: copies N. model: the ``MjModel``.
      state_map: the vehicle's joint table (of the first copy).
      qpos_adr, dof_adr, servo: (N, k) qpos and qvel addresses of each copy's k joints, and
        the ids of their servos (joint order of ``vehicle.spec.joint_positions``).
      rate_joints: (r,) indices among the k joints whose velocity is a state.
    """

    vehicle: Vehicle
    count: int
    model: mujoco.MjModel
    state_map: StateMap
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    servo: np.ndarray
    rate_joints: np.ndarray

    @classmethod
    def build(cls, vehicle: Vehicle, count: int, *, options: PhysicsOptions, drawing: bool = False) -> Fleet:
        """Compile ``count`` copies of ``vehicle`` (see :func:`fleet_spec`)."""
        model = skip_idle_stages(fleet_spec(vehicle, count, options=options, drawing=drawing).compile())
        joints = list(vehicle.spec.joint_positions)
        names = [[(j if count == 1 else f"v{i}/{j}") for j in joints] for i in range(count)]
        return cls(
            vehicle=vehicle,
            count=count,
            model=model,
            state_map=StateMap.build(vehicle.spec, model if count == 1 else _single(vehicle, options)),
            qpos_adr=np.array([[model.joint(n).qposadr[0] for n in row] for row in names]),
            dof_adr=np.array([[model.joint(n).dofadr[0] for n in row] for row in names]),
            servo=np.array([[model.actuator(f"{n}_servo").id for n in row] for row in names]),
            rate_joints=np.array([joints.index(j) for j in vehicle.spec.rate_states.values()], dtype=int),
        )

    def states(self, data: mujoco.MjData) -> np.ndarray:
        """The thesis states (N, n) of every copy."""
        sm = self.state_map
        x = np.empty((self.count, self.vehicle.n))
        x[:, sm.position_states] = data.qpos[self.qpos_adr] @ sm.state_of_joints.T
        x[:, sm.rate_states] = data.qvel[self.dof_adr[:, self.rate_joints]]
        return x

    def targets(self, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """The servos' joint-velocity targets (N, k) for states (N, n) moving at ``xdot`` (N, n)."""
        sm = self.state_map
        v = xdot @ sm.joint_of_state.T
        v[:, self.rate_joints] = x[:, sm.rate_states] + self.model.opt.timestep * xdot[:, sm.rate_states]
        return v

    def set_states(self, data: mujoco.MjData, x: np.ndarray, xdot: np.ndarray, which: np.ndarray) -> None:
        """Put copies ``which`` at states ``x`` (k, n) moving at ``xdot`` (k, n), servos on target, with
        no acceleration left from before (a copy that diverged restarts as a new one would)."""
        P = self.state_map.joint_of_state
        dofs, velocity = self.dof_adr[which], xdot @ P.T
        data.qpos[self.qpos_adr[which]] = x @ P.T
        data.qvel[dofs] = velocity
        data.ctrl[self.servo[which]] = velocity
        data.qacc[dofs] = 0.0
        data.qacc_warmstart[dofs] = 0.0


def shards(count: int, *, threads: int, model_size: int) -> list[np.ndarray]:
    """The vehicles ``0 .. count - 1`` split into fleet models of at most about ``model_size``
    vehicles, as many as a multiple of ``threads`` (each thread steps the same number), at least
    ``threads`` (but one vehicle each at most): a list of index arrays, in order.

    Why not one model a thread: MuJoCo's step costs more a vehicle in a model of thousands of
    vehicles than in one of a few hundred (its arrays outgrow the core's cache), while a model's
    own cost a step is shared by its vehicles.

    Raises:
      ValueError: a count, ``threads`` or ``model_size`` below 1.
    """
    for name, value in (("count", count), ("threads", threads), ("model_size", model_size)):
        if not (isinstance(value, int | np.integer) and value >= 1):
            raise ValueError(f"{name} must be a whole number >= 1, got {value!r}")
    models = threads * max(1, math.ceil(count / (threads * model_size)))
    return [part for part in np.array_split(np.arange(count), min(models, count)) if len(part)]


def _single(vehicle: Vehicle, options: PhysicsOptions) -> mujoco.MjModel:
    """The one-copy model, for the joint table (names without a prefix)."""
    return fleet_spec(vehicle, 1, options=options).compile()

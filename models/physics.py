"""Compiling a vehicle's MJCF file into a MuJoCo model with its parameters applied.

The MJCF files in this package are drawings with placeholder gains. Here the
parameters reach the model through ``mujoco.MjSpec`` (no XML editing): the
geometry is resized, the speed target and input limit are written, and every
velocity servo gets ``kv = servo_rate * m_eff``, where ``m_eff`` is the
effective mass (or inertia) the actuator sees, ``1 / (J M^-1 J^T)``. So
``servo_rate`` is each servo's bandwidth (1/s) whatever the vehicle's masses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources

import mujoco
import numpy as np

from models.spec import Vehicle
from models.state_map import StateMap


@dataclass(frozen=True)
class PhysicsOptions:
    """Settings of the MuJoCo side of a vehicle (not of the ideal model).

    Attributes:
      timestep: physics time step, s (semi-implicit Euler, ``implicitfast``).
      servo_rate: bandwidth of each constraint servo, 1/s. Larger means less
        slip; the ``implicitfast`` integrator keeps any value stable.
      actuation: ``"site"``: the vehicle's own MJCF model, body-frame servos on sites;
        ``"joint"``: the :mod:`models.fleet` model, one servo per joint with targets from
        the twin (linear cost with many vehicles in one model; what the fleet runs).
    """

    timestep: float = 5e-4
    servo_rate: float = 1e6
    actuation: str = "site"

    def __post_init__(self) -> None:
        if self.actuation not in ("site", "joint"):
            raise ValueError(f"physics option 'actuation' must be 'site' or 'joint', got {self.actuation!r}")
        for name in ("timestep", "servo_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"physics option {name!r} must be a positive finite number, got {value!r}")


def mjcf_text(vehicle_mjcf: str) -> str:
    """The raw MJCF file ``vehicle_mjcf`` shipped in this package."""
    return resources.files("models").joinpath(vehicle_mjcf).read_text(encoding="utf-8")


def build_mjspec(vehicle: Vehicle, *, options: PhysicsOptions = PhysicsOptions()) -> mujoco.MjSpec:
    """The vehicle's ``MjSpec`` with every parameter applied, ready to compile.

    Adds one ``actuatorvel`` sensor per constraint servo, named
    ``<actuator>_velocity``, so rollouts return the constraint velocities.
    """
    spec = vehicle.spec
    mjspec = mujoco.MjSpec.from_string(mjcf_text(spec.mjcf))
    spec.apply_geometry(mjspec, vehicle.params)
    mjspec.option.timestep = options.timestep
    limit = vehicle.input_limit
    actuator = mjspec.actuator(spec.input_actuator)
    actuator.ctrlrange = [-limit, limit]
    actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    for servo in spec.servos:
        mjspec.add_sensor(
            name=f"{servo.actuator}_velocity",
            type=mujoco.mjtSensor.mjSENS_ACTUATORVEL,
            objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
            objname=servo.actuator,
        )
    _set_servo_gains(vehicle, mjspec, options.servo_rate)
    return mjspec


#: Model fields behind MuJoCo's passive forces; all zero, the stage adds nothing. Every supported
#: MuJoCo has these (read as they are: a renamed field must fail here, not pass) ...
_PASSIVE_FIELDS = ("jnt_stiffness", "tendon_stiffness", "dof_damping", "tendon_damping", "body_gravcomp")
#: ... and these came later (a MuJoCo without one has no such force).
_LATER_PASSIVE_FIELDS = ("jnt_stiffnesspoly", "tendon_stiffnesspoly", "dof_dampingpoly", "tendon_dampingpoly",
                         "actuator_damping", "actuator_dampingpoly")  # fmt: skip


def skip_idle_stages(model: mujoco.MjModel) -> mujoco.MjModel:
    """Turn MuJoCo's passive stage off (its spring and damper flags) for ``model`` where it would add
    only zeros; returns ``model``.

    MuJoCo runs the stage whether or not anything is stiff or damped. Idle means: no stiffness,
    damping or gravity compensation anywhere, no flex, no plugin, no fluid (``density`` and
    ``viscosity`` 0) and no ``mjcb_passive`` callback when the model is built (one installed later
    is not called for it). The vehicles are idle: skipping the stage leaves every number the
    same, bit for bit (tested), and makes ``mj_step`` cheaper for them.
    """
    idle = (
        not any(np.any(getattr(model, name)) for name in _PASSIVE_FIELDS)
        and not any(np.any(getattr(model, name, ())) for name in _LATER_PASSIVE_FIELDS)
        and model.nflex == 0
        and model.nplugin == 0
        and model.opt.density == 0.0
        and model.opt.viscosity == 0.0
        and mujoco.get_mjcb_passive() is None
    )
    if idle:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER)
    return model


def _effective_masses(model: mujoco.MjModel) -> np.ndarray:
    """``1 / (J M^-1 J^T)`` per actuator at ``qpos0``, shape (nu,)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    solved = np.zeros_like(moment)
    mujoco.mj_solveM(model, data, solved, moment)
    return 1.0 / np.einsum("ij,ij->i", moment, solved)


def _set_servo_gains(vehicle: Vehicle, mjspec: mujoco.MjSpec, servo_rate: float) -> None:
    spec = vehicle.spec
    masses = _effective_masses(mjspec.compile())
    model_names = [a.name for a in mjspec.actuators]
    for servo in spec.servos:
        kv = servo_rate * masses[model_names.index(servo.actuator)]
        target = 0.0 if servo.target is None else vehicle.params[servo.target]
        actuator = mjspec.actuator(servo.actuator)
        actuator.gainprm = np.zeros(10)
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm = np.r_[kv * target, 0.0, -kv, np.zeros(7)]
    if spec.input_is_servo:
        kv = servo_rate * masses[model_names.index(spec.input_actuator)]
        actuator = mjspec.actuator(spec.input_actuator)
        actuator.gainprm = np.r_[kv, np.zeros(9)]
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm = np.r_[0.0, 0.0, -kv, np.zeros(7)]


@dataclass(frozen=True)
class VehiclePhysics:
    """A compiled vehicle model with its names resolved once.

    Attributes:
      vehicle: the parametrised vehicle.
      options: the physics options it was built with.
      model: the compiled ``mujoco.MjModel``.
      state_map: qpos/qvel <-> state.
      input_actuator: actuator id commanded with ``u``.
      servo_actuators: (k,) actuator ids of the constraint servos.
      servo_targets: (k,) their target velocities (m/s).
      servo_sensors: (k,) sensordata addresses of their velocities.
    """

    vehicle: Vehicle
    options: PhysicsOptions
    model: mujoco.MjModel
    state_map: StateMap
    input_actuator: int
    servo_actuators: np.ndarray
    servo_targets: np.ndarray
    servo_sensors: np.ndarray

    @classmethod
    def build(cls, vehicle: Vehicle, *, options: PhysicsOptions = PhysicsOptions()) -> VehiclePhysics:
        """Compile ``vehicle`` with ``options``."""
        model = skip_idle_stages(build_mjspec(vehicle, options=options).compile())
        servos = vehicle.spec.servos
        return cls(
            vehicle=vehicle,
            options=options,
            model=model,
            state_map=StateMap.build(vehicle.spec, model),
            input_actuator=model.actuator(vehicle.spec.input_actuator).id,
            servo_actuators=np.array([model.actuator(s.actuator).id for s in servos]),
            servo_targets=np.array([0.0 if s.target is None else vehicle.params[s.target] for s in servos]),
            servo_sensors=np.array([model.sensor(f"{s.actuator}_velocity").adr[0] for s in servos]),
        )

    @property
    def servo_names(self) -> tuple[str, ...]:
        return tuple(s.actuator for s in self.vehicle.spec.servos)

    def make_data(self, x0: np.ndarray, *, u0: float = 0.0) -> mujoco.MjData:
        """A new ``MjData`` at state ``x0`` (n,), moving as the ideal model does under ``u0``."""
        data = mujoco.MjData(self.model)
        self.set_state(data, x0, u0=u0)
        return data

    def set_state(self, data: mujoco.MjData, x: np.ndarray, *, u0: float = 0.0) -> None:
        """Put ``data`` at state ``x`` (n,) with the velocities the twin gives for ``u0``."""
        x = np.asarray(x, dtype=float)
        mujoco.mj_resetData(self.model, data)
        self.state_map.write(data, x, self.vehicle.xdot(x, u0))
        data.ctrl[self.input_actuator] = u0
        mujoco.mj_forward(self.model, data)

    def state(self, data: mujoco.MjData) -> np.ndarray:
        """The thesis state (n,) of ``data``."""
        return self.state_map.to_state(data.qpos, data.qvel)

    def constraint_error(self, data: mujoco.MjData, *, targets: np.ndarray | None = None) -> np.ndarray:
        """Servo velocity minus target, (k,), m/s: the slip of each no-slip servo.

        Args:
          targets: (k,) the targets the servos hold now, if not the nominal :attr:`servo_targets`
            (a run that changes the speed changes the drive servos' targets).
        """
        return data.actuator_velocity[self.servo_actuators] - (self.servo_targets if targets is None else targets)

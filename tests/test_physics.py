"""The compiled MuJoCo models: parameters reach them, names resolve, the state map is exact."""

import math

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from models import VEHICLES, PhysicsOptions, VehiclePhysics, build_mjspec, get_vehicle
from models.conformance import mujoco_rollout
from models.fleet import Fleet
from models.physics import skip_idle_stages

ALL = list(VEHICLES)


@pytest.mark.parametrize("name", ALL)
def test_model_compiles_with_every_element_named(name):
    physics = VehiclePhysics.build(get_vehicle(name))
    model = physics.model
    for kind, count in (
        ("joint", model.njnt),
        ("actuator", model.nu),
        ("site", model.nsite),
        ("body", model.nbody),
    ):
        for i in range(1, count) if kind == "body" else range(count):
            assert getattr(model, kind)(i).name, f"{name}: unnamed {kind} {i}"
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec = VEHICLES[name]
    assert model.actuator(spec.input_actuator).ctrlrange.tolist() == [-5.0, 5.0]


def test_car_parameters_reach_the_compiled_model():
    car = get_vehicle("car", v=20.0, l=2.5, u_max=1.5, max_steer=0.6)
    physics = VehiclePhysics.build(car, options=PhysicsOptions(timestep=1e-3, servo_rate=2e5))
    model = physics.model
    assert model.body("front_axle").pos[0] == pytest.approx(2.5)
    assert model.site("front_axle").pos.tolist() == [0.0, 0.0, 0.0]
    assert model.jnt_range[model.joint("steer").id].tolist() == pytest.approx([-0.6, 0.6])
    assert model.actuator("steer_rate").ctrlrange.tolist() == [-1.5, 1.5]
    assert model.opt.timestep == 1e-3
    drive = model.actuator("drive")
    kv = -drive.biasprm[2]
    assert drive.biasprm[0] == pytest.approx(20.0 * kv)  # force = kv (v - velocity)
    assert kv > 0
    # The gain is servo_rate times the effective mass seen by the actuator.
    ratio = kv / -VehiclePhysics.build(car).model.actuator("drive").biasprm[2]
    assert ratio == pytest.approx(2e5 / 1e6)
    assert physics.servo_targets.tolist() == [20.0, 0.0, 0.0]


def test_trailer_length_and_hovercraft_inertia_reach_the_model():
    trailer = VehiclePhysics.build(get_vehicle("trailer", L=4.0)).model
    assert trailer.site("trailer_axle").pos[0] == pytest.approx(-4.0)
    hover = VehiclePhysics.build(get_vehicle("hovercraft", m11=3.0, m33=2.5, d33=0.4)).model
    hull = hover.body("hull").id
    assert hover.body_mass[hull] == pytest.approx(3.0)
    assert hover.body_inertia[hull][2] == pytest.approx(2.5)
    assert hover.dof_damping[hover.joint("root_yaw").dofadr[0]] == pytest.approx(0.4)
    # The yaw torque is applied as is: unit gain, no bias.
    assert hover.actuator("yaw_torque").gainprm[0] == 1.0
    assert not hover.actuator("yaw_torque").biasprm.any()


def test_exported_mjcf_recompiles_to_the_same_model():
    car = get_vehicle("car", l=4.0)
    xml = build_mjspec(car).to_xml()
    again = mujoco.MjModel.from_xml_string(xml)
    first = VehiclePhysics.build(car).model
    assert np.array_equal(again.body_pos, first.body_pos)
    assert np.allclose(again.actuator_biasprm, first.actuator_biasprm)


@pytest.mark.parametrize("name", ALL)
def test_state_map_round_trip(name):
    vehicle = get_vehicle(name)
    physics = VehiclePhysics.build(vehicle)
    rng = np.random.default_rng(1)
    x = rng.uniform(-2, 2, vehicle.n)
    x[2] += 4 * math.pi  # unwrapped headings survive
    data = physics.make_data(x, u0=0.3)
    assert np.allclose(physics.state(data), x, atol=1e-12)
    # The velocities written are the twin's x' = f + g u (mapped to joints).
    P = physics.state_map.joint_of_state
    assert np.allclose(data.qvel[physics.state_map.dof_adr], P @ vehicle.xdot(x, 0.3))
    # Output site is the twin's output y = h(x).
    site = physics.model.site(vehicle.spec.output_site).id
    assert np.allclose(data.site_xpos[site][:2], vehicle.output(x), atol=1e-12)


def test_trailer_state_uses_hitch_angle():
    physics = VehiclePhysics.build(get_vehicle("trailer"))
    data = physics.make_data(np.array([1.0, 2.0, 0.5, 0.2]))
    assert data.qpos[physics.model.joint("hitch").qposadr[0]] == pytest.approx(0.2 - 0.5)


@pytest.mark.parametrize("name", ALL)
def test_rollout_equals_plain_step_loop_exactly(name):
    """The fast path (mujoco.rollout) and a plain mj_step loop give identical states."""
    vehicle = get_vehicle(name)
    physics = VehiclePhysics.build(vehicle)
    x0 = np.zeros(vehicle.n)
    u = 0.2 * np.sin(np.linspace(0, 6, 500))
    fast, fast_errors = mujoco_rollout(physics, x0, u)
    data = physics.make_data(x0, u0=float(u[0]))
    slow = []
    for value in u:
        data.ctrl[physics.input_actuator] = value
        mujoco.mj_step(physics.model, data)
        slow.append(physics.state(data))
    assert np.array_equal(fast, np.array(slow))
    assert fast_errors.shape == (500, len(vehicle.spec.servos))


def test_rollout_threads_do_not_change_results():
    vehicle = get_vehicle("car")
    physics = VehiclePhysics.build(vehicle)
    data = [mujoco.MjData(physics.model) for _ in range(2)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    initial = np.empty((3, mujoco.mj_stateSize(physics.model, spec)))
    for i, steer in enumerate((0.0, 0.1, -0.2)):
        d = physics.make_data(np.array([0.0, 0.0, 0.0, steer]))
        mujoco.mj_getState(physics.model, d, initial[i], spec)
    control = np.zeros((3, 200, physics.model.nu))
    one, _ = rollout.rollout(physics.model, data[:1], initial, control)
    two, _ = rollout.rollout(physics.model, data, initial, control)
    assert np.array_equal(one, two)


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("actuation", ["site", "joint"])
def test_skipping_idle_passive_stages_changes_no_number(name, actuation):
    """The models skip the spring and damper stages (nothing is stiff or damped), and step bit for
    bit as with them, on any inputs."""
    vehicle = get_vehicle(name)
    if actuation == "site":
        model = VehiclePhysics.build(vehicle).model
    else:
        model = Fleet.build(vehicle, 3, options=PhysicsOptions(actuation="joint")).model
    skipped = mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER
    assert model.opt.disableflags & skipped == skipped
    finals = []
    for flags in (model.opt.disableflags, model.opt.disableflags & ~skipped):
        model.opt.disableflags = flags
        data = mujoco.MjData(model)
        data.qvel[:] = np.random.default_rng(0).normal(size=model.nv)
        for k in range(1000):
            data.ctrl[:] = np.sin(0.01 * k + np.arange(model.nu))
            mujoco.mj_step(model, data)
        finals.append(np.r_[data.qpos, data.qvel, data.qacc, data.actuator_force, data.sensordata])
    assert np.array_equal(finals[0], finals[1])


@pytest.mark.parametrize(
    ("body", "option"),
    [
        ('<body><joint damping="1"/><geom size="1"/></body>', ""),
        ('<body><joint stiffness="2"/><geom size="1"/></body>', ""),
        ('<body gravcomp="1"><freejoint/><geom size="1"/></body>', ""),
        ('<body><freejoint/><geom size="1"/></body>', '<option density="1.2" viscosity="1e-5"/>'),
    ],
)
def test_a_model_with_passive_forces_keeps_its_passive_stage(body, option):
    """Damping, stiffness, gravity compensation, fluid: each keeps the stage on."""
    xml = f"<mujoco>{option}<worldbody>{body}</worldbody></mujoco>"
    model = skip_idle_stages(mujoco.MjModel.from_xml_string(xml))
    assert not model.opt.disableflags & (mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER)


def test_a_passive_callback_keeps_the_stage():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><freejoint/><geom size="1"/></body></worldbody></mujoco>'
    )
    mujoco.set_mjcb_passive(lambda m, d: None)
    try:
        kept = skip_idle_stages(model).opt.disableflags
    finally:
        mujoco.set_mjcb_passive(None)
    assert not kept & mujoco.mjtDisableBit.mjDSBL_DAMPER
    assert skip_idle_stages(model).opt.disableflags & mujoco.mjtDisableBit.mjDSBL_DAMPER  # idle once it is gone


def test_invalid_physics_options():
    with pytest.raises(ValueError, match="timestep"):
        PhysicsOptions(timestep=0.0)
    with pytest.raises(ValueError, match="servo_rate"):
        PhysicsOptions(servo_rate=-1.0)

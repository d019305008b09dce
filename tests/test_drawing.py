"""The MJCF drawings are to scale and every part of each vehicle is visible from above."""

import mujoco
import numpy as np
import pytest

from models import VEHICLES, VehiclePhysics, get_vehicle


def geom_xy(physics: VehiclePhysics, data: mujoco.MjData, name: str) -> np.ndarray:
    return data.geom_xpos[physics.model.geom(name).id][:2]


@pytest.mark.parametrize("l", [2.7, 15.0, 40.0])
def test_car_wheels_are_a_wheelbase_apart(l):
    physics = VehiclePhysics.build(get_vehicle("car", l=l))
    data = physics.make_data(np.array([3.0, -2.0, 0.7, 0.0]))
    rear = geom_xy(physics, data, "rear_left_wheel")
    front = geom_xy(physics, data, "front_left_wheel")
    assert np.linalg.norm(front - rear) == pytest.approx(l)


@pytest.mark.parametrize("L", [1.0, 10.0, 25.0])
def test_trailer_wheels_sit_at_the_output_point(L):
    vehicle = get_vehicle("trailer", L=L)
    physics = VehiclePhysics.build(vehicle)
    x = np.array([5.0, 1.0, 0.4, -0.3])
    data = physics.make_data(x)
    left = geom_xy(physics, data, "trailer_left_wheel")
    right = geom_xy(physics, data, "trailer_right_wheel")
    assert (left + right) / 2 == pytest.approx(vehicle.output(x))


@pytest.mark.parametrize("name", list(VEHICLES))
def test_every_vehicle_geom_is_visible_from_above(name, offscreen_gl):
    vehicle = get_vehicle(name)
    physics = VehiclePhysics.build(vehicle)
    model = physics.model
    data = physics.make_data(np.zeros(vehicle.n))
    size = float(np.max(model.stat.extent))
    camera = mujoco.MjvCamera()
    camera.lookat[:] = model.stat.center
    camera.distance = 1.6 * size
    camera.elevation = -89.0
    with mujoco.Renderer(model, 240, 240) as renderer:
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, camera)
        seen = set(np.unique(renderer.render()[..., 0]).tolist())
    ground = model.geom("ground").id
    vehicle_geoms = {i for i in range(model.ngeom) if i != ground}
    missing = [model.geom(i).name for i in vehicle_geoms - seen]
    assert not missing, f"{name}: not visible from above: {missing}"


def test_import_tflsim_picks_a_headless_backend_that_renders(offscreen_gl):
    """Without a display or MUJOCO_GL, ``import tflsim`` points MuJoCo at EGL or OSMesa (the rule:
    tests/test_startup.py), and that backend renders a frame (the conftest makes the same choice)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    env.pop("WAYLAND_DISPLAY", None)
    code = (
        "import os, tflsim, mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); "
        "frame = mujoco.Renderer(m, 8, 8).render(); print(os.environ['MUJOCO_GL'], frame.shape)"
    )
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    chosen, *shape = done.stdout.split()
    assert chosen in ("egl", "osmesa") and shape == ["(8,", "8,", "3)"]

"""The env's render modes: ``"rgb_array"`` frames from MuJoCo's offscreen renderer (:class:`TopView`,
a top view following the vehicle with the path drawn in) and ``"rerun"`` episode recordings
(:func:`record_episode`)."""

from __future__ import annotations

import os
import weakref

import mujoco
import numpy as np

from models import Vehicle, VehiclePhysics
from paths import Path
from tflsim.sim.result import Result


class TopView:
    """MuJoCo's offscreen renderer looking straight down on ``vehicle``, ``size`` (height, width) pixels.

    Raises:
      RuntimeError: MuJoCo cannot render here (no OpenGL context; the message names the fix).
    """

    def __init__(self, vehicle: Vehicle, path: Path, size: tuple[int, int]) -> None:
        self.vehicle = vehicle
        self._render_physics = VehiclePhysics.build(vehicle)
        height, width = size
        model = self._render_physics.model
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        try:
            self._renderer = mujoco.Renderer(model, height, width)
            # Closed at interpreter exit too (weakref finalizers run before module teardown),
            # so an env left open does not print the renderer's teardown traceback.
            self._finalizer = weakref.finalize(self, self._renderer.close)
        except Exception as error:  # no OpenGL context: name the fix
            raise RuntimeError(
                f"MuJoCo cannot render here ({error}); without a display set MUJOCO_GL=osmesa (Debian: "
                "apt install libosmesa6) or MUJOCO_GL=egl before importing mujoco, or import tflsim first"
            ) from None
        self._render_data = mujoco.MjData(model)
        self._polyline = path.polyline()
        self._camera = mujoco.MjvCamera()
        self._camera.elevation, self._camera.azimuth = -90.0, 90.0
        self._camera.distance = 6.0 * float(model.stat.extent)

    def frame(self, x: np.ndarray) -> np.ndarray:
        """The vehicle at state ``x`` seen from above, centred on its output point: (height, width, 3)."""
        physics, data = self._render_physics, self._render_data
        physics.state_map.write(data, x, np.zeros(self.vehicle.n))
        mujoco.mj_forward(physics.model, data)
        y = self.vehicle.output(x)
        self._camera.lookat[:] = [y[0], y[1], 0.0]
        self._renderer.update_scene(data, camera=self._camera)
        self._draw_path(y, radius=self._camera.distance)
        return self._renderer.render()

    def _draw_path(self, centre: np.ndarray, *, radius: float) -> None:
        scene = self._renderer.scene
        near = np.flatnonzero(np.hypot(*(self._polyline - centre).T) < radius)
        width = 0.004 * self._camera.distance
        for i in near:
            if i + 1 >= len(self._polyline) or scene.ngeom >= scene.maxgeom:
                continue
            geom = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                geom,
                mujoco.mjtGeom.mjGEOM_CAPSULE,
                np.zeros(3),
                np.zeros(3),
                np.eye(3).ravel(),
                np.array([0.1, 0.3, 0.9, 1.0], dtype=np.float32),
            )
            a, b = self._polyline[i], self._polyline[i + 1]
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, np.r_[a, 0.01], np.r_[b, 0.01])
            scene.ngeom += 1

    def close(self) -> None:
        self._finalizer()


def record_episode(
    result: Result, path: Path, out: str | os.PathLike[str], *, vehicle: Vehicle, episode: int, backend: str
) -> None:
    """Write episode ``episode`` (its ``result``, of ``vehicle`` on ``path``) to the ``.rrd`` ``out``."""
    from tflsim.recording.writer import write_recording  # imports rerun: only when recording

    properties = {
        "vehicle": vehicle.name,
        "path": path.name,
        "controller": "gymnasium agent",
        "episode": episode,
        "backend": backend,
    }
    write_recording(result, path, out, vehicle=vehicle, properties=properties)

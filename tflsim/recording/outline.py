"""Top-view outlines of a vehicle's MuJoCo geoms along a run, for recordings and plots.

Each geom of the vehicle (not the world's ground) is sampled in its own frame by
type (box corners, circles of cylinders, capsules and ellipsoids), put in the
world by ``mj_kinematics`` from the recorded states, and reduced to its convex
hull in the ground plane. Planar vehicles turn only about the vertical, so the
hull's vertex indices found at the first state hold for every state.
"""

from __future__ import annotations

import mujoco
import numpy as np

from models import VehiclePhysics

_CIRCLE = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)


def _local_points(geom_type: int, size: np.ndarray) -> np.ndarray:
    """Points (m, 3) on the geom's surface, in its frame, whose hull is its silhouette."""
    ring = np.c_[np.cos(_CIRCLE), np.sin(_CIRCLE), np.zeros_like(_CIRCLE)]
    if geom_type == mujoco.mjtGeom.mjGEOM_BOX:
        return np.array([[a, b, c] for a in (-1, 1) for b in (-1, 1) for c in (-1, 1)]) * size
    if geom_type in (mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE):
        radius, half = size[0], size[1]
        ends = [half, -half] if geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER else [half + radius, -half - radius]
        caps = np.vstack([ring * radius + [0.0, 0.0, z] for z in (half, -half)])
        return np.vstack([caps, [[0.0, 0.0, z] for z in ends]])
    if geom_type in (mujoco.mjtGeom.mjGEOM_ELLIPSOID, mujoco.mjtGeom.mjGEOM_SPHERE):
        radii = size if geom_type == mujoco.mjtGeom.mjGEOM_ELLIPSOID else np.full(3, size[0])
        rings = [np.roll(ring, k, axis=1) * radii for k in range(3)]  # one great ellipse per principal plane
        return np.vstack(rings)
    raise ValueError(f"geom type {geom_type} has no outline; use a box, cylinder, capsule, sphere or ellipsoid")


def _hull_indices(points: np.ndarray) -> np.ndarray:
    """Indices of the convex hull of ``points`` (m, 2), counter-clockwise (monotone chain)."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    tolerance = 1e-7 * float(np.ptp(points, axis=0).max()) ** 2  # drops nearly collinear vertices
    hull: list[int] = []
    for sweep in (order, order[::-1]):
        start = len(hull)
        for i in sweep:
            while len(hull) - start >= 2:
                a, b = points[hull[-2]], points[hull[-1]]
                if (b[0] - a[0]) * (points[i][1] - a[1]) - (b[1] - a[1]) * (points[i][0] - a[0]) > tolerance:
                    break
                hull.pop()
            hull.append(int(i))
        hull.pop()
    return np.array(hull)


def vehicle_outlines(physics: VehiclePhysics, states: np.ndarray) -> list[np.ndarray]:
    """Closed top-view outlines of every vehicle geom at each state.

    Args:
      physics: the compiled vehicle.
      states: (k, n) thesis states.

    Returns:
      One array per geom, shape (k, m_g + 1, 2), m: the outline's vertices with the
      first repeated at the end (a closed strip) at each of the k states.
    """
    states = np.asarray(states, dtype=float)
    if states.ndim != 2:
        raise ValueError(f"states must be (k, n): one row per state, got shape {states.shape}")
    model, state_map = physics.model, physics.state_map
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
    data = mujoco.MjData(model)
    # Joint positions of every state in one product; the loop then only places and moves (cheaper
    # than StateMap.write, which also sets velocities kinematics ignores).
    joints = states @ state_map.joint_of_state.T
    positions = np.empty((len(joints), model.ngeom, 3))
    frames = np.empty((len(joints), model.ngeom, 9))
    for k, q in enumerate(joints):
        data.qpos[state_map.qpos_adr] = q
        mujoco.mj_kinematics(model, data)
        positions[k] = data.geom_xpos
        frames[k] = data.geom_xmat
    outlines = []
    for g in geoms:
        points = _local_points(int(model.geom_type[g]), model.geom_size[g])
        rotations = frames[:, g].reshape(-1, 3, 3)[:, :2, :]
        hull = _hull_indices(positions[0, g, :2] + points @ rotations[0].T)
        corners = points[np.r_[hull, hull[:1]]]
        outlines.append(positions[:, g, None, :2] + np.einsum("kab,mb->kma", rotations, corners))
    return outlines

"""Vehicle outlines against a plain reference: each state placed with ``VehiclePhysics.set_state``
and ``mj_forward``, every sampled point of every geom put in the world by hand."""

import mujoco
import numpy as np
import pytest

from models import VehiclePhysics, get_vehicle
from tflsim.recording.outline import _local_points, vehicle_outlines


def _world_points(physics: VehiclePhysics, x: np.ndarray) -> list[np.ndarray]:
    data = mujoco.MjData(physics.model)
    physics.set_state(data, x)
    model = physics.model
    return [
        data.geom_xpos[g, :2]
        + _local_points(int(model.geom_type[g]), model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3)[:2].T
        for g in range(model.ngeom)
        if model.geom_bodyid[g] != 0
    ]


@pytest.mark.parametrize("name", ["unicycle", "car", "hovercraft", "trailer"])
def test_outlines_are_the_closed_convex_hull_of_each_geom_at_every_state(name):
    physics = VehiclePhysics.build(get_vehicle(name))
    states = np.random.default_rng(3).normal(size=(7, physics.state_map.joint_of_state.shape[1])) * 4.0
    outlines = vehicle_outlines(physics, states)
    for k, x in enumerate(states):
        references = _world_points(physics, x)
        assert len(outlines) == len(references)
        for outline, points in zip(outlines, references):
            polygon = outline[k]
            assert np.array_equal(polygon[0], polygon[-1])  # closed
            # Every vertex is one of the geom's points ...
            assert all(np.min(np.linalg.norm(points - v, axis=1)) < 1e-9 for v in polygon)
            # ... and every point lies inside or on the counter-clockwise polygon (to 1 um: the hull
            # drops vertices that are collinear to within that).
            edges = np.diff(polygon, axis=0)
            lengths = np.linalg.norm(edges, axis=1)
            for p in points:
                cross = edges[:, 0] * (p[1] - polygon[:-1, 1]) - edges[:, 1] * (p[0] - polygon[:-1, 0])
                assert np.all(cross / lengths >= -1e-6)


def test_one_state_not_in_a_table_is_refused():
    physics = VehiclePhysics.build(get_vehicle("car"))
    with pytest.raises(ValueError, match=r"states must be \(k, n\)"):
        vehicle_outlines(physics, np.zeros(4))

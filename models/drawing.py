"""Resizing an MJCF drawing to a vehicle's dimensions through ``mujoco.MjSpec``."""

from __future__ import annotations


def scale_drawing(mjspec, factor: float) -> None:
    """Scale every body offset, geom and site of the vehicle by ``factor``, in place.

    Lengths scale, masses do not: the servo gains are set from the effective
    masses afterwards, so the dynamics stay those of the kinematic model.
    World geoms (the ground) are left alone.

    Args:
      mjspec: an ``mujoco.MjSpec`` of one vehicle model.
      factor: new length / drawn length, > 0.
    """
    import numpy as np

    if factor == 1.0:
        return
    for body in mjspec.bodies:
        if body.name == "world":
            continue
        body.pos = np.asarray(body.pos) * factor
        for geom in body.geoms:
            geom.pos = np.asarray(geom.pos) * factor
            geom.size = np.asarray(geom.size) * factor
            geom.fromto = np.asarray(geom.fromto) * factor
        for site in body.sites:
            site.pos = np.asarray(site.pos) * factor
            site.size = np.asarray(site.size) * factor

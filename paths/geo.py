"""Longitude/latitude to a local metric frame (east, north), for GeoJSON paths."""

from __future__ import annotations

import numpy as np

_A = 6378137.0  # WGS84 semi-major axis, m
_E2 = 6.69437999014e-3  # WGS84 first eccentricity squared


def _ecef(lon_deg: np.ndarray, lat_deg: np.ndarray) -> np.ndarray:
    lon, lat = np.radians(lon_deg), np.radians(lat_deg)
    n = _A / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)
    return np.stack([n * np.cos(lat) * np.cos(lon), n * np.cos(lat) * np.sin(lon), n * (1 - _E2) * np.sin(lat)], -1)


def lonlat_to_local(lon_deg: np.ndarray, lat_deg: np.ndarray, *, origin: tuple[float, float]) -> np.ndarray:
    """East-north coordinates (k, 2), m, of WGS84 points in the tangent plane at ``origin``.

    Args:
      lon_deg, lat_deg: (k,) degrees.
      origin: (lon, lat) of the frame's origin, degrees.

    Within tens of kilometres of the origin this agrees with an azimuthal
    equidistant projection to well under a metre.
    """
    lon0, lat0 = np.radians(origin[0]), np.radians(origin[1])
    d = _ecef(np.asarray(lon_deg, float), np.asarray(lat_deg, float)) - _ecef(np.array(origin[0]), np.array(origin[1]))
    east = -np.sin(lon0) * d[..., 0] + np.cos(lon0) * d[..., 1]
    north = (
        -np.sin(lat0) * np.cos(lon0) * d[..., 0] - np.sin(lat0) * np.sin(lon0) * d[..., 1] + np.cos(lat0) * d[..., 2]
    )
    return np.stack([east, north], axis=-1)

"""Longitude/latitude to a local metric frame (east, north), for GeoJSON paths."""

from __future__ import annotations

import numpy as np

from paths.validation import PathError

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


def check_lonlat(lonlat: np.ndarray, *, source: str) -> None:
    """Raise :class:`PathError` unless every row of ``lonlat`` (k, 2) is a finite longitude and
    latitude in degrees (|lon| <= 180, |lat| <= 90); the message names ``source`` (a file), the
    first offending position by index and value, and its likely cause.

    Checked before anything else is done with the points: projected metres read as degrees make a
    path tens of thousands of kilometres long that fails late and far from the cause.
    """
    lon, lat = lonlat[:, 0], lonlat[:, 1]
    bad = np.flatnonzero(~(np.isfinite(lon) & np.isfinite(lat) & (np.abs(lon) <= 180.0) & (np.abs(lat) <= 90.0)))
    if not len(bad):
        return
    i = int(bad[0])
    position = [float(v) for v in lonlat[i]]
    if not np.isfinite(lonlat[i]).all():
        raise PathError(f"{source}: position {i} {position} is not finite; remove or fix it")
    finite = lonlat[np.isfinite(lonlat).all(axis=1)]
    if (np.abs(finite[:, 0]) <= 90.0).all() and (np.abs(finite[:, 1]) <= 180.0).all():
        cause = "the axes look swapped: a GeoJSON position is [longitude, latitude], longitude first"
    elif np.abs(finite).max() > 360.0:
        cause = (
            "these look like projected coordinates in metres (e.g. UTM), not degrees: "
            "give them as a CSV file of x, y in metres instead"
        )
    else:
        cause = (
            "a GeoJSON position is [longitude, latitude] in degrees: are the axes swapped, or are these "
            "projected metres (then give a CSV file of x, y in metres instead)?"
        )
    raise PathError(
        f"{source}: position {i} {position} is not a longitude, latitude in degrees "
        f"(|longitude| <= 180, |latitude| <= 90); {cause}"
    )

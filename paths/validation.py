"""Checks on waypoints and paths, with errors that say what is wrong, where, and what to do.

These are the thesis's Assumption 1 made concrete (a regular, injective curve)
plus what a vehicle can follow.
"""

from __future__ import annotations

import math

import numpy as np

#: Most search samples (:attr:`paths.path.Path.samples`) a checked path may need: a hundred times
#: those of the longest named path. Beyond it the samples and the self-intersection check take
#: long and much memory; such a path is far longer than its sharpest bend is wide (often wrong units).
MAX_SAMPLES = 500_000


class PathError(ValueError):
    """The path or its waypoints cannot be used; the message says where and why."""


def validate_waypoints(points: np.ndarray, *, closed: bool, name: str, min_points: int = 4) -> np.ndarray:
    """Return ``points`` as a float (k, 2) array, or raise :class:`PathError`.

    Rejects: fewer than ``min_points`` points, NaN or infinite values, coordinates
    beyond 1e8 m (not a local metric frame), repeated
    consecutive points (zero-length segments, including last = first on a
    closed path), and cusps (the polyline turning back by more than 150 deg).
    """
    try:
        points = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as error:
        raise PathError(f"path {name!r}: waypoints must be numbers: {error}") from None
    if points.ndim != 2 or points.shape[1] != 2:
        raise PathError(f"path {name!r}: waypoints must be an array of shape (k, 2), got {points.shape}")
    if len(points) < min_points:
        raise PathError(f"path {name!r}: {len(points)} waypoints; at least {min_points} are needed")
    bad = np.flatnonzero(~np.isfinite(points).all(axis=1))
    if len(bad):
        raise PathError(f"path {name!r}: waypoint {bad[0]} is not finite ({points[bad[0]].tolist()}); remove or fix it")
    far = np.flatnonzero(np.abs(points).max(axis=1) > 1e8)
    if len(far):
        raise PathError(
            f"path {name!r}: waypoint {far[0]} ({points[far[0]].tolist()}) is over 100,000 km from the origin; "
            "give coordinates in metres in a local frame"
        )
    loop = np.vstack([points, points[:1]]) if closed else points
    steps = np.diff(loop, axis=0)
    lengths = np.hypot(*steps.T)
    scale = float(np.median(lengths)) if len(lengths) else 1.0
    tiny = np.flatnonzero(lengths <= 1e-9 * max(scale, 1e-300))
    if len(tiny):
        i = int(tiny[0])
        j = (i + 1) % len(points)
        hint = " (a closed path lists its first point once; drop the repeated last point)" if closed and j == 0 else ""
        raise PathError(f"path {name!r}: waypoints {i} and {j} coincide: a zero-length segment{hint}")
    turn_index = _cusps(steps, closed=closed)
    if len(turn_index):
        i = int(turn_index[0])
        raise PathError(
            f"path {name!r}: cusp at waypoint {i} ({points[i].tolist()}): the path turns back by more than "
            "150 deg; a vehicle cannot follow a reversal without stopping (split the path there)"
        )
    return points


def _cusps(steps: np.ndarray, *, closed: bool) -> np.ndarray:
    a, b = (steps, np.roll(steps, -1, axis=0)) if closed else (steps[:-1], steps[1:])
    cosine = np.einsum("ij,ij->i", a, b) / (np.hypot(*a.T) * np.hypot(*b.T))
    index = np.flatnonzero(cosine < math.cos(math.radians(150)))
    return (index + 1) % len(steps) if closed else index + 1


def find_self_intersection(path) -> tuple[float, float] | None:
    """Arc lengths (s1, s2) of a point where the path crosses itself, or ``None``.

    Tests the segments of the path's search polyline (spacing at most a tenth of
    the smallest radius of curvature) that are near each other but not neighbours.
    """
    from scipy.spatial import cKDTree

    samples = path.samples
    s, xy, gap = samples.s, samples.xy, samples.max_spacing
    if path.closed:
        seg_a, seg_b = xy, np.roll(xy, -1, axis=0)
        s_b = np.append(s[1:], path.length)
    else:
        seg_a, seg_b, s_b = xy[:-1], xy[1:], s[1:]
    mids = 0.5 * (seg_a + seg_b)
    pairs = cKDTree(mids).query_pairs(2.0 * gap, output_type="ndarray")
    n = len(seg_a)
    apart = np.abs(pairs[:, 0] - pairs[:, 1])
    if path.closed:
        apart = np.minimum(apart, n - apart)
    for i, j in pairs[apart > 1]:  # neighbours share an end: not a crossing
        hit = _segment_intersection(seg_a[i], seg_b[i], seg_a[j], seg_b[j])
        if hit is not None:
            ti, tj = hit
            return (float(s[i] + ti * (s_b[i] - s[i])), float(s[j] + tj * (s_b[j] - s[j])))
    return None


def _segment_intersection(p1, p2, q1, q2) -> tuple[float, float] | None:
    r, s = p2 - p1, q2 - q1
    denom = r[0] * s[1] - r[1] * s[0]
    if denom == 0.0:
        return None
    d = q1 - p1
    t = (d[0] * s[1] - d[1] * s[0]) / denom
    u = (d[0] * r[1] - d[1] * r[0]) / denom
    return (t, u) if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0 else None


def check_path(path) -> None:
    """Raise :class:`PathError` if ``path`` crosses itself (thesis Assumption 1: injective), or
    would need more than :data:`MAX_SAMPLES` search samples (checked first, from its length and
    curvature alone, so the check takes bounded time)."""
    count = path.sample_count()
    if count > MAX_SAMPLES:
        raise PathError(
            f"path {path.name!r} is {path.length:,.0f} m long and bends with a radius down to "
            f"{1 / max(path.max_curvature, 1e-300):.3g} m: it would need {count:,} search samples (at most "
            f"{MAX_SAMPLES:,}); check its units (a CSV is x, y in metres, a GeoJSON [longitude, latitude] in "
            "degrees), or smooth it (option smoothing=)"
        )
    crossing = find_self_intersection(path)
    if crossing is not None:
        raise PathError(
            f"path {path.name!r} crosses itself at s = {crossing[0]:.2f} m and s = {crossing[1]:.2f} m; "
            "a path must not self-intersect (split it, or move the waypoints apart)"
        )


def check_followable(path, *, max_curvature: float, vehicle: str = "the vehicle") -> None:
    """Raise :class:`PathError` where the path bends more sharply than ``max_curvature`` (1/m).

    For the car, ``max_curvature = tan(max_steer) / l``.
    """
    s = np.linspace(0.0, path.length, max(200, int(path.length * path.max_curvature * 40) + 1))
    kappa = np.abs(path.curvature(s))
    worst = int(np.argmax(kappa))
    if kappa[worst] > max_curvature:
        raise PathError(
            f"path {path.name!r} has curvature {kappa[worst]:.4g} 1/m (radius {1 / kappa[worst]:.3g} m) at "
            f"s = {s[worst]:.1f} m, more than {vehicle} can follow ({max_curvature:.4g} 1/m, radius "
            f"{1 / max_curvature:.3g} m); smooth the path or change the vehicle's parameters"
        )


def check_offset(path, offset: float) -> None:
    """Raise :class:`PathError` if a lateral offset (m) leaves the tube where the path's
    signed distance is smooth and unique."""
    if abs(offset) >= path.tube_radius:
        raise PathError(
            f"initial offset {offset:g} m is outside the tube of path {path.name!r} (radius "
            f"{path.tube_radius:.3g} m), where the cross-track error is not well defined; use |offset| < "
            f"{path.tube_radius:.3g} m"
        )

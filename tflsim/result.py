"""The outcome of a run: its series, one row per control update, and how it ended."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from paths import Path


@dataclass
class Result:
    """A run's series (one row per control update, the first at t = 0) and outcome.

    Row k holds the state at ``times[k]`` and the input applied from then on.

    Attributes:
      times: (k,) s. states: (k, n). inputs: (k,) u (the vehicle's input unit).
      errors: (k,) signed cross-track error of the output point, m (left of the path positive).
      progress: (k,) arc length travelled, m (unwrapped over laps).
      saturated, singular: (k,) bool, the controller's flags.
      max_slip: (k,) largest constraint-servo velocity error, m/s (mujoco; zeros for ode).
      output_points: (k, 2) the output point y = h(x), m. path_s: (k,) its closest point's arc length, m.
      speeds: (k,) speed of the output point, m/s (finite difference over the control period).
      heading_errors: (k,) direction of the output point's motion minus the path's tangent, rad.
      xi: (k, r) transverse coordinates (alpha, L_f alpha, ...) of TFL laws, (k, 0) for others.
      target_progress: the progress that completes the run, m.
      path_length: m. path_closed: whether the path is a loop.
      started_on_path: the run started on Gamma* (its largest error is the invariance error).
      status: ``"ok"`` or ``"failed"``; reason: why the run ended. wall_time: s.
    """

    times: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    errors: np.ndarray
    progress: np.ndarray
    saturated: np.ndarray
    singular: np.ndarray
    max_slip: np.ndarray
    output_points: np.ndarray
    path_s: np.ndarray
    speeds: np.ndarray
    heading_errors: np.ndarray
    xi: np.ndarray
    target_progress: float
    path_length: float
    path_closed: bool
    started_on_path: bool
    status: str
    reason: str
    wall_time: float


def motion_series(times: np.ndarray, points: np.ndarray, tangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Speed (k,) m/s and heading error (k,) rad of a point's motion from its samples.

    Args:
      times: (k,) s. points: (k, 2) m. tangents: (k, 2) unit path tangents at the points' projections.

    Each sample uses the motion from the previous one (the first, the motion to the second).
    """
    if len(times) < 2:
        return np.zeros(len(times)), np.zeros(len(times))
    motion = np.diff(points, axis=0)
    motion = np.vstack([motion[:1], motion])
    dt = np.diff(times)
    dt = np.r_[dt[:1], dt]
    speeds = np.hypot(motion[:, 0], motion[:, 1]) / dt
    cross = motion[:, 0] * tangents[:, 1] - motion[:, 1] * tangents[:, 0]
    dot = np.einsum("ij,ij->i", motion, tangents)
    return speeds, np.arctan2(-cross, dot)


def _padded(rows: tuple[tuple[float, ...], ...]) -> np.ndarray:
    """(k, r) array of rows of up to r numbers, NaN where a row is shorter."""
    width = max(len(row) for row in rows)
    out = np.full((len(rows), width), np.nan)
    for k, row in enumerate(rows):
        out[k, : len(row)] = row
    return out


def build_result(
    rows: Sequence,
    path: Path,
    *,
    target_progress: float,
    started_on_path: bool,
    status: str,
    reason: str,
    wall_time: float,
) -> Result:
    """A :class:`Result` from logged rows (objects with ``t, x, u, error, progress, saturated,
    singular, slip, y, s, xi``); the motion series come from the output points."""
    times = np.array([r.t for r in rows])
    points = np.array([r.y for r in rows]).reshape(-1, 2)
    path_s = np.array([r.s for r in rows])
    tangents = path.frenet(np.mod(path_s, path.length) if path.closed else path_s)["T"].reshape(-1, 2)
    speeds, heading_errors = motion_series(times, points, tangents)
    return Result(
        times=times,
        states=np.array([r.x for r in rows]),
        inputs=np.array([r.u for r in rows], dtype=float),
        errors=np.array([r.error for r in rows], dtype=float),
        progress=np.array([r.progress for r in rows], dtype=float),
        saturated=np.array([r.saturated for r in rows], dtype=bool),
        singular=np.array([r.singular for r in rows], dtype=bool),
        max_slip=np.array([r.slip for r in rows], dtype=float),
        output_points=points,
        path_s=path_s,
        speeds=speeds,
        heading_errors=heading_errors,
        xi=_padded([r.xi for r in rows]),
        target_progress=target_progress,
        path_length=path.length,
        path_closed=path.closed,
        started_on_path=started_on_path,
        status=status,
        reason=reason,
        wall_time=wall_time,
    )

"""Fitting parametric splines to waypoints: interpolating, least squares with a set knot count, or smoothing.

The parameter is the cumulative chord length in metres, so the fitted curve's
speed is close to 1 and its arc length close to the polyline's. Degree 5 (C^4)
is the default: the TFL laws of relative degree 3 need curvature and its
derivative to be continuous, i.e. a C^3 curve; degree 4 is the thesis's choice.
"""

from __future__ import annotations

import contextlib
import functools
import sys
from typing import TYPE_CHECKING

import numpy as np

from paths import polynomial
from paths.polynomial import PolynomialPath, polynomial_pieces
from paths.validation import MAX_SAMPLES, validate_waypoints
from tflsim.atomic import atomic_output
from tflsim.cache import cache_folder, digest, sources, versions

if TYPE_CHECKING:  # scipy is imported where it is used, not by every path
    from scipy.interpolate import BSpline


def chord_parameter(points: np.ndarray) -> np.ndarray:
    """Cumulative distance along the polyline (k,), m, starting at 0."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])


def spline_through(
    points: np.ndarray,
    *,
    closed: bool,
    degree: int = 5,
    knots: int | None = None,
    smoothing: float = 0.0,
    name: str = "spline",
) -> PolynomialPath:
    """A C^(degree-1) spline path through or near ``points``.

    Args:
      points: (k, 2) waypoints in metres, in travel order; for a closed path the
        first point is not repeated at the end.
      closed: fit a periodic spline (a loop) or an open one.
      degree: 4 or 5.
      knots: if given, a least-squares fit with this many evenly spaced distinct
        knots (the thesis's "38-knot" Indy spline); otherwise interpolation.
      smoothing: if > 0, a smoothing spline whose RMS distance from the points
        is at most about this many metres (absorbs noise and small jogs).
      name: label of the path.

    Raises:
      PathError: bad waypoints (see :func:`paths.validation.validate_waypoints`).
      ValueError: an unsupported combination of options.
    """
    points = validate_waypoints(points, closed=closed, name=name)
    if degree not in (4, 5):
        raise ValueError(f"spline degree must be 4 or 5 (C^3 or C^4), got {degree!r}")
    if knots is None and not smoothing > 0 and degree % 2 == 0:
        raise ValueError("an interpolating spline needs an odd degree; use degree=5, or knots=/smoothing=")
    # The fit is kept in the cache (tflsim.cache): a named path is not fitted again by each run.
    options = repr((points.shape, closed, degree, knots, float(smoothing)))
    key = digest(points.tobytes(), options, sources(sys.modules[__name__], polynomial), _fit_versions())
    entry = cache_folder("fits") / f"spline_{key}.npz"
    try:
        with np.load(entry, allow_pickle=False) as saved:
            kept = {key: saved[key] for key in ("breaks", "coefficients", "tube_radius")}
        return PolynomialPath(
            kept["breaks"], kept["coefficients"], closed=closed, name=name, tube_radius=kept["tube_radius"]
        )
    except (OSError, ValueError, KeyError):  # not kept yet (or unreadable): fit, then keep it
        pass
    breaks, coefficients = _fit(points, closed=closed, degree=degree, knots=knots, smoothing=smoothing)
    path = PolynomialPath(breaks, coefficients, closed=closed, name=name)
    if path.sample_count() > MAX_SAMPLES:
        return path  # its tube radius would take millions of samples: kept nowhere, check_path refuses it
    with contextlib.suppress(OSError), atomic_output(entry) as temporary, open(temporary, "wb") as file:
        np.savez(file, breaks=breaks, coefficients=coefficients, tube_radius=path.tube_radius)
    return path


@functools.cache
def _fit_versions() -> str:
    """The libraries a fit's numbers depend on."""
    return versions("numpy", "scipy")


def _fit(
    points: np.ndarray, *, closed: bool, degree: int, knots: int | None, smoothing: float
) -> tuple[np.ndarray, np.ndarray]:
    """The fit of :func:`spline_through` as piecewise-polynomial breaks (m + 1,) and coefficients
    (m, degree + 1, 2), highest power first."""
    from scipy.interpolate import make_interp_spline, make_splprep

    loop = np.vstack([points, points[:1]]) if closed else points
    u = chord_parameter(loop)
    if knots is not None:
        # Resample the polyline evenly (ten points per knot interval) so that long
        # sparsely-sampled stretches weigh as much as densely-sampled corners.
        dense_u = np.linspace(u[0], u[-1], 10 * knots + 1)
        dense = np.stack([np.interp(dense_u, u, loop[:, j]) for j in range(2)], axis=1)
        spline = _lsq(dense_u, dense, knots=knots, degree=degree, closed=closed)
    elif smoothing > 0:
        spline, _ = make_splprep(
            [loop[:, 0], loop[:, 1]],
            u=u,
            k=degree,
            s=len(loop) * smoothing**2,
            bc_type="periodic" if closed else None,
        )
    else:
        # Open ends: zero 3rd and 4th derivatives (the quintic analogue of a natural spline).
        ends = None if closed else ([(3, np.zeros(2)), (4, np.zeros(2))],) * 2
        spline = make_interp_spline(u, loop, k=degree, bc_type="periodic" if closed else ends)
    return polynomial_pieces(spline, start=float(u[0]), stop=float(u[-1]))


def _lsq(u: np.ndarray, points: np.ndarray, *, knots: int, degree: int, closed: bool) -> BSpline:
    """Least-squares spline with ``knots`` evenly spaced distinct knots in ``u``."""
    from scipy.interpolate import BSpline, make_lsq_spline

    k = degree
    span = u[-1] - u[0]
    if closed:
        n = knots  # periodic: n intervals around the loop, n basis functions
        if n < k + 1 or n > len(points) - 1:
            raise ValueError(f"a periodic fit of degree {k} needs {k + 1} to {len(points) - 1} knots, got {knots}")
        t = u[0] + span * np.arange(-k, n + k + 1) / n
        design = BSpline.design_matrix(u[:-1], t, k).toarray()
        wrapped = design[:, :n].copy()
        wrapped[:, :k] += design[:, n : n + k]
        c, *_ = np.linalg.lstsq(wrapped, points[:-1], rcond=None)
        return BSpline(t, np.vstack([c, c[:k]]), k, extrapolate="periodic")
    if knots < 2 or knots + k - 1 > len(points):
        raise ValueError(f"an open fit of degree {k} needs 2 to {len(points) - k + 1} knots, got {knots}")
    interior = u[0] + span * np.arange(1, knots - 1) / (knots - 1)
    t = np.concatenate([[u[0]] * (k + 1), interior, [u[-1]] * (k + 1)])
    return make_lsq_spline(u, points, t, k)

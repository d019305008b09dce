"""Closest-point projection onto a curve (:class:`paths.curve.Curve`, such as a :class:`paths.path.Path`).

Warm start (a vehicle's previous foot point): Newton's method on the squared
distance, moving between neighbouring segments, O(1) per query; accepted only
when it converged inside the tube, where the foot point is unique. Cold start:
a KD-tree over samples spaced by curvature gives every branch of the path near
the query; each local minimum of the sampled distance is refined in a shrinking
bracket, and the best wins.
"""

from __future__ import annotations

import bisect
import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from paths.curve import Curve

#: Newton stops when its step moves the foot point less than this (m); the distance is
#: stationary at the foot, so it is then exact to rounding.
STEP_TOLERANCE_M = 1e-10
#: A Newton step shorter than this (m), where the squared distance is well convex, is taken as
#: the last: the error left is about K step^2, with K = |kappa' e| / (2 (1 - kappa e)) (1/m) in
#: arc length (other parameters add terms of the same size), below 1e-10 m for K up to 1 /m.
#: It saves the evaluation that only confirms convergence (a warm start after a vehicle's step
#: of a few cm needs two evaluations instead of three).
LAST_STEP_M = 1e-5
#: Points of the grid a cold search zooms in on where the distance is flat (near the evolute).
ZOOM_POINTS = 65


def travelled(ds: float, length: float, closed: bool) -> float:
    """An arc-length change ``ds`` (m) the short way round a closed path of ``length`` (m), for
    |ds| < 1.5 length (two arc lengths in [0, length)); written once for Python and numba."""
    if closed:
        if ds > length / 2:
            return ds - length
        if ds < -length / 2:
            return ds + length
    return ds


def canonical(breaks, closed, period, u: float, seg: int) -> tuple[float, int]:
    """The one parameter of a point and the segment that owns it: on a closed path ``u`` in
    [breaks[0], breaks[-1]) (the seam's point is the start, never the period's end), on an open
    one [breaks[0], breaks[-1]]; the segment is the one whose [breaks[seg], breaks[seg + 1])
    holds ``u`` (the last also holds an open path's end). The warm and cold projections end here,
    in Python and compiled (the batched route applies the same rule in ``Curve.wrap_u`` and
    ``Curve.segment_near``), so a point's (u, segment) does not depend on the route that found it,
    except where rounding puts the foot either side of the seam; written once for Python and numba.

    Args:
      breaks: segment ends (a list or an array). closed: a loop. period: of ``u``.
      u: a parameter, on a loop possibly outside one period. seg: a segment near ``u``'s (the
        walk from it costs one step a segment).
    """
    last = len(breaks) - 2
    if closed and not breaks[0] <= u < breaks[last + 1]:
        u = breaks[0] + (u - breaks[0]) % period
        if u >= breaks[last + 1]:  # a u just below the start rounds onto the end: the same point
            u = breaks[0]
        seg = 0 if u - breaks[0] < 0.5 * period else last  # the wrap crossed the seam
    seg = min(max(seg, 0), last)
    while seg > 0 and u < breaks[seg]:
        seg -= 1
    while seg < last and u >= breaks[seg + 1]:
        seg += 1
    return u, seg


class Projection(NamedTuple):
    """Closest point of a path to a query point.

    Attributes:
      u: the path's own parameter there.
      segment: index of the segment holding ``u``.
      distance: signed distance, m: left of the direction of travel positive. At an
        open path's end it is the distance to the end point, with the sign of the side.
      point: (2,) closest point, m.
      at_end: the query point is beyond an end of an open path: the closest point is the end
        and not a perpendicular foot (a point level with an end, e.g. a start on the path, is not).
      path: the path (curve) projected on.
    """

    u: float
    segment: int
    distance: float
    point: tuple[float, float]
    at_end: bool
    path: Curve

    @property
    def s(self) -> float:
        """Arc length of the closest point, m: in [0, length) on a closed path, [0, length] on an open one."""
        return self.path.s_at(self.u, self.segment)

    @property
    def tangent(self) -> tuple[float, float]:
        """Unit tangent (direction of travel) of the path at the closest point."""
        _, _, dx, dy, _, _ = self.path.eval2(self.u, self.segment)
        norm = math.hypot(dx, dy)
        return dx / norm, dy / norm

    @property
    def normal(self) -> tuple[float, float]:
        """Unit left normal of the path at the closest point."""
        tx, ty = self.tangent
        return -ty, tx

    def __repr__(self) -> str:
        return (
            f"Projection(u={self.u!r}, segment={self.segment}, distance={self.distance!r}, "
            f"point={self.point!r}, at_end={self.at_end})"
        )


def signed_distance(y1: float, y2: float, x: float, y: float, dx: float, dy: float, at_end: bool) -> float:
    """(y - r) . N for the foot point r with tangent (dx, dy); at an end, |y - r| with that sign."""
    ex, ey = y1 - x, y2 - y
    side = ey * dx - ex * dy
    if at_end:
        return math.copysign(math.hypot(ex, ey), side if side else 1.0)
    return side / math.sqrt(dx * dx + dy * dy)  # not math.hypot, whose care against overflow is slower


def beyond(y1: float, y2: float, x: float, y: float, dx: float, dy: float) -> bool:
    """Whether ``(y1, y2)``, closest to the end point ``(x, y)`` with tangent ``(dx, dy)``, lies
    beyond it; a point level with the end (a perpendicular foot, e.g. a start on the path) does not."""
    return abs((y1 - x) * dx + (y2 - y) * dy) > STEP_TOLERANCE_M * math.sqrt(dx * dx + dy * dy)


def newton_steps(eval2, geometry, breaks, closed, period, y1: float, y2: float, u: float, seg: int):
    """Newton's method on |r(u) - y|^2 from ``u`` in segment ``seg``, written once for Python and for
    numba (:mod:`paths.compiled` compiles this very function with its own ``eval2``).

    Args:
      eval2: ``eval2(geometry, u, seg) -> (x, y, x', y', x'', y'')``.
      breaks: segment ends (a list or an array). closed: a loop. period: of ``u``.

    Returns:
      (u, seg, at_end, converged, x, y, x', y') at the last evaluation (after a final short step,
      carried to its ``u`` to first order), ``(u, seg)`` as :func:`canonical`'s; ``at_end``:
      stopped at an end.
    """
    last = len(breaks) - 2
    at_end = False
    converged = False
    x = yy = dx = dy = 0.0
    for _ in range(50):
        x, yy, dx, dy, ddx, ddy = eval2(geometry, u, seg)
        ex, ey = x - y1, yy - y2
        g = ex * dx + ey * dy
        speed2 = dx * dx + dy * dy
        gp = speed2 + ex * ddx + ey * ddy
        # Newton where the squared distance is convex, a Gauss-Newton (descent) step elsewhere.
        step = -g / gp if gp > 1e-12 * speed2 else -g / speed2
        moved = abs(step) * math.sqrt(speed2)
        if moved < STEP_TOLERANCE_M:
            converged = True
            break
        final = moved < LAST_STEP_M and gp > 0.5 * speed2 and not at_end
        if final and breaks[seg] <= u + step <= breaks[seg + 1]:
            # The last step, with the point and tangent carried to first order (errors ~ step^2).
            u, x, yy, dx, dy = u + step, x + step * dx, yy + step * dy, dx + step * ddx, dy + step * ddy
            converged = True
            break
        if at_end and (step < 0.0) == (u <= breaks[0]):  # the step leaves the path: the end is the minimum
            converged = True
            break
        width = breaks[seg + 1] - breaks[seg]
        if abs(step) > width:
            step = math.copysign(width, step)
        u += step
        at_end = False
        while u < breaks[seg]:
            if seg > 0:
                seg -= 1
            elif closed:
                seg, u = last, u + period
            else:
                u, at_end = breaks[0], True
        while u > breaks[seg + 1]:
            if seg < last:
                seg += 1
            elif closed:
                seg, u = 0, u - period
            else:
                u, at_end = breaks[-1], True
    # The loop keeps u in [breaks[seg], breaks[seg + 1]], both ends: u may be a segment's end.
    u, seg = canonical(breaks, closed, period, u, seg)
    return u, seg, at_end, converged, x, yy, dx, dy


def _path_eval2(path: Curve, u: float, seg: int) -> tuple[float, float, float, float, float, float]:
    return path.eval2(u, seg)


def newton(path: Curve, y1: float, y2: float, u: float, seg: int) -> tuple[Projection, bool]:
    """Newton's method on |r(u) - y|^2 from ``u``; returns the result and whether it converged."""
    u, seg, at_end, converged, x, yy, dx, dy = newton_steps(
        _path_eval2, path, path.breaks_list, path.closed, path.period, y1, y2, u, seg
    )
    at_end = at_end and beyond(y1, y2, x, yy, dx, dy)
    return Projection(u, seg, signed_distance(y1, y2, x, yy, dx, dy, at_end), (x, yy), at_end, path), converged


def project(path: Curve, y1: float, y2: float, hint: Projection | None) -> Projection:
    """Warm start from ``hint`` if it converges inside the tube; otherwise the cold search."""
    if hint is not None and hint.path is path:
        return project_from(path, y1, y2, hint.u, hint.segment)
    return cold_project(path, y1, y2)


def project_from(path: Curve, y1: float, y2: float, u: float, seg: int) -> Projection:
    """Newton from the parameter ``u`` in segment ``seg`` (a nearby foot) if it converges inside the
    tube and off the ends; otherwise the cold search."""
    p, converged = newton(path, y1, y2, u, seg)
    if converged and not p.at_end and abs(p.distance) < path.tube_radius:
        return p
    return cold_project(path, y1, y2)


def cold_project(path: Curve, y1: float, y2: float) -> Projection:
    """Globally correct projection without a hint (KD-tree candidates, bracketed refinement)."""
    samples = path.samples
    sample_u, xy, tree = samples.u, samples.xy, samples.tree
    nearest, _ = tree.query((y1, y2))
    candidates = np.sort(tree.query_ball_point((y1, y2), nearest + samples.max_spacing + 1e-9))
    d2 = (xy[candidates, 0] - y1) ** 2 + (xy[candidates, 1] - y2) ** 2
    # Every local minimum of the sampled distance along the branches near y: near the evolute the
    # distance is flat and the best sample need not be next to the best minimum. A sample's
    # neighbours count where they are candidates too, across the start of a loop: a branch through
    # the seam is one branch, not two whose ends would each look like a minimum.
    count = len(sample_u)
    inner = np.ones(len(candidates), dtype=bool)
    for offset in (-1, 1):
        neighbour = candidates + offset
        if path.closed:
            neighbour %= count
        k = np.minimum(np.searchsorted(candidates, neighbour), len(candidates) - 1)
        inner &= (candidates[k] != neighbour) | (d2 <= d2[k])
    starts = candidates[inner].tolist()
    best = None
    for i in starts:
        lo, hi = sample_bracket(sample_u, i, path.closed, path.period)
        u, dist2 = bracketed_minimum(path, y1, y2, float(lo), float(hi), float(sample_u[i]))
        if best is None or dist2 < best[1]:
            best = (u, dist2)
    breaks = path.breaks_list
    u = float(best[0])
    at_end = False
    if not path.closed:
        u = min(max(u, breaks[0]), breaks[-1])
        # Within rounding of an end, the end it is (and the distance is |y - end|).
        tolerance = 1e-12 * path.period
        for end in (breaks[0], breaks[-1]):
            if abs(u - end) <= tolerance:
                u, at_end = end, True
    u, seg = canonical(breaks, path.closed, path.period, u, bisect.bisect_right(breaks, u) - 1)
    x, yy, dx, dy, _, _ = path.eval2(u, seg)
    at_end = at_end and beyond(y1, y2, x, yy, dx, dy)
    return Projection(u, seg, signed_distance(y1, y2, x, yy, dx, dy, at_end), (x, yy), at_end, path)


def sample_bracket(sample_u, i: int, closed: bool, period: float) -> tuple[float, float]:
    """The parameters of sample ``i``'s neighbours (no farther than them, it has a local minimum of
    the distance between them), across the start of a closed path; written once for Python and numba."""
    last = len(sample_u) - 1
    if closed:
        lo = sample_u[i - 1] - (period if i == 0 else 0.0)
        hi = sample_u[i + 1] if i < last else sample_u[0] + period
        return lo, hi
    return sample_u[max(i - 1, 0)], sample_u[min(i + 1, last)]


def distance_slope(eval2_at, geometry, y1: float, y2: float, v: float) -> tuple[float, float, float]:
    """d/du and d2/du2 of |r - y|^2 / 2, and |r - y|^2, at ``v`` (``eval2_at(geometry, v)``: the
    path's (x, y, x', y', x'', y'') at any parameter); written once for Python and numba."""
    x, yy, dx, dy, ddx, ddy = eval2_at(geometry, v)
    ex, ey = x - y1, yy - y2
    return ex * dx + ey * dy, dx * dx + dy * dy + ex * ddx + ey * ddy, ex * ex + ey * ey


def bracketed_steps(eval2_at, geometry, y1: float, y2: float, lo: float, hi: float, u: float):
    """Newton on the derivative of |r(u) - y|^2 inside a shrinking bracket [lo, hi] around the
    sample ``u`` (bisection where Newton would leave it), robust where the distance is flat near the
    evolute; written once for Python and numba (:mod:`paths.compiled`).

    Returns:
      (u, squared distance, lo, hi, settled); not settled: the slope shows no side to search (a
      round-off-level slope, or no sign change over the bracket), and the minimum over the
      returned [lo, hi] is for a derivative-free search (:func:`bracketed_minimum`'s).
    """
    # Near the evolute (the squared distance barely convex) or at an open end, minima
    # closer together than the samples are possible: zoom in on a finer grid first.
    for _ in range(3):
        g_u, gp_u, d_u = distance_slope(eval2_at, geometry, y1, y2, u)
        _, _, dx, dy, _, _ = eval2_at(geometry, u)
        if gp_u > 0.1 * (dx * dx + dy * dy) and lo < u < hi:
            break
        # numpy's linspace(lo, hi, ZOOM_POINTS), point by point: k step + lo, the last hi.
        step = (hi - lo) / (ZOOM_POINTS - 1)
        j, smallest = 0, math.inf
        for k in range(ZOOM_POINTS):
            value = distance_slope(eval2_at, geometry, y1, y2, hi if k == ZOOM_POINTS - 1 else k * step + lo)[2]
            if value < smallest:  # the first of equal ones, as argmin
                j, smallest = k, value
        below, above = max(j - 1, 0), min(j + 1, ZOOM_POINTS - 1)
        u = hi if j == ZOOM_POINTS - 1 else j * step + lo
        lo, hi = below * step + lo, (hi if above == ZOOM_POINTS - 1 else above * step + lo)
    g_u, gp_u, d_u = distance_slope(eval2_at, geometry, y1, y2, u)  # at the (possibly zoomed) u, not the one before
    _, _, dx, dy, _, _ = eval2_at(geometry, u)
    if abs(g_u) <= 1e-12 * math.sqrt(dx * dx + dy * dy) * (1.0 + math.sqrt(d_u)):
        # A round-off-level slope: y on the normal here. Where the distance is well convex u is
        # the foot (to rounding; a derivative-free search would only land ~1e-7 m off it);
        # elsewhere (e.g. beyond the centre of curvature) which side falls is unknown: search both.
        return u, d_u, lo, hi, gp_u > 0.1 * (dx * dx + dy * dy)
    lo, hi = (u, hi) if g_u < 0.0 else (lo, u)  # the distance falls from u towards that side
    g_lo = distance_slope(eval2_at, geometry, y1, y2, lo)[0]
    g_hi = distance_slope(eval2_at, geometry, y1, y2, hi)[0]
    if g_lo > 0.0 or g_hi < 0.0:  # no sign change to bracket
        return u, d_u, lo, hi, False
    for _ in range(200):
        g, gp, _ = distance_slope(eval2_at, geometry, y1, y2, u)
        if g < 0.0:
            lo = u
        else:
            hi = u
        candidate = u - g / gp if gp > 0.0 else 0.5 * (lo + hi)
        if not lo < candidate < hi:
            candidate = 0.5 * (lo + hi)
        done = abs(candidate - u) <= 1e-15 * (1.0 + abs(u)) or hi - lo <= 1e-15 * (1.0 + abs(u))
        u = candidate
        if done:
            break
    return u, distance_slope(eval2_at, geometry, y1, y2, u)[2], lo, hi, True


def _path_eval2_at(path: Curve, v: float) -> tuple[float, float, float, float, float, float]:
    return path.eval2_at(v)


def bracketed_minimum(path: Curve, y1: float, y2: float, lo: float, hi: float, u: float) -> tuple[float, float]:
    """Minimum of |r(u) - y|^2 on [lo, hi] around the sample ``u`` (:func:`bracketed_steps`, and
    scipy's bounded search where the slope shows no side). Returns (u, squared distance)."""
    from scipy.optimize import minimize_scalar

    u, dist2, lo, hi, settled = bracketed_steps(_path_eval2_at, path, y1, y2, lo, hi, u)
    if settled:
        return u, dist2

    def squared(v: float) -> float:
        return distance_slope(_path_eval2_at, path, y1, y2, v)[2]

    r = minimize_scalar(squared, bounds=(lo, hi), method="bounded", options={"xatol": 1e-14 * (1.0 + abs(u))})
    return min([(lo, squared(lo)), (hi, squared(hi)), (float(r.x), float(r.fun))], key=lambda item: item[1])


def project_many(
    path: Curve, y: np.ndarray, hint_u: np.ndarray | None, iterations: int, hint_segment: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched warm-started projection; queries that did not converge inside the tube are re-solved."""
    y = np.asarray(y, dtype=float)
    if hint_u is None:
        results = [cold_project(path, p[0], p[1]) for p in y]
        return (
            np.array([r.u for r in results]),
            np.array([r.segment for r in results]),
            np.array([r.distance for r in results]),
        )
    u = np.array(hint_u, dtype=float)
    seg = path.segment_of(u) if hint_segment is None else np.array(hint_segment, dtype=int)
    distance = np.zeros(len(u))
    active = np.arange(len(u))
    # The fixed iterations for everyone, then up to four more for those not yet converged.
    for iteration in range(iterations + 4):
        ua, ya = u[active], y[active]
        sa = path.segment_near(ua, seg[active])
        r, r1, r2 = path.eval2_many(ua, sa)
        ex, ey = r[:, 0] - ya[:, 0], r[:, 1] - ya[:, 1]
        dx, dy = r1[:, 0], r1[:, 1]
        speed2 = dx * dx + dy * dy
        g = ex * dx + ey * dy
        gp = speed2 + ex * r2[:, 0] + ey * r2[:, 1]
        # The distance at this evaluation: the step below changes it only to second order.
        distance[active] = (ex * dy - ey * dx) / np.sqrt(speed2)
        step = -g / np.where(gp > 1e-12 * speed2, gp, speed2)
        u[active] = path.wrap_u(ua + step)
        seg[active] = sa
        if iteration >= iterations - 1:
            # A last step under 1e-5 m leaves under ~1e-10 m error in the distance.
            active = active[np.abs(step) * np.sqrt(speed2) > 1e-5]
            if len(active) == 0:
                break
    seg = path.segment_near(u, seg)
    redo = np.zeros(len(u), dtype=bool)
    redo[active] = True
    redo |= np.abs(distance) >= path.tube_radius
    if not path.closed:
        redo |= (u <= path.breaks[0]) | (u >= path.breaks[-1])
    for i in np.flatnonzero(redo):
        p = cold_project(path, y[i, 0], y[i, 1])
        u[i], seg[i], distance[i] = p.u, p.segment, p.distance
    return u, seg, distance

"""The path type: a plane curve made of segments, with arc length, Frenet data and projection.

A subclass supplies the segment breakpoints of its own parameter ``u`` and the
derivatives of the position in ``u`` (:meth:`Path._derivs`, vectorised, and
:meth:`Path._eval2`, a scalar fast path for projection). Everything else is
here: the arc-length table (Gauss-Legendre per segment), positions and
derivatives in arc length ``s``, curvature and its derivatives, the signed
cross-track error (left of the direction of travel positive) and closest-point
projection, warm-started in O(1) per query and globally correct from a cold start.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.spatial import cKDTree

from paths.frenet import arc_length_derivatives, frenet, signed_distance_derivatives

_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(10)


class Projection(NamedTuple):
    """Closest point of a path to a query point.

    Attributes:
      u: the path's own parameter there.
      segment: index of the segment holding ``u``.
      distance: signed distance, m, left of the direction of travel positive.
      point: (2,) closest point, m.
      at_end: the closest point is an end of an open path (not a perpendicular foot).
      path: the path projected on.
    """

    u: float
    segment: int
    distance: float
    point: tuple[float, float]
    at_end: bool
    path: Path

    @property
    def s(self) -> float:
        """Arc length of the closest point, m, in [0, length) (computed on demand: it is
        not needed on a controller's hot path)."""
        s = float(self.path._s_of_u(np.array(self.u)))
        return s - self.path.length if self.path.closed and s >= self.path.length else s

    def __repr__(self) -> str:
        return (
            f"Projection(u={self.u!r}, segment={self.segment}, distance={self.distance!r}, "
            f"point={self.point!r}, at_end={self.at_end})"
        )


@dataclass(frozen=True)
class Implicit:
    """An implicit function gamma(y) of the path (zero on it) and its derivatives at one point.

    Attributes:
      value: gamma(y). For the signed distance, m (left positive).
      grad: (2,) first partials. hess: (2, 2) second. third: (2, 2, 2) third.
      valid: gamma is smooth here (inside the tube; in a graph path's domain).
      segment: the segment whose expression was used (graph paths switch per knot interval).
      projection: the closest point, for the signed distance; else ``None``.
    """

    value: float
    grad: np.ndarray
    hess: np.ndarray
    third: np.ndarray
    valid: bool
    segment: int
    projection: Projection | None = None


class Path:
    """A plane curve parametrised segment-wise by ``u``, exposed in arc length ``s``.

    Subclasses call ``super().__init__(breaks=..., closed=..., name=...)`` and
    implement :meth:`_derivs` and :meth:`_eval2`.
    """

    def __init__(self, *, breaks: np.ndarray, closed: bool, name: str) -> None:
        breaks = np.asarray(breaks, dtype=float)
        if breaks.ndim != 1 or len(breaks) < 2 or not np.all(np.diff(breaks) > 0):
            raise ValueError(f"path {name!r}: segment breakpoints must increase")
        self.name = name
        self.closed = closed
        self.breaks = breaks
        self._breaks_list = breaks.tolist()
        self.period = float(breaks[-1] - breaks[0])
        self._build_arc_length_table()

    def _gauss(self, a: np.ndarray, b: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Length, largest |curvature| and least speed on intervals [a, b] of segments ``seg``."""
        half = 0.5 * (b - a)
        nodes = np.concatenate([a[:, None], a[:, None] + half[:, None] * (1.0 + _GAUSS_NODES), b[:, None]], axis=1)
        d = self._derivs(nodes, np.broadcast_to(seg[:, None], nodes.shape), 2)
        speed = np.hypot(d[..., 1, 0], d[..., 1, 1])
        kappa = np.abs(d[..., 1, 0] * d[..., 2, 1] - d[..., 1, 1] * d[..., 2, 0]) / speed**3
        return half * (speed[:, 1:-1] @ _GAUSS_WEIGHTS), kappa.max(axis=1), speed.min(axis=1)

    def _build_arc_length_table(self) -> None:
        """Arc length at a refinement of the breakpoints fine enough for 10-point Gauss-Legendre.

        Intervals are halved until the rule agrees with itself on the two halves to
        1e-13 relative, so long segments with varying speed are integrated accurately.
        """
        a, b = self.breaks[:-1], self.breaks[1:]
        seg = np.arange(len(a))
        for _ in range(16):
            whole, _, _ = self._gauss(a, b, seg)
            mid = 0.5 * (a + b)
            halves = self._gauss(a, mid, seg)[0] + self._gauss(mid, b, seg)[0]
            bad = np.abs(whole - halves) > 1e-13 * np.abs(whole)
            if not bad.any():
                break
            a = np.concatenate([a[~bad], a[bad], mid[bad]])
            b = np.concatenate([b[~bad], mid[bad], b[bad]])
            seg = np.concatenate([seg[~bad], seg[bad], seg[bad]])
            order = np.argsort(a, kind="stable")
            a, b, seg = a[order], b[order], seg[order]
        length, kappa, speed = self._gauss(a, b, seg)
        if not np.all(np.isfinite(speed)) or np.min(speed) <= 0:
            raise ValueError(f"path {self.name!r}: the curve is not regular (zero speed: a cusp or repeated point)")
        self._table_u = np.append(a, b[-1])
        self._table_s = np.concatenate([[0.0], np.cumsum(length)])
        self._table_seg = seg
        self.length = float(self._table_s[-1])
        self._segment_max_kappa = np.zeros(len(self.breaks) - 1)
        np.maximum.at(self._segment_max_kappa, seg, kappa)

    # -- what a subclass supplies -------------------------------------------------

    def _derivs(self, u: np.ndarray, segment: np.ndarray, order: int) -> np.ndarray:
        """Derivatives ``[r, r', ..., r^(order)]`` in ``u``, shape (..., order + 1, 2)."""
        raise NotImplementedError

    def _eval2(self, u: float, segment: int) -> tuple[float, float, float, float, float, float]:
        """Scalar ``(x, y, x', y', x'', y'')`` at ``u`` in ``segment`` (projection's hot path)."""
        raise NotImplementedError

    # -- parameter and arc length -------------------------------------------------

    def _segment_of(self, u: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.breaks, u, side="right") - 1, 0, len(self.breaks) - 2)

    def _wrap_u(self, u: np.ndarray) -> np.ndarray:
        if self.closed:
            return self.breaks[0] + np.mod(u - self.breaks[0], self.period)
        return np.clip(u, self.breaks[0], self.breaks[-1])

    def _s_of_u(self, u: np.ndarray, segment: np.ndarray | None = None) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        j = np.clip(np.searchsorted(self._table_u, u, side="right") - 1, 0, len(self._table_seg) - 1)
        start = self._table_u[j]
        half = 0.5 * (u - start)
        nodes = start[..., None] + half[..., None] * (1.0 + _GAUSS_NODES)
        d = self._derivs(nodes, np.broadcast_to(self._table_seg[j][..., None], nodes.shape), 1)
        speed = np.hypot(d[..., 1, 0], d[..., 1, 1])
        return self._table_s[j] + half * (speed @ _GAUSS_WEIGHTS)

    def s_of_u(self, u: np.ndarray) -> np.ndarray:
        """Arc length (m) at parameter values ``u`` (...)."""
        return self._s_of_u(self._wrap_u(np.asarray(u, dtype=float)))

    def u_of_s(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameter and segment at arc lengths ``s`` (...), wrapped on closed paths."""
        s = np.asarray(s, dtype=float)
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        j = np.clip(np.searchsorted(self._table_s, s, side="right") - 1, 0, len(self._table_seg) - 1)
        start, stop = self._table_u[j], self._table_u[j + 1]
        seg = self._table_seg[j]
        u = start + (s - self._table_s[j]) / (self._table_s[j + 1] - self._table_s[j]) * (stop - start)
        for _ in range(8):  # Newton on s(u) = s; ds/du = speed
            d = self._derivs(u, seg, 1)
            speed = np.hypot(d[..., 1, 0], d[..., 1, 1])
            u = np.clip(u - (self._s_of_u(u) - s) / speed, start, stop)
        return u, seg

    # -- geometry in arc length ---------------------------------------------------

    def derivatives(self, s: np.ndarray, *, order: int = 4) -> np.ndarray:
        """``[sigma, sigma_s, ..., d^order sigma / ds^order]`` at arc lengths ``s`` (...).

        Returns:
          (..., order + 1, 2) array, m and 1/m^(k-1); ``order`` <= 4.
        """
        if not 0 <= order <= 4:
            raise ValueError("order must be between 0 and 4")
        u, seg = self.u_of_s(s)
        d = self._derivs(u, seg, 4)
        return arc_length_derivatives(d[..., 0, :], frenet(d))[..., : order + 1, :]

    def position(self, s: np.ndarray) -> np.ndarray:
        """sigma(s), (..., 2), m."""
        u, seg = self.u_of_s(s)
        return self._derivs(u, seg, 0)[..., 0, :]

    def frenet(self, s: np.ndarray) -> dict[str, np.ndarray]:
        """Tangent ``T``, left normal ``N``, ``kappa``, ``dkappa``, ``d2kappa`` at arc lengths ``s``."""
        u, seg = self.u_of_s(s)
        return frenet(self._derivs(u, seg, 4))

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Signed curvature (1/m, positive turning left) at arc lengths ``s``."""
        return self.frenet(s)["kappa"]

    @property
    def max_curvature(self) -> float:
        """Largest |curvature| (1/m), from 10 points per segment."""
        return float(self._segment_max_kappa.max())

    # -- sampling and cold-start search ---------------------------------------------

    @functools.cached_property
    def _samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, cKDTree, float]:
        """Samples evenly spaced in arc length (s, u, segment, xy), a KD-tree, and the spacing (m).

        The spacing is a tenth of the smallest radius of curvature (and at most
        1/200 of the length), so the path is nearly straight between samples,
        whatever the number of waypoints.
        """
        spacing = min(0.1 / max(self.max_curvature, 1e-12), self.length / 200.0)
        n = math.ceil(self.length / spacing) + (0 if self.closed else 1)
        s = np.linspace(0.0, self.length, n, endpoint=not self.closed)
        u, seg = self.u_of_s(s)
        xy = self._derivs(u, seg, 0)[..., 0, :]
        gap = float(np.hypot(*np.diff(xy, axis=0).T).max())
        return s, u, seg, xy, cKDTree(xy), gap

    @functools.cached_property
    def tube_radius(self) -> float:
        """Radius (m) of the tube in which every point has one closest point on the path.

        The smaller of the least radius of curvature and half the closest approach
        of two distant parts of the path (e.g. the two sides of a hairpin), the
        latter from the samples, less their spacing to stay on the safe side.
        """
        radius = 1.0 / max(self.max_curvature, 1e-12)
        s, _, _, xy, tree, gap = self._samples
        extent = float(np.hypot(*np.ptp(xy, axis=0)))
        pairs = tree.query_pairs(min(2.0 * radius, extent), output_type="ndarray")
        if len(pairs) == 0:
            return radius
        separation = np.abs(s[pairs[:, 0]] - s[pairs[:, 1]])
        if self.closed:
            separation = np.minimum(separation, self.length - separation)
        far = pairs[separation > math.pi * radius]
        if len(far) == 0:
            return radius
        closest = float(np.min(np.hypot(*(xy[far[:, 0]] - xy[far[:, 1]]).T)))
        return min(radius, max(0.5 * closest - gap, 0.0))

    def polyline(self, spacing: float | None = None) -> np.ndarray:
        """Points along the path (k, 2), about ``spacing`` m apart (default: the search samples)."""
        if spacing is None:
            return self._samples[3]
        n = max(2, math.ceil(self.length / spacing) + 1)
        return self.position(np.linspace(0.0, self.length, n, endpoint=not self.closed))

    # -- projection ----------------------------------------------------------------

    def _newton(self, y1: float, y2: float, u: float, seg: int) -> Projection:
        """The local minimum of |r(u) - y| reached by Newton's method from ``u``."""
        breaks = self._breaks_list
        last = len(breaks) - 2
        at_end = False
        for _ in range(50):
            x, yy, dx, dy, ddx, ddy = self._eval2(u, seg)
            ex, ey = x - y1, yy - y2
            g = ex * dx + ey * dy
            speed2 = dx * dx + dy * dy
            gp = speed2 + ex * ddx + ey * ddy
            # Newton where the distance is convex; a Gauss-Newton step (always descent) beyond.
            step = -g / gp if gp > 0.1 * speed2 else -g / speed2
            # Converged to 1e-10 m along the path: the distance (stationary there) is exact.
            if abs(step) * math.sqrt(speed2) < 1e-10 or at_end:
                break
            width = breaks[seg + 1] - breaks[seg]
            if abs(step) > width:
                step = math.copysign(width, step)
            u += step
            while u < breaks[seg]:
                if seg > 0:
                    seg -= 1
                elif self.closed:
                    seg, u = last, u + self.period
                else:
                    u, at_end = breaks[0], True
                    break
            while u > breaks[seg + 1]:
                if seg < last:
                    seg += 1
                elif self.closed:
                    seg, u = 0, u - self.period
                else:
                    u, at_end = breaks[-1], True
                    break
        distance = ((y2 - yy) * dx - (y1 - x) * dy) / math.sqrt(speed2)  # (y - r) . N
        return Projection(u, seg, distance, (x, yy), at_end, self)

    def project(self, y: np.ndarray, *, hint: Projection | None = None) -> Projection:
        """Closest point of the path to ``y`` (2,).

        Args:
          y: query point, m.
          hint: the previous projection of a nearby point (a vehicle's last step):
            Newton from there costs O(1). Without it, a KD-tree search over dense
            samples finds every candidate branch and the best local minimum wins.
        """
        y1, y2 = float(y[0]), float(y[1])
        if hint is not None:
            p = self._newton(y1, y2, hint.u, hint.segment)
            # Inside the tube the closest point is unique, so this local minimum is it.
            if not p.at_end and abs(p.distance) < self.tube_radius:
                return p
        return self._cold_project(y1, y2)

    def _cold_project(self, y1: float, y2: float) -> Projection:
        _, sample_u, _, xy, tree, gap = self._samples
        nearest, _ = tree.query((y1, y2))
        candidates = np.sort(tree.query_ball_point((y1, y2), nearest + gap + 1e-9))
        # One bracketed search per run of consecutive samples (a branch of the path near y).
        runs = np.split(candidates, np.flatnonzero(np.diff(candidates) > 1) + 1)
        last = len(sample_u) - 1
        best = None
        starts = []
        for run in runs:
            d2 = (xy[run, 0] - y1) ** 2 + (xy[run, 1] - y2) ** 2
            # Every local minimum of the sampled distance: near the evolute the distance is
            # flat and the best sample need not be next to the best minimum.
            inner = np.ones(len(run), dtype=bool)
            inner[1:] &= d2[1:] <= d2[:-1]
            inner[:-1] &= d2[:-1] <= d2[1:]
            starts.extend(run[inner].tolist())
        for i in starts:
            # A sample no farther than its neighbours: a local minimum lies between them.
            if self.closed:
                lo = sample_u[i - 1] - (self.period if i == 0 else 0.0)
                hi = sample_u[i + 1] if i < last else sample_u[0] + self.period
            else:
                lo, hi = sample_u[max(i - 1, 0)], sample_u[min(i + 1, last)]
            u, dist2 = self._bracketed_minimum(y1, y2, float(lo), float(hi), float(sample_u[i]))
            if best is None or dist2 < best[1]:
                best = (u, dist2)
        u = float(self._wrap_u(np.array(best[0])))
        seg = int(self._segment_of(np.array(u)))
        at_end = not self.closed and (u <= self.breaks[0] or u >= self.breaks[-1])
        x, yy, dx, dy, _, _ = self._eval2(u, seg)
        distance = ((y2 - yy) * dx - (y1 - x) * dy) / math.hypot(dx, dy)
        return Projection(u, seg, distance, (x, yy), at_end, self)

    def _eval2_at(self, u: float) -> tuple[float, float, float, float, float, float]:
        if self.closed:
            u = self.breaks[0] + (u - self.breaks[0]) % self.period
        seg = min(max(bisect.bisect_right(self._breaks_list, u) - 1, 0), len(self._breaks_list) - 2)
        return self._eval2(u, seg)

    def _bracketed_minimum(self, y1: float, y2: float, lo: float, hi: float, u: float) -> tuple[float, float]:
        """Minimum of |r(u) - y|^2 on [lo, hi]: Newton on its derivative, kept inside a
        shrinking bracket (bisection where Newton would leave it). Robust where the
        distance is flat, near the evolute."""

        def slope(v: float) -> tuple[float, float, float]:
            x, yy, dx, dy, ddx, ddy = self._eval2_at(v)
            ex, ey = x - y1, yy - y2
            return ex * dx + ey * dy, dx * dx + dy * dy + ex * ddx + ey * ddy, ex * ex + ey * ey

        g_u, _, d_u = slope(u)
        if g_u == 0.0:
            return u, d_u
        # The distance falls from u towards one side: bracket that side.
        lo, hi = (u, hi) if g_u < 0.0 else (lo, u)
        g_lo, _, d_lo = slope(lo)
        g_hi, _, d_hi = slope(hi)
        if g_lo > 0.0 or g_hi < 0.0:
            # No sign change (a flat or round-off-level slope at an end, e.g. on a normal
            # beyond the centre of curvature): a derivative-free search decides.
            r = minimize_scalar(
                lambda v: slope(v)[2],
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-14 * (1.0 + abs(u))},
            )
            return min([(lo, d_lo), (hi, d_hi), (float(r.x), float(r.fun))], key=lambda item: item[1])
        for _ in range(200):
            g, gp, _ = slope(u)
            if g < 0.0:
                lo = u
            else:
                hi = u
            step = -g / gp if gp > 0.0 else math.inf
            candidate = u + step
            if not lo < candidate < hi:
                candidate = 0.5 * (lo + hi)
            if abs(candidate - u) <= 1e-15 * (1.0 + abs(u)) or hi - lo <= 1e-15 * (1.0 + abs(u)):
                u = candidate
                break
            u = candidate
        return u, slope(u)[2]

    def _eval2_many(self, u: np.ndarray, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised ``r, r', r''``, each (k, 2); subclasses may specialise it for speed."""
        d = self._derivs(u, segment, 2)
        return d[:, 0, :], d[:, 1, :], d[:, 2, :]

    def project_many(
        self, y: np.ndarray, *, hint_u: np.ndarray | None = None, iterations: int = 2
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batched projection of many points (vehicles) at once.

        Args:
          y: (k, 2) query points, m.
          hint_u: (k,) parameters of the previous projections; ``None`` cold-starts each.
          iterations: Newton iterations of the warm-started batch (2 suffice for a
            vehicle's motion in one step: the error squares each time).

        Returns:
          u (k,), segment (k,), signed distance (k,) in m. Queries whose warm start
          left the safe tube are re-solved with the cold search.
        """
        y = np.asarray(y, dtype=float)
        if hint_u is None:
            results = [self._cold_project(p[0], p[1]) for p in y]
            return (
                np.array([r.u for r in results]),
                np.array([r.segment for r in results]),
                np.array([r.distance for r in results]),
            )
        u = np.asarray(hint_u, dtype=float)
        y1, y2 = y[:, 0], y[:, 1]
        for _ in range(iterations):
            seg = self._segment_of(u)
            r, r1, r2 = self._eval2_many(u, seg)
            ex, ey = r[:, 0] - y1, r[:, 1] - y2
            dx, dy = r1[:, 0], r1[:, 1]
            speed2 = dx * dx + dy * dy
            g = ex * dx + ey * dy
            gp = speed2 + ex * r2[:, 0] + ey * r2[:, 1]
            # The distance at this evaluation; the last step changes it only to second order.
            distance = (dx * -ey - dy * -ex) / np.sqrt(speed2)
            u = self._wrap_u(u - g / np.where(gp > 0.1 * speed2, gp, speed2))
        seg = self._segment_of(u)
        unsafe = np.abs(distance) >= self.tube_radius
        if not self.closed:
            unsafe |= (u <= self.breaks[0]) | (u >= self.breaks[-1])
        for i in np.flatnonzero(unsafe):
            p = self._cold_project(y[i, 0], y[i, 1])
            u[i], seg[i], distance[i] = p.u, p.segment, p.distance
        return u, seg, distance

    # -- the implicit function ------------------------------------------------------

    #: Names of the implicit functions :meth:`implicit` offers; subclasses may add more.
    implicit_kinds: tuple[str, ...] = ("distance",)

    def implicit(self, y: np.ndarray, *, kind: str = "distance", hint: Projection | None = None) -> Implicit:
        """An implicit function of the path at ``y`` (2,) with partials up to 3rd order.

        ``"distance"`` (every path): the signed distance, smooth where
        ``|d| < 1 / |kappa|`` at the closest point. Subclasses add exact forms such
        as ``"graph"`` (``y2 - p(y1)``) where the path is a graph.
        """
        if kind != "distance":
            raise ValueError(f"path {self.name!r} offers implicit functions {self.implicit_kinds}, not {kind!r}")
        p = self.project(y, hint=hint)
        f = frenet(self._derivs(np.array(p.u), np.array(p.segment), 4))
        grad, hess, third = signed_distance_derivatives(np.array(p.distance), f)
        return Implicit(
            value=p.distance,
            grad=grad,
            hess=hess,
            third=third,
            valid=bool(abs(p.distance * f["kappa"]) < 1.0) and not p.at_end,
            segment=p.segment,
            projection=p,
        )

    # -- track limits ---------------------------------------------------------------

    track_half_widths: tuple[np.ndarray, np.ndarray] | None = None

    def set_track_half_widths(self, points: np.ndarray, half_widths: np.ndarray) -> None:
        """Attach track half-widths (k, 2: right, left, m) given at waypoints (k, 2)."""
        s = np.array([self.project(p).s for p in points])
        order = np.argsort(s)
        self.track_half_widths = (s[order], np.asarray(half_widths, dtype=float)[order])

    def half_width(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(right, left) distance from the path to the track's edges at arc lengths ``s``, m.

        Without track widths both are the tube radius.
        """
        s = np.asarray(s, dtype=float)
        if self.track_half_widths is None:
            r = np.full(s.shape, self.tube_radius)
            return r, r
        at, widths = self.track_half_widths
        period = self.length if self.closed else None
        return (np.interp(s, at, widths[:, 0], period=period), np.interp(s, at, widths[:, 1], period=period))

    def __repr__(self) -> str:
        kind = "closed" if self.closed else "open"
        return f"<{type(self).__name__} {self.name!r}: {kind}, {self.length:.6g} m>"

"""The path type: a plane curve made of segments, with arc length, Frenet data and projection.

A subclass supplies the segment breakpoints of its own parameter ``u`` and the
derivatives of the position in ``u``: :meth:`Path._derivs` (vectorised) and the
scalar fast paths :meth:`Path.eval2` (projection) and :meth:`Path._eval3` (the
implicit function's jet). Everything else is here: arc length (:class:`paths.arc_length.ArcLength`:
a table, adaptive Gauss-Legendre, then a Chebyshev series per interval for O(1) look-ups),
positions and derivatives in arc length ``s``, curvature and its derivatives,
the tube radius, and the entry points of projection (:mod:`paths.projection`)
and of the implicit functions (:mod:`paths.implicit`). A path is a
:class:`paths.curve.Curve`, the interface projection is written against.
"""

from __future__ import annotations

import bisect
import functools
import math

import numpy as np

from paths import projection as _projection
from paths.arc_length import ArcLength
from paths.curve import Samples
from paths.frenet import arc_length_derivatives, frenet
from paths.implicit import Implicit, distance_jet
from paths.projection import Projection


class Path(ArcLength):
    """A plane curve parametrised segment-wise by ``u``, exposed in arc length ``s``.

    Subclasses call ``super().__init__(breaks=..., closed=..., name=...)`` and
    implement :meth:`_derivs` and :meth:`eval2` (and, for speed, :meth:`_eval3` and
    :meth:`eval2_many`). A path implements :class:`paths.curve.Curve`.
    """

    def __init__(self, *, breaks: np.ndarray, closed: bool, name: str) -> None:
        breaks = np.asarray(breaks, dtype=float)
        if breaks.ndim != 1 or len(breaks) < 2 or not np.all(np.diff(breaks) > 0):
            raise ValueError(f"path {name!r}: segment breakpoints must increase")
        self.name = name
        self.closed = closed
        self.breaks = breaks
        #: :attr:`breaks` as Python floats (scalar code indexes them one at a time).
        self.breaks_list: list[float] = breaks.tolist()
        self.period = float(breaks[-1] - breaks[0])
        self._last_u_at: tuple[float, tuple[float, int]] = (math.nan, (math.nan, 0))  # see _u_at
        self._build_arc_length_table()

    # -- what a subclass supplies -------------------------------------------------

    def _derivs(self, u: np.ndarray, segment: np.ndarray, order: int) -> np.ndarray:
        """Derivatives ``[r, r', ..., r^(order)]`` in ``u``, shape (..., order + 1, 2)."""
        raise NotImplementedError

    def eval2(self, u: float, segment: int) -> tuple[float, float, float, float, float, float]:
        """``(x, y, x', y', x'', y'')`` at ``u`` in ``segment``: position (m) and its first and
        second derivatives in ``u``, as Python floats (projection's hot path)."""
        raise NotImplementedError

    def _eval3(self, u: float, segment: int) -> tuple[float, ...]:
        """Scalar ``(x, y, x', y', x'', y'', x''', y''')``; subclasses may specialise it."""
        return tuple(self._derivs(np.array(u), np.array(segment), 3).reshape(-1).tolist())

    def eval2_at(self, u: float) -> tuple[float, float, float, float, float, float]:
        """:meth:`eval2` at any ``u`` (wrapped on closed paths), finding its segment."""
        if self.closed:
            u = self.breaks[0] + (u - self.breaks[0]) % self.period
        seg = min(max(bisect.bisect_right(self.breaks_list, u) - 1, 0), len(self.breaks_list) - 2)
        return self.eval2(u, seg)

    def eval2_many(self, u: np.ndarray, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (m) and its first and second derivatives in ``u`` at ``u`` (k,) in segments
        ``segment`` (k,): ``r, r', r''``, each (k, 2); subclasses may specialise it for speed."""
        d = self._derivs(u, segment, 2)
        return d[:, 0, :], d[:, 1, :], d[:, 2, :]

    # -- parameter (its arc length: paths.arc_length) -----------------------------

    def segment_of(self, u: np.ndarray) -> np.ndarray:
        """The segments holding parameters ``u`` (...), by binary search, clamped to the segments."""
        return np.clip(np.searchsorted(self.breaks, u, side="right") - 1, 0, len(self.breaks) - 2)

    _segment_of = segment_of  # the name tests/test_compiled_loop.py uses

    def segment_near(self, u: np.ndarray, segment: np.ndarray) -> np.ndarray:
        """Segments holding ``u`` (wrapped), found by walking from ``segment``: O(1) per
        query when the parameter moved little (a vehicle's step), unlike a binary search.
        A segment holds [its start, its end), the last one an open path's end too, as
        :func:`paths.projection.canonical` and :meth:`segment_of`."""
        segment = np.clip(np.array(segment, dtype=int), 0, len(self.breaks) - 2)
        last = len(self.breaks) - 2
        for _ in range(4):
            below = (u < self.breaks[segment]) & (segment > 0)
            above = (u >= self.breaks[segment + 1]) & (segment < last)
            if not (below.any() or above.any()):
                return segment
            segment = np.clip(segment - below + above, 0, last)
        return self.segment_of(u)  # moved far: search

    def wrap_u(self, u: np.ndarray) -> np.ndarray:
        """Parameters ``u`` (...) onto the path, as :func:`paths.projection.canonical`: on a loop
        into [start, end) (the seam's point is the start), else clipped to [start, end]."""
        if self.closed:
            wrapped = self.breaks[0] + np.mod(u - self.breaks[0], self.period)
            # A u just below the start rounds onto the end: the same point, the start's parameter.
            return np.where(wrapped >= self.breaks[-1], self.breaks[0], wrapped)
        return np.clip(u, self.breaks[0], self.breaks[-1])

    def travelled(self, s_from: float, s_to: float) -> float:
        """Arc length (m) from ``s_from`` to ``s_to``: on a closed path the short way round (a
        vehicle's step crossing the start comes out small, not about minus the length)."""
        return _projection.travelled(s_to - s_from, self.length, self.closed)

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
        """Tangent ``T``, left normal ``N``, ``kappa``, ``dkappa``, ``d2kappa`` at arc lengths ``s``,
        the ``point`` there (..., 2), m (:meth:`position`'s, without a second look-up), and its
        parameter ``u`` and ``segment`` (:meth:`u_of_s`'s)."""
        u, seg = self.u_of_s(s)
        derivs = self._derivs(u, seg, 4)
        return {**frenet(derivs), "point": derivs[..., 0, :], "u": u, "segment": seg}

    def curvature(self, s: np.ndarray) -> np.ndarray:
        """Signed curvature (1/m, positive turning left) at arc lengths ``s``."""
        return self.frenet(s)["kappa"]

    @property
    def max_curvature(self) -> float:
        """Largest |curvature| (1/m), from 10 points per segment."""
        return float(self._segment_max_kappa.max())

    # -- sampling and cold-start search ---------------------------------------------

    def sample_count(self) -> int:
        """How many samples :attr:`samples` takes (cheap: from the length and curvature alone)."""
        spacing = min(0.1 / max(self.max_curvature, 1e-12), self.length / 200.0)
        return math.ceil(self.length / spacing) + (0 if self.closed else 1)

    @functools.cached_property
    def samples(self) -> Samples:
        """Samples evenly spaced in arc length (s, u, segment, xy), a KD-tree, and the spacing (m).

        The spacing is a tenth of the smallest radius of curvature (and at most
        1/200 of the length), so the path is nearly straight between samples,
        whatever the number of waypoints.
        """
        n = self.sample_count()
        s = np.linspace(0.0, self.length, n, endpoint=not self.closed)
        u, seg = self.u_of_s(s)
        xy = self._derivs(u, seg, 0)[..., 0, :]
        spacing = float(np.hypot(*np.diff(xy, axis=0).T).max())
        return Samples(s, u, seg, xy, spacing)

    @functools.cached_property
    def tube_radius(self) -> float:
        """Radius (m) of the tube in which every point has one closest point on the path.

        The smaller of the least radius of curvature and half the closest approach
        of two distant parts of the path (e.g. the two sides of a hairpin), the
        latter from the samples, less their spacing to stay on the safe side.
        """
        radius = 1.0 / max(self.max_curvature, 1e-12)
        samples = self.samples
        s, xy, tree, gap = samples.s, samples.xy, samples.tree, samples.max_spacing  # gap: the largest spacing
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
            return self.samples.xy
        n = max(2, math.ceil(self.length / spacing) + 1)
        return self.position(np.linspace(0.0, self.length, n, endpoint=not self.closed))

    # -- projection and the implicit functions --------------------------------------

    def project(self, y: np.ndarray, *, hint: Projection | None = None, near_s: float | None = None) -> Projection:
        """Closest point of the path to ``y`` (2,), m.

        Args:
          y: query point, m.
          hint: the previous projection of a nearby point (a vehicle's last step):
            Newton from there costs O(1). Without it (or if Newton does not converge
            inside the tube), a KD-tree search finds every nearby branch and the best wins.
          near_s: without a hint, the arc length (m) ``y`` was placed beside (a start):
            Newton from the foot there, as from a hint (cheaper than the search).
        """
        if hint is None and near_s is not None:
            u, seg = self.u_of_s(np.array(float(near_s)))
            return _projection.project_from(self, float(y[0]), float(y[1]), float(u), int(seg))
        return _projection.project(self, float(y[0]), float(y[1]), hint)

    def project_many(
        self,
        y: np.ndarray,
        *,
        hint_u: np.ndarray | None = None,
        hint_segment: np.ndarray | None = None,
        iterations: int = 2,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Batched projection of many points (vehicles) at once.

        Args:
          y: (k, 2) query points, m.
          hint_u: (k,) parameters of the previous projections; ``None`` cold-starts each.
          hint_segment: (k,) their segments (saves a binary search per query).
          iterations: Newton iterations of the warm-started batch (2 suffice for a
            vehicle's motion in one step: the error squares each time).

        Returns:
          u (k,), segment (k,), signed distance (k,) in m. Queries that did not
          converge inside the tube are re-solved with the cold search.
        """
        return _projection.project_many(self, y, hint_u, iterations, hint_segment)

    #: Names of the implicit functions :meth:`implicit` offers; subclasses may add more.
    implicit_kinds: tuple[str, ...] = ("distance",)

    def jet(
        self,
        y: np.ndarray,
        *,
        kind: str = "distance",
        hint: Projection | None = None,
        projection: Projection | None = None,
    ) -> tuple[list[float], bool, int, Projection | None]:
        """An implicit function's value and partials at ``y`` as a flat jet (the fast path).

        Args:
          hint: a nearby projection to start from.
          projection: the projection of exactly this ``y``, already computed (it is used as is).

        Returns:
          (jet, valid, segment, projection): the jet in the order of
          :mod:`paths.implicit`; whether gamma is smooth there; the segment used;
          the closest point (for the signed distance, else ``None``).
        """
        if kind == "distance":
            p = projection if projection is not None else self.project(y, hint=hint)
            _, _, dx, dy, ddx, ddy, dddx, dddy = self._eval3(p.u, p.segment)
            speed2 = dx * dx + dy * dy
            speed = math.sqrt(speed2)
            c2 = dx * ddy - dy * ddx
            kappa = c2 / (speed2 * speed)
            dkappa = ((dx * dddy - dy * dddx) * speed2 - 3.0 * c2 * (dx * ddx + dy * ddy)) / speed2**3
            d = p.distance
            valid = not p.at_end and abs(d) < self.tube_radius and abs(kappa * d) < 1.0
            return distance_jet((dx / speed, dy / speed), kappa, dkappa, d), valid, p.segment, p
        if kind not in self.implicit_kinds:
            raise ValueError(f"path {self.name!r} offers implicit functions {self.implicit_kinds}, not {kind!r}")
        jet, valid, segment = self._kind_jet(float(y[0]), float(y[1]), kind)
        return jet, valid, segment, None

    def _kind_jet(self, y1: float, y2: float, kind: str) -> tuple[list[float], bool, int]:
        """Jet of a subclass's own implicit function ``kind`` (one of ``implicit_kinds``)."""
        raise ValueError(f"path {self.name!r} has no implicit function {kind!r}")

    def symbolic_implicit(self, y1, y2):
        """A closed-form sympy implicit function of the path in the symbols ``y1, y2``, or
        ``None`` (splines have none; the Chapter 3 analysis needs one)."""
        return None

    def implicit(self, y: np.ndarray, *, kind: str = "distance", hint: Projection | None = None) -> Implicit:
        """An implicit function of the path at ``y`` (2,) with partials up to 3rd order.

        ``"distance"`` (every path): the signed distance, smooth inside the tube
        (``|d| < tube_radius``). Subclasses add exact forms such as ``"graph"``
        (``y2 - p(y1)``, graph paths) or ``"polynomial"`` (the circle's ``|y - c|^2 - R^2``).
        """
        jet, valid, segment, p = self.jet(y, kind=kind, hint=hint)
        return Implicit.from_jet(jet, valid=valid, segment=segment, projection=p)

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

"""A path's geometry and warm-started projection as compiled (numba) code.

:func:`path_data` packs a path into arrays; the ``@njit`` functions here give the numbers of
the scalar fast paths of :mod:`paths.projection` and :meth:`Path.jet` (Newton from the
previous foot point, whose very function is compiled here; the Frenet data at the foot;
the arc length), so a compiled closed loop gets the numbers the Python loop gets. The cold search
too (:func:`cold_project`, its samples searched one by one instead of by a KD-tree); only the
rare query whose refinement needs scipy's derivative-free search goes back to
:func:`paths.projection.cold_project`.

Supported: piecewise polynomials (every spline, graph spline and line), circles and the
sinusoid; :func:`path_data` names the fix for any other kind.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numba.core.options
import numpy as np
from numba.extending import register_jitable

from paths import projection
from paths.analytic import Circle, Sine
from paths.path import Path
from paths.polynomial import PolynomialPath
from tflsim.cache import lock_numba_cache

lock_numba_cache()  # every tflsim process that compiles imports this module first

POLYNOMIAL, CIRCLE, SINE = 0, 1, 2

#: numba's options for compiled code that allocates nothing: without its reference counting (its
#: private, long-standing option ``_nrt``), which would count every array argument and every view
#: (``x[i]``) at each use. Where numba lacks the option, the counting stays (the same numbers, slower).
NO_REFCOUNT = {"_nrt": False} if hasattr(numba.core.options.DefaultOptions, "_nrt") else {}
#: The options of a small helper of the loops: a function of its own that LLVM inlines into each
#: caller (``forceinline``), so numba types and lowers it once per process, not again at each call
#: site as its own inlining (``inline="always"``) does; that copying made up much of a vehicle's
#: first compile. numba's inlining stays only for the functions that take a function as an argument
#: (and the small step they call), a function argument being uncacheable.
INLINED = {"nogil": True, "forceinline": True, **NO_REFCOUNT}


class PathData(NamedTuple):
    """A path as arrays for compiled code.

    Attributes:
      kind: ``POLYNOMIAL``, ``CIRCLE`` or ``SINE``.
      params: circle (cx, cy, R, direction, start_angle); sine (amplitude, w); else empty.
      breaks: (segments + 1,) segment ends in ``u``.
      coefficients: (segments, degree + 1, 2) power-basis pieces, highest first (polynomials).
      table_u, table_s: (k + 1,) the arc-length table's parameters and arc lengths (m).
      cheb: (k, m) Chebyshev series of s on each table interval.
      segment_table: (segments + 1,) the table interval each segment starts in (a start for the search).
      table_segment: (k,) the segment each table interval lies in.
      sample_u, sample_xy: (k,) and (k, 2) the cold search's samples (:attr:`Path.samples`), m.
      closed: 1 for a loop. period: of ``u``. length: m. tube_radius: m. max_spacing: between
        neighbouring samples, m.
    """

    kind: int
    params: np.ndarray
    breaks: np.ndarray
    coefficients: np.ndarray
    table_u: np.ndarray
    table_s: np.ndarray
    cheb: np.ndarray
    segment_table: np.ndarray
    table_segment: np.ndarray
    sample_u: np.ndarray
    sample_xy: np.ndarray
    closed: int
    period: float
    length: float
    tube_radius: float
    max_spacing: float


def path_data(path: Path) -> PathData:
    """Pack ``path`` for compiled code.

    Raises:
      TypeError: a path kind with no compiled geometry (use the Python loop for it).
    """
    params, coefficients = np.zeros(0), np.zeros((1, 1, 2))
    if isinstance(path, PolynomialPath):
        kind, coefficients = POLYNOMIAL, np.ascontiguousarray(path.coefficients)
    elif isinstance(path, Circle):
        kind = CIRCLE
        params = np.array([path.center[0], path.center[1], path.radius, path.direction, path.start_angle])
    elif isinstance(path, Sine):
        kind, params = SINE, np.array([path.amplitude, path.w])
    else:
        raise TypeError(
            f"path {path.name!r} ({type(path).__name__}) has no compiled geometry; "
            "run it with tflsim.runs.simulation.simulate, or fit it as a spline (paths.fitting)"
        )
    table, samples = path.arc_length_table, path.samples
    return PathData(
        kind,
        params,
        np.ascontiguousarray(path.breaks, dtype=float),
        coefficients,
        np.ascontiguousarray(table.u),
        np.ascontiguousarray(table.s),
        np.ascontiguousarray(table.chebyshev),
        np.searchsorted(table.u, path.breaks).astype(np.int64),
        np.ascontiguousarray(table.segment, dtype=np.int64),
        np.ascontiguousarray(samples.u, dtype=float),
        np.ascontiguousarray(samples.xy, dtype=float),
        int(path.closed),
        float(path.period),
        float(path.length),
        float(path.tube_radius),
        float(samples.max_spacing),
    )


@numba.njit(cache=True, **INLINED)
def _polynomial2(p, u, seg):
    # Indexed in place: a view (p.coefficients[seg]) would cost its reference counting.
    c = p.coefficients
    t = u - p.breaks[seg]
    px, py = c[seg, 0, 0], c[seg, 0, 1]
    dx = dy = ddx = ddy = 0.0
    for j in range(1, c.shape[1]):
        ddx = ddx * t + dx
        ddy = ddy * t + dy
        dx = dx * t + px
        dy = dy * t + py
        px = px * t + c[seg, j, 0]
        py = py * t + c[seg, j, 1]
    return px, py, dx, dy, 2.0 * ddx, 2.0 * ddy


@numba.njit(cache=True, **INLINED)
def _circle2(p, u, seg):
    r = p.params[2]
    w = p.params[3] / r
    angle = p.params[4] + w * u
    c, s = math.cos(angle), math.sin(angle)
    return p.params[0] + r * c, p.params[1] + r * s, -r * w * s, r * w * c, -r * w * w * c, -r * w * w * s


@numba.njit(cache=True, **INLINED)
def _sine2(p, u, seg):
    a, w = p.params[0], p.params[1]
    c, s = math.cos(u / w), math.sin(u / w)
    return u, a * c, 1.0, -a / w * s, 0.0, -a / (w * w) * c


@numba.njit(cache=True, **INLINED)
def eval2(p, u, seg):
    """(x, y, x', y', x'', y'') at ``u`` in ``seg``: the paths' :meth:`Path.eval2`."""
    if p.kind == POLYNOMIAL:
        return _polynomial2(p, u, seg)
    if p.kind == CIRCLE:
        return _circle2(p, u, seg)
    return _sine2(p, u, seg)


@numba.njit(cache=True, **INLINED)
def eval3(p, u, seg):
    """(x', y', x'', y'', x''', y''') at ``u`` in ``seg``: the derivatives of the paths' ``_eval3``."""
    if p.kind == POLYNOMIAL:
        c = p.coefficients  # indexed in place, as in eval2
        t = u - p.breaks[seg]
        px = py = dx = dy = ddx = ddy = dddx = dddy = 0.0
        for j in range(c.shape[1]):
            dddx, dddy = dddx * t + ddx, dddy * t + ddy
            ddx, ddy = ddx * t + dx, ddy * t + dy
            dx, dy = dx * t + px, dy * t + py
            px, py = px * t + c[seg, j, 0], py * t + c[seg, j, 1]
        return dx, dy, 2.0 * ddx, 2.0 * ddy, 6.0 * dddx, 6.0 * dddy
    _, _, dx, dy, ddx, ddy = eval2(p, u, seg)
    if p.kind == CIRCLE:
        w2 = (p.params[3] / p.params[2]) ** 2
        return dx, dy, ddx, ddy, -w2 * dx, -w2 * dy
    a, w = p.params[0], p.params[1]
    return dx, dy, ddx, ddy, 0.0, a / w**3 * math.sin(u / w)


# Functions holding code of paths/projection.py are not cached here: numba's cache would not notice
# that file change. They are compiled into the generated modules' kernels, whose key covers it
# (tflsim.kernels.source.generated); called from Python (tests) they compile afresh. The two that
# take a function as an argument are inlined by numba (a function argument is not cacheable).
_newton_steps = numba.njit(nogil=True, inline="always")(projection.newton_steps)
_beyond = numba.njit(**INLINED)(projection.beyond)
_signed_distance = numba.njit(**INLINED)(projection.signed_distance)
travelled = numba.njit(**INLINED)(projection.travelled)
_bracketed_steps = numba.njit(nogil=True, inline="always")(projection.bracketed_steps)
# What bracketed_steps calls, compiled where it is compiled (inlined: distance_slope takes a function).
# canonical not inlined in numba IR: its inlining warns of the branches that reassign u and seg.
register_jitable(projection.canonical)
register_jitable(inline="always")(projection.sample_bracket)
register_jitable(inline="always")(projection.distance_slope)


@numba.njit(cache=True, **INLINED)
def segment_of(breaks, u):
    """The segment holding ``u``: ``bisect_right(breaks, u) - 1``, clamped to the segments."""
    lo, hi = 0, len(breaks)
    while lo < hi:
        mid = (lo + hi) // 2
        if u < breaks[mid]:
            hi = mid
        else:
            lo = mid + 1
    return min(max(lo - 1, 0), len(breaks) - 2)


@numba.njit(nogil=True, cache=True)
def eval2_at(p, u):
    """:meth:`Path.eval2_at`: :func:`eval2` at any ``u`` (wrapped on a loop), finding its segment."""
    if p.closed:
        u = p.breaks[0] + (u - p.breaks[0]) % p.period
    return eval2(p, u, segment_of(p.breaks, u))


@numba.njit(**INLINED)  # not cached: see _newton_steps
def _bracketed_at(p, y1, y2, lo, hi, u):
    # bracketed_steps inlined by numba here (it takes a function), not into cold_project, whose
    # compile grows with the code numba copies into it.
    return _bracketed_steps(eval2_at, p, y1, y2, lo, hi, u)


@numba.njit(nogil=True, **NO_REFCOUNT)  # not cached: see _newton_steps; rare, so a call
def cold_project(p, y1, y2):
    """:func:`paths.projection.cold_project` (the same numbers): (u, segment, signed distance,
    at_end, found). The samples near ``(y1, y2)`` are found by looking at each (a few thousand
    on the named paths) where Python asks a KD-tree. Not found (nothing changed) where a
    start's refinement needs the derivative-free search: rare; the caller runs the Python one."""
    xy, sample_u = p.sample_xy, p.sample_u
    count = xy.shape[0]
    nearest2 = math.inf
    for k in range(count):
        ex, ey = xy[k, 0] - y1, xy[k, 1] - y2
        nearest2 = min(nearest2, ex * ex + ey * ey)
    radius = math.sqrt(nearest2) + p.max_spacing + 1e-9
    within = radius * radius
    best_u, best2, started = 0.0, math.inf, False
    k = 0
    while k < count:  # runs of consecutive samples within the radius: the branches near y
        if (xy[k, 0] - y1) ** 2 + (xy[k, 1] - y2) ** 2 > within:
            k += 1
            continue
        last = k
        while last + 1 < count and (xy[last + 1, 0] - y1) ** 2 + (xy[last + 1, 1] - y2) ** 2 <= within:
            last += 1
        for i in range(k, last + 1):  # every local minimum of the sampled distance in the run
            d2 = (xy[i, 0] - y1) ** 2 + (xy[i, 1] - y2) ** 2
            if i > k and not d2 <= (xy[i - 1, 0] - y1) ** 2 + (xy[i - 1, 1] - y2) ** 2:
                continue
            if i < last and not d2 <= (xy[i + 1, 0] - y1) ** 2 + (xy[i + 1, 1] - y2) ** 2:
                continue
            # A loop's first and last samples are neighbours too: a run through the seam is one.
            wrapped = count - 1 if i == 0 else 0 if i == count - 1 else -1
            if p.closed and wrapped >= 0:
                d2_wrapped = (xy[wrapped, 0] - y1) ** 2 + (xy[wrapped, 1] - y2) ** 2
                if d2_wrapped <= within and not d2 <= d2_wrapped:
                    continue
            lo, hi = projection.sample_bracket(sample_u, i, p.closed, p.period)
            u, dist2, _, _, settled = _bracketed_at(p, y1, y2, lo, hi, sample_u[i])
            if not settled:
                return 0.0, 0, math.nan, False, False
            if not started or dist2 < best2:
                best_u, best2, started = u, dist2, True
        k = last + 1
    u = best_u if p.closed else min(max(best_u, p.breaks[0]), p.breaks[-1])
    at_end = False
    if not p.closed:
        # Within rounding of an end, the end it is (and the distance is |y - end|).
        tolerance = 1e-12 * p.period
        for end in (p.breaks[0], p.breaks[-1]):
            if abs(u - end) <= tolerance:
                u, at_end = end, True
    u, seg = projection.canonical(p.breaks, p.closed, p.period, u, segment_of(p.breaks, u))
    x, yy, dx, dy, _, _ = eval2(p, u, seg)
    at_end = at_end and _beyond(y1, y2, x, yy, dx, dy)
    return u, seg, _signed_distance(y1, y2, x, yy, dx, dy, at_end), at_end, True


@numba.njit(**INLINED)  # not cached: see _newton_steps
def newton(p, y1, y2, u, seg):
    """:func:`paths.projection.newton`: (u, segment, signed distance, at_end, converged)."""
    # One loop, the kind's branch inside it (in eval2): numba inlines the loop here, and its compile
    # grows with the code (one loop per kind tripled it); the branch never changes within the loop
    # and costs nothing measurable.
    u, seg, at_end, converged, x, yy, dx, dy = _newton_steps(eval2, p, p.breaks, p.closed, p.period, y1, y2, u, seg)
    at_end = at_end and _beyond(y1, y2, x, yy, dx, dy)
    return u, seg, _signed_distance(y1, y2, x, yy, dx, dy, at_end), at_end, converged


@numba.njit(cache=True, **INLINED)
def interval_of(table, value):
    """``j`` of the interval ``table[j] <= value < table[j + 1]`` of the increasing, near-uniform
    ``table`` (clamped to the first and last), as ``searchsorted(side="right") - 1``: from the
    interval a uniform table would hold, moved to the right one (a binary search over a table of
    thousands mispredicts ~log2(k) times; a walk far from uniform would cost more)."""
    last = len(table) - 2
    guess = (value - table[0]) * (last + 1) / (table[last + 1] - table[0])
    j = min(max(int(guess), 0), last) if math.isfinite(guess) else 0
    while j > 0 and table[j] > value:
        j -= 1
    while j < last and table[j + 1] <= value:
        j += 1
    return j


@numba.njit(cache=True, **INLINED)
def s_at(p, u, seg):
    """:meth:`Path.s_at`: arc length (m) at ``u`` in segment ``seg``, in [0, length) on a closed path."""
    table = p.table_u
    # The table's interval from the segment's first, walked to (searchsorted(side="right") - 1,
    # clamped): a segment holds a few intervals, fewer steps than a binary search over the whole
    # table.
    last = len(table) - 2
    j = min(max(p.segment_table[seg], 0), last)
    while j < last and table[j + 1] <= u:
        j += 1
    while j > 0 and table[j] > u:
        j -= 1
    s = arc_in_table(p, u, j)
    return s - p.length if p.closed and s >= p.length else s


@numba.njit(cache=True, **INLINED)
def arc_in_table(p, u, j):
    """:meth:`Path._s_in_table`: arc length (m) at ``u`` in table interval ``j`` (Clenshaw on its
    Chebyshev series)."""
    table = p.table_u
    z = 2.0 * (u - table[j]) / (table[j + 1] - table[j]) - 1.0
    c = p.cheb  # indexed in place, as in eval2
    b1 = b2 = 0.0
    for k in range(c.shape[1] - 1, 0, -1):
        b1, b2 = 2.0 * z * b1 - b2 + c[j, k], b1
    return p.table_s[j] + z * b1 - b2 + c[j, 0]


@numba.njit(nogil=True, cache=True)
def u_at(p, s):
    """:meth:`Path.u_of_s` at one arc length ``s`` (m), wrapped on a loop: (parameter, segment), as
    its one-value route (Newton on the table's arc length from the linear guess)."""
    s = s % p.length if p.closed else min(max(s, 0.0), p.length)
    j = interval_of(p.table_s, s)
    start, stop = p.table_u[j], p.table_u[j + 1]
    seg = p.table_segment[j]
    u = start + (s - p.table_s[j]) / (p.table_s[j + 1] - p.table_s[j]) * (stop - start)
    for _ in range(8):
        residual = arc_in_table(p, u, j) - s
        _, _, dx, dy, _, _ = eval2(p, u, seg)
        u = min(max(u - residual / math.hypot(dx, dy), start), stop)
        if abs(residual) < 1e-12 * max(1.0, p.length):
            break
    return u, seg


#: Columns of :func:`frames_at`'s rows.
FRAME_U, FRAME_SEGMENT, FRAME_X, FRAME_Y, FRAME_TX, FRAME_TY, FRAME_KAPPA = range(7)


@numba.njit(nogil=True, cache=True)
def frames_at(p, s, out):
    """:meth:`Path.frenet`'s ``u``, ``segment``, ``point``, ``T`` and ``kappa`` at arc lengths ``s``
    (k,), m, into ``out`` (k, 7) (columns ``FRAME_*``), to ~1e-12 of Python's (starts)."""
    for i in range(len(s)):
        u, seg = u_at(p, s[i])
        x, y, dx, dy, ddx, ddy = eval2(p, u, seg)
        speed2 = dx * dx + dy * dy
        speed = math.sqrt(speed2)
        out[i, FRAME_U], out[i, FRAME_SEGMENT], out[i, FRAME_X], out[i, FRAME_Y] = u, seg, x, y
        out[i, FRAME_TX], out[i, FRAME_TY] = dx / speed, dy / speed
        out[i, FRAME_KAPPA] = (dx * ddy - dy * ddx) / (speed2 * speed)


#: Columns of :func:`project_from_many`'s rows.
FOOT_U, FOOT_SEGMENT, FOOT_DISTANCE, FOOT_AT_END, FOOT_S, FOOT_FOUND = range(6)


@numba.njit(nogil=True, **NO_REFCOUNT)  # not cached: see _newton_steps; once a reset, so a call
def project_from_many(p, y, u0, seg0, out):
    """:func:`paths.projection.project_from` of points ``y`` (k, 2), m, from feet ``(u0, seg0)``
    (k,): Newton, else the cold search (at once where ``seg0[i] < 0``: no foot to start from); into
    ``out`` (k, 6) (columns ``FOOT_*``; at_end and found as 1/0). Not found: the cold search needs
    its Python part (the caller runs it)."""
    for i in range(y.shape[0]):
        y1, y2 = y[i, 0], y[i, 1]
        converged, at_end, d = False, False, math.inf
        if seg0[i] >= 0:
            u, seg, d, at_end, converged = newton(p, y1, y2, u0[i], seg0[i])
        found = True
        if not (converged and not at_end and abs(d) < p.tube_radius):
            u, seg, d, at_end, found = cold_project(p, y1, y2)
        out[i, FOOT_U], out[i, FOOT_SEGMENT], out[i, FOOT_DISTANCE] = u, seg, d
        out[i, FOOT_AT_END], out[i, FOOT_FOUND] = 1.0 if at_end else 0.0, 1.0 if found else 0.0
        out[i, FOOT_S] = s_at(p, u, seg) if found else math.nan


@numba.njit(cache=True, **INLINED)
def second_order_jet(dx, dy, ddx, ddy, d, jet):
    """The first six entries of :func:`distance_jet` (the partials to second order) at a foot whose
    first and second derivatives are ``(dx, dy, ddx, ddy)``, at distance ``d``: fills ``jet[:6]`` and
    returns (curvature (1/m), 1 - curvature d, its ratio q, the unit tangent tx, ty, |r'|^2, r' x r'')."""
    speed2 = dx * dx + dy * dy
    speed = math.sqrt(speed2)
    c2 = dx * ddy - dy * ddx
    kappa = c2 / (speed2 * speed)
    tx, ty = dx / speed, dy / speed
    nx, ny = -ty, tx
    c = 1.0 - kappa * d
    q = kappa / c
    jet[0], jet[1], jet[2] = d, nx, ny
    jet[3], jet[4], jet[5] = -q * tx * tx, -q * tx * ty, -q * ty * ty
    return kappa, c, q, tx, ty, speed2, c2


@numba.njit(cache=True, **INLINED)
def distance_jet(p, u, seg, d, jet):
    """:meth:`Path.jet` (signed distance) at a foot ``(u, seg)`` at distance ``d``: fills ``jet`` (10,)
    and returns the curvature there (1/m)."""
    dx, dy, ddx, ddy, dddx, dddy = eval3(p, u, seg)
    kappa, c, q, tx, ty, speed2, c2 = second_order_jet(dx, dy, ddx, ddy, d, jet)
    # Products for the powers: numba's pow is much slower than a multiply (results agree to 1e-16).
    dkappa = ((dx * dddy - dy * dddx) * speed2 - 3.0 * c2 * (dx * ddx + dy * ddy)) / (speed2 * speed2 * speed2)
    nx, ny = -ty, tx
    a = dkappa / (c * c * c)
    b = kappa * kappa / (c * c)
    gq0, gq1 = a * tx + b * nx, a * ty + b * ny
    w = q * kappa / c
    # THIRD_INDEX = (0,0,0), (0,0,1), (0,1,1), (1,1,1) of paths.implicit
    jet[6] = -gq0 * tx * tx - w * (nx * tx + tx * nx) * tx
    jet[7] = -gq1 * tx * tx - w * (nx * tx + tx * nx) * ty
    jet[8] = -gq1 * tx * ty - w * (nx * ty + tx * ny) * ty
    jet[9] = -gq1 * ty * ty - w * (ny * ty + ty * ny) * ty
    return kappa

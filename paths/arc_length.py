"""Arc length of a plane curve parametrised segment-wise by ``u``: a table of ``s`` built once
(adaptive Gauss-Legendre, then a Chebyshev series per interval) and the look-ups ``s(u)`` and
``u(s)`` in O(1) on it, vectorised and for one value in Python floats."""

from __future__ import annotations

import bisect
import math
from typing import NamedTuple

import numpy as np

#: Up to this many values, the vectorised look-ups go value by value in Python floats (the same
#: numbers as one value's): numpy's cost per operation hardly depends on the size, and an
#: arc-length inversion takes some 250 of them, more than a few values cost one by one.
FEW_VALUES = 16
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(10)
_CHEB_POINTS = 16
_CHEB_NODES = np.cos(np.pi * (np.arange(_CHEB_POINTS) + 0.5) / _CHEB_POINTS)
_CHEB_FROM_VALUES = np.linalg.inv(np.polynomial.chebyshev.chebvander(_CHEB_NODES, _CHEB_POINTS - 1))


class ArcLengthTable(NamedTuple):
    """A path's arc-length table: intervals of ``u``, each lying in one segment, with ``s`` on
    each as a Chebyshev series (what compiled code needs to look arc lengths up as Python does).

    Attributes:
      u, s: (k + 1,) the intervals' ends in ``u`` and the arc length (m) there.
      chebyshev: (k, m) series of ``s`` on each interval in z in [-1, 1], relative to ``s[j]``.
      segment: (k,) the segment each interval lies in.
    """

    u: np.ndarray
    s: np.ndarray
    chebyshev: np.ndarray
    segment: np.ndarray


class ArcLength:
    """Arc length for :class:`paths.path.Path`, its one user: the path supplies ``breaks``,
    ``closed``, ``name``, ``_derivs``, ``eval2``, ``wrap_u`` and ``_last_u_at``, and calls
    :meth:`_build_arc_length_table` once; this sets ``length``, the table and the largest
    |curvature| of each segment (``_segment_max_kappa``).
    """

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
        self._build_chebyshev_arc_length(a, b, seg)

    def _build_chebyshev_arc_length(self, a: np.ndarray, b: np.ndarray, seg: np.ndarray) -> None:
        """s on each table interval as a Chebyshev series in z in [-1, 1]: the integral of
        the speed's interpolant at 16 Chebyshev points, for O(1) look-ups."""
        half = 0.5 * (b - a)
        nodes = a[:, None] + half[:, None] * (1.0 + _CHEB_NODES)
        d = self._derivs(nodes, np.broadcast_to(seg[:, None], nodes.shape), 1)
        speed_series = np.hypot(d[..., 1, 0], d[..., 1, 1]) @ _CHEB_FROM_VALUES.T
        self._cheb = np.polynomial.chebyshev.chebint(speed_series, lbnd=-1, axis=1) * half[:, None]
        self._cheb_lists = self._cheb.tolist()
        self._table_u_list = self._table_u.tolist()
        self._table_s_list = self._table_s.tolist()

    @property
    def arc_length_table(self) -> ArcLengthTable:
        """The arc-length table the look-ups in ``s`` use (the arrays themselves, not copies)."""
        return ArcLengthTable(self._table_u, self._table_s, self._cheb, self._table_seg)

    def _s_of_u(self, u: np.ndarray) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        j = np.clip(np.searchsorted(self._table_u, u, side="right") - 1, 0, len(self._table_seg) - 1)
        a, b = self._table_u[j], self._table_u[j + 1]
        z = 2.0 * (u - a) / (b - a) - 1.0
        c = self._cheb[j]
        b1 = np.zeros_like(z)
        b2 = np.zeros_like(z)
        for k in range(c.shape[-1] - 1, 0, -1):  # Clenshaw's recurrence
            b1, b2 = 2.0 * z * b1 - b2 + c[..., k], b1
        return self._table_s[j] + z * b1 - b2 + c[..., 0]

    def s_of_u(self, u: np.ndarray) -> np.ndarray:
        """Arc length (m) at parameter values ``u`` (...)."""
        return self._s_of_u(self.wrap_u(np.asarray(u, dtype=float)))

    def s_at(self, u: float, segment: int | None = None) -> float:
        """Arc length (m) at one parameter value, in O(1): in [0, length) on a closed path."""
        table = self._table_u_list
        j = min(max(bisect.bisect_right(table, u) - 1, 0), len(table) - 2)
        s = self._s_in_table(u, j)
        return s - self.length if self.closed and s >= self.length else s

    def u_of_s(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Parameter and segment at arc lengths ``s`` (...), wrapped on closed paths."""
        s = np.asarray(s, dtype=float)
        if s.ndim == 0:  # one value: Python floats, no array overhead (a controller's query)
            u, seg = self._u_at(float(s))
            return np.array(u), np.array(seg)
        if s.size <= FEW_VALUES:  # the one-value route each: the same numbers, no array overhead
            found = [self._u_at_uncached(value) for value in s.reshape(-1).tolist()]
            u = np.array([f[0] for f in found], dtype=float).reshape(s.shape)
            return u, np.array([f[1] for f in found], dtype=np.int64).reshape(s.shape)
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        j = np.clip(np.searchsorted(self._table_s, s, side="right") - 1, 0, len(self._table_seg) - 1)
        start, stop = self._table_u[j], self._table_u[j + 1]
        seg = self._table_seg[j]
        u = start + (s - self._table_s[j]) / (self._table_s[j + 1] - self._table_s[j]) * (stop - start)
        for _ in range(8):  # Newton on s(u) = s; ds/du = speed; quadratic from the linear guess
            d = self._derivs(u, seg, 1)
            speed = np.hypot(d[..., 1, 0], d[..., 1, 1])
            residual = self._s_of_u(u) - s
            u = np.clip(u - residual / speed, start, stop)
            if np.all(np.abs(residual) < 1e-12 * max(1.0, self.length)):
                break
        return u, seg

    def _u_at(self, s: float) -> tuple[float, int]:
        """:meth:`u_of_s` for one arc length; the last one is remembered: a start looks its arc
        length up twice in a row (:meth:`frenet` to place the vehicle, :meth:`project` to project
        it)."""
        last = self._last_u_at  # one read: another thread may replace it
        if last[0] == s:
            return last[1]
        found = self._u_at_uncached(s)
        self._last_u_at = (s, found)
        return found

    def _u_at_uncached(self, s: float) -> tuple[float, int]:
        s = s % self.length if self.closed else min(max(s, 0.0), self.length)
        table_s = self._table_s_list
        j = min(max(bisect.bisect_right(table_s, s) - 1, 0), len(table_s) - 2)
        start, stop = self._table_u_list[j], self._table_u_list[j + 1]
        seg = int(self._table_seg[j])
        u = start + (s - table_s[j]) / (table_s[j + 1] - table_s[j]) * (stop - start)
        for _ in range(8):
            residual = self._s_in_table(u, j) - s
            _, _, dx, dy, _, _ = self.eval2(u, seg)
            u = min(max(u - residual / math.hypot(dx, dy), start), stop)
            if abs(residual) < 1e-12 * max(1.0, self.length):
                break
        return u, seg

    def _s_in_table(self, u: float, j: int) -> float:
        """Arc length at ``u`` within table interval ``j`` (Clenshaw on its Chebyshev series)."""
        table = self._table_u_list
        z = 2.0 * (u - table[j]) / (table[j + 1] - table[j]) - 1.0
        c = self._cheb_lists[j]
        b1 = b2 = 0.0
        for k in range(len(c) - 1, 0, -1):
            b1, b2 = 2.0 * z * b1 - b2 + c[k], b1
        return self._table_s_list[j] + z * b1 - b2 + c[0]

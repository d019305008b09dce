"""Paths made of polynomial pieces: straight lines, parametric splines and the thesis's graph splines."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from paths.arc_length import FEW_VALUES
from paths.path import Path

if TYPE_CHECKING:  # scipy is imported where it is used, not by every path
    from scipy.interpolate import BSpline


class PolynomialPath(Path):
    """A piecewise-polynomial curve ``r(u)``, one polynomial per segment.

    Args:
      breaks: (n + 1,) increasing segment ends in the parameter ``u``.
      coefficients: (n, k + 1, 2) power-basis coefficients per segment, highest
        power first, in the local variable ``u - breaks[i]`` (scipy ``PPoly`` order).
      closed: whether the curve is a loop (``r`` at the last break equals ``r`` at the first).
      name: label.
      tube_radius: m, when it is already known (a fit kept in the cache); otherwise it is
        computed from the samples when first asked for (:attr:`Path.tube_radius`).
    """

    def __init__(
        self,
        breaks: np.ndarray,
        coefficients: np.ndarray,
        *,
        closed: bool,
        name: str,
        tube_radius: float | None = None,
    ) -> None:
        coefficients = np.asarray(coefficients, dtype=float)
        if coefficients.ndim != 3 or coefficients.shape[0] != len(breaks) - 1 or coefficients.shape[2] != 2:
            raise ValueError("coefficients must have shape (segments, degree + 1, 2)")
        self.degree = coefficients.shape[1] - 1
        # Derivative tables for orders 0..4, each (n, k + 1, 2), zero-padded on the left so
        # that entry j always multiplies t^(k - j).
        tables = [coefficients]
        powers = np.arange(self.degree, -1, -1, dtype=float)
        for _ in range(4):
            shifted = np.zeros_like(coefficients)
            shifted[:, 1:, :] = tables[-1][:, :-1, :] * powers[:-1, None]
            tables.append(shifted)
        self._tables = np.stack(tables)  # (5, n, k + 1, 2)
        self._pairs = [tuple(zip(c[:, 0].tolist(), c[:, 1].tolist())) for c in coefficients]
        self._powers = powers[:-1].tolist()
        self.coefficients = coefficients
        super().__init__(breaks=breaks, closed=closed, name=name)
        if tube_radius is not None:  # known (a fit kept in the cache): not searched for again
            self.__dict__["tube_radius"] = float(tube_radius)

    def _derivs(self, u: np.ndarray, segment: np.ndarray, order: int) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        segment = np.asarray(segment)
        if u.ndim == 0 and segment.ndim == 0:  # one point (a start): Python floats, no array overhead
            return np.array(self._derivs_at(float(u), int(segment), order))
        if u.size <= FEW_VALUES and u.shape == segment.shape:  # a few starts: the same, point by point
            pairs = zip(u.reshape(-1).tolist(), segment.reshape(-1).tolist())
            points = [self._derivs_at(a, b, order) for a, b in pairs]
            return np.array(points, dtype=float).reshape(*u.shape, order + 1, 2)
        t = (u - self.breaks[segment])[..., None]
        out = np.empty((*u.shape, order + 1, 2))
        for m in range(order + 1):
            c = self._tables[m][segment]  # (..., k + 1, 2)
            acc = c[..., 0, :]
            for j in range(1, self.degree + 1):
                acc = acc * t + c[..., j, :]
            out[..., m, :] = acc
        return out

    def _derivs_at(self, u: float, segment: int, order: int) -> list[list[float]]:
        """:meth:`_derivs` at one point, (order + 1) x 2, with the same operations in the same
        order (the same numbers, bit for bit): each order's coefficients are the previous order's
        shifted by one and scaled by the powers, as in the tables."""
        t = u - self.breaks_list[segment]
        coefficients = [list(pair) for pair in self._pairs[segment]]
        out = []
        for m in range(order + 1):
            if m:
                coefficients = [[0.0, 0.0]] + [
                    [a * power, b * power] for (a, b), power in zip(coefficients[:-1], self._powers)
                ]
            x, y = coefficients[0]
            for a, b in coefficients[1:]:
                x, y = x * t + a, y * t + b
            out.append([x, y])
        return out

    def eval2_many(self, u: np.ndarray, segment: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = self.coefficients[segment]  # (k, degree + 1, 2): one gather for all three
        t = (u - self.breaks[segment])[:, None]
        p = c[:, 0, :]
        d1 = np.zeros_like(p)
        d2 = np.zeros_like(p)
        for j in range(1, self.degree + 1):
            d2 = d2 * t + d1
            d1 = d1 * t + p
            p = p * t + c[:, j, :]
        return p, d1, 2.0 * d2

    def _eval3(self, u: float, segment: int) -> tuple[float, ...]:
        t = u - self.breaks_list[segment]
        px = py = dx = dy = ddx = ddy = dddx = dddy = 0.0
        for a, b in self._pairs[segment]:  # Horner, carrying three derivatives
            dddx, dddy = dddx * t + ddx, dddy * t + ddy
            ddx, ddy = ddx * t + dx, ddy * t + dy
            dx, dy = dx * t + px, dy * t + py
            px, py = px * t + a, py * t + b
        return px, py, dx, dy, 2.0 * ddx, 2.0 * ddy, 6.0 * dddx, 6.0 * dddy

    def eval2(self, u: float, segment: int) -> tuple[float, float, float, float, float, float]:
        t = u - self.breaks_list[segment]
        pairs = iter(self._pairs[segment])
        px, py = next(pairs)
        dx = dy = ddx = ddy = 0.0
        for a, b in pairs:
            ddx = ddx * t + dx
            ddy = ddy * t + dy
            dx = dx * t + px
            dy = dy * t + py
            px = px * t + a
            py = py * t + b
        return px, py, dx, dy, 2.0 * ddx, 2.0 * ddy


def from_bspline(spline: BSpline, *, closed: bool, name: str, start: float, stop: float) -> PolynomialPath:
    """A :class:`PolynomialPath` from a 2-D scipy ``BSpline`` restricted to ``[start, stop]``."""
    breaks, coefficients = polynomial_pieces(spline, start=start, stop=stop)
    return PolynomialPath(breaks, coefficients, closed=closed, name=name)


def polynomial_pieces(spline: BSpline, *, start: float, stop: float) -> tuple[np.ndarray, np.ndarray]:
    """A 2-D scipy ``BSpline`` restricted to ``[start, stop]`` as piecewise polynomials: breaks
    (m + 1,) and coefficients (m, degree + 1, 2), highest power first (:class:`PolynomialPath`'s)."""
    from scipy.interpolate import BSpline, PPoly

    pieces = [PPoly.from_spline(BSpline(spline.t, spline.c[:, j], spline.k)) for j in range(2)]
    x = pieces[0].x
    keep = (x[:-1] >= start - 1e-12) & (x[1:] <= stop + 1e-12) & (np.diff(x) > 1e-12 * max(1.0, stop - start))
    breaks = np.append(x[:-1][keep], x[1:][keep][-1])
    coefficients = np.stack([p.c[:, keep].T for p in pieces], axis=-1)
    return breaks, coefficients


def line(start: tuple[float, float], heading: float, length: float, *, name: str = "line") -> PolynomialPath:
    """A straight segment from ``start`` (m) along ``heading`` (rad), ``length`` m, parametrised by arc length."""
    if not length > 0:
        raise ValueError(f"line length must be positive, got {length!r} m")
    direction = np.array([np.cos(heading), np.sin(heading)])
    coefficients = np.stack([direction, np.asarray(start, dtype=float)])[None]
    return PolynomialPath(np.array([0.0, float(length)]), coefficients, closed=False, name=name)

"""Paths with closed-form geometry: the circle and the trailer's sinusoid."""

from __future__ import annotations

import math

import numpy as np

from paths.implicit import graph_jet
from paths.path import Path


class Circle(Path):
    """A circle of ``radius`` m about ``center``, counter-clockwise unless ``clockwise``.

    Parametrised by arc length from the point at angle ``start_angle`` (rad).
    Implicit functions: ``"distance"`` (= R - |y - c| counter-clockwise) and
    ``"polynomial"``, the thesis's ``|y - c|^2 - R^2`` (Section 4.1.1).
    """

    implicit_kinds = ("distance", "polynomial")

    def __init__(
        self,
        radius: float,
        *,
        center: tuple[float, float] = (0.0, 0.0),
        clockwise: bool = False,
        start_angle: float = 0.0,
        name: str = "circle",
    ) -> None:
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"circle radius must be a positive number of metres, got {radius!r}")
        self.radius = float(radius)
        self.center = (float(center[0]), float(center[1]))
        self.direction = -1.0 if clockwise else 1.0
        self.start_angle = float(start_angle)
        super().__init__(breaks=np.array([0.0, 2 * math.pi * self.radius]), closed=True, name=name)

    def _derivs(self, u: np.ndarray, segment: np.ndarray, order: int) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        w = self.direction / self.radius
        angle = self.start_angle + w * u
        c, s = np.cos(angle), np.sin(angle)
        out = np.empty((*u.shape, order + 1, 2))
        out[..., 0, 0] = self.center[0] + self.radius * c
        out[..., 0, 1] = self.center[1] + self.radius * s
        # d^m/du^m of R (cos, sin)(a + w u) = R w^m (cos, sin)(a + w u + m pi / 2)
        for m in range(1, order + 1):
            scale = self.radius * w**m
            out[..., m, 0] = scale * np.cos(angle + m * math.pi / 2)
            out[..., m, 1] = scale * np.sin(angle + m * math.pi / 2)
        return out

    def eval2(self, u: float, segment: int) -> tuple[float, float, float, float, float, float]:
        w = self.direction / self.radius
        angle = self.start_angle + w * u
        c, s = math.cos(angle), math.sin(angle)
        r = self.radius
        return (
            self.center[0] + r * c,
            self.center[1] + r * s,
            -r * w * s,
            r * w * c,
            -r * w * w * c,
            -r * w * w * s,
        )

    def _eval3(self, u: float, segment: int) -> tuple[float, ...]:
        x, y, dx, dy, ddx, ddy = self.eval2(u, segment)
        w2 = (self.direction / self.radius) ** 2
        return x, y, dx, dy, ddx, ddy, -w2 * dx, -w2 * dy

    def symbolic_implicit(self, y1, y2):
        """The thesis's ``|y - c|^2 - R^2`` (Section 4.1.1)."""
        return (y1 - self.center[0]) ** 2 + (y2 - self.center[1]) ** 2 - self.radius**2

    def _kind_jet(self, y1: float, y2: float, kind: str) -> tuple[list[float], bool, int]:
        ex, ey = y1 - self.center[0], y2 - self.center[1]
        return [ex * ex + ey * ey - self.radius**2, 2.0 * ex, 2.0 * ey, 2.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0], True, 0


class Sine(Path):
    """The graph ``y2 = amplitude * cos(y1 / w)`` for ``y1`` in ``[x_start, x_end]``, travelled in +y1.

    The thesis's 1-trailer path (Section 4.4.1) has ``amplitude = w = 100`` m.
    Implicit functions: ``"distance"`` and ``"graph"``, ``y2 - amplitude cos(y1 / w)``.
    """

    implicit_kinds = ("distance", "graph")

    def __init__(
        self,
        amplitude: float,
        w: float,
        *,
        x_start: float = 0.0,
        x_end: float | None = None,
        name: str = "sine",
    ) -> None:
        if not (math.isfinite(amplitude) and math.isfinite(w) and w > 0):
            raise ValueError(f"sine needs a finite amplitude and w > 0, got amplitude={amplitude!r}, w={w!r}")
        self.amplitude, self.w = float(amplitude), float(w)
        x_end = x_start + 8 * math.pi * w if x_end is None else float(x_end)
        if not x_end > x_start:
            raise ValueError(f"sine x_end ({x_end}) must exceed x_start ({x_start})")
        # Segments of an eighth of a period keep each quadrature and Newton step local.
        n = max(1, math.ceil((x_end - x_start) / (math.pi * w / 4)))
        super().__init__(breaks=np.linspace(x_start, x_end, n + 1), closed=False, name=name)

    def _derivs(self, u: np.ndarray, segment: np.ndarray, order: int) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        a, w = self.amplitude, self.w
        out = np.zeros((*u.shape, order + 1, 2))
        out[..., 0, 0] = u
        if order >= 1:
            out[..., 1, 0] = 1.0
        for m in range(order + 1):
            out[..., m, 1] = a * w**-m * np.cos(u / w + m * math.pi / 2)
        return out

    def eval2(self, u: float, segment: int) -> tuple[float, float, float, float, float, float]:
        a, w = self.amplitude, self.w
        c, s = math.cos(u / w), math.sin(u / w)
        return u, a * c, 1.0, -a / w * s, 0.0, -a / (w * w) * c

    def _eval3(self, u: float, segment: int) -> tuple[float, ...]:
        a, w = self.amplitude, self.w
        c, s = math.cos(u / w), math.sin(u / w)
        return u, a * c, 1.0, -a / w * s, 0.0, -a / (w * w) * c, 0.0, a / w**3 * s

    def symbolic_implicit(self, y1, y2):
        """The thesis's ``y2 - A cos(y1 / w)`` (Section 4.4.1)."""
        import sympy as sp

        return y2 - self.amplitude * sp.cos(y1 / self.w)

    def _kind_jet(self, y1: float, y2: float, kind: str) -> tuple[list[float], bool, int]:
        a, w = self.amplitude, self.w
        c, s = math.cos(y1 / w), math.sin(y1 / w)
        valid = self.breaks[0] <= y1 <= self.breaks[-1]
        segment = int(self.segment_of(np.array(y1)))
        return graph_jet(y2, a * c, -a / w * s, -a / w**2 * c, a / w**3 * s), valid, segment

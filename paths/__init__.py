"""Paths to follow: C^3 (or smoother) curves with arc length, curvature, projection and implicit functions.

>>> from paths import get_path
>>> track = get_path("indy")                 # the Toronto Indy circuit, 38-knot quartic spline
>>> p = track.project([-2800.0, -750.0])     # closest point: p.s (m), p.distance (m, left +)
>>> track.implicit([-2800.0, -750.0]).grad   # signed distance and its partials up to 3rd order
"""

from paths.analytic import Circle, Sine
from paths.curve import Curve
from paths.fitting import spline_through
from paths.graph import GraphSpline
from paths.implicit import Implicit
from paths.path import Path
from paths.polynomial import PolynomialPath, line
from paths.projection import Projection
from paths.registry import NAMED, get_path, path_names
from paths.validation import PathError

__all__ = [
    "NAMED",
    "Circle",
    "Curve",
    "GraphSpline",
    "Implicit",
    "Path",
    "PathError",
    "PolynomialPath",
    "Projection",
    "Sine",
    "get_path",
    "line",
    "path_names",
    "spline_through",
]

"""Random paths and query points for the property tests."""

import numpy as np
from hypothesis import reject
from hypothesis import strategies as st

from paths import PathError, spline_through


@st.composite
def closed_paths(draw):
    """Star-shaped loops r(t) = R (1 + sum a_k cos(k t + p_k)); large a_2 makes a narrow waist
    (two parts of the path close to each other)."""
    radius = draw(st.floats(5.0, 500.0))
    n = draw(st.integers(12, 60))
    waist = draw(st.booleans())
    a = [draw(st.floats(-0.15, 0.15)) for _ in range(3)]
    if waist:
        a[0] = draw(st.floats(0.6, 0.8))
    phases = [draw(st.floats(0.0, 6.28)) for _ in range(3)]
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = radius * (1 + sum(ak * np.cos((k + 2) * t + pk) for k, (ak, pk) in enumerate(zip(a, phases))))
    try:
        return spline_through(np.c_[r * np.cos(t), r * np.sin(t)], closed=True)
    except PathError:  # a waist pinched into a cusp: not a path to test projection on
        reject()


@st.composite
def open_paths(draw):
    """Open curves with bounded turning between waypoints."""
    n = draw(st.integers(5, 40))
    step = draw(st.floats(1.0, 100.0))
    turns = np.array([draw(st.floats(-0.6, 0.6)) for _ in range(n - 1)])
    heading = np.concatenate([[0.0], np.cumsum(turns)])
    points = np.concatenate([[[0.0, 0.0]], np.cumsum(step * np.c_[np.cos(heading), np.sin(heading)], axis=0)])
    return spline_through(points, closed=False)


@st.composite
def query_points(draw, path):
    """A point in the path's bounding box (enlarged), or one near the evolute (|d| ~ 1/|kappa|)."""
    xy = path.polyline()
    low, high = xy.min(axis=0), xy.max(axis=0)
    pad = 0.3 * (high - low).max()
    if draw(st.booleans()):
        s = draw(st.floats(0.0, path.length * 0.999))
        f = path.frenet(np.array(s))
        kappa = float(f["kappa"])
        if abs(kappa) > 1e-6:
            factor = draw(st.floats(0.98, 1.02))
            return path.position(np.array(s)) + factor / kappa * f["N"]
    return np.array([draw(st.floats(low[0] - pad, high[0] + pad)), draw(st.floats(low[1] - pad, high[1] + pad))])

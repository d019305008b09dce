"""The shipped named paths: the Toronto Indy circuit and the Lake Ontario shoreline."""

import numpy as np
import pytest

from paths import GraphSpline, PathError, get_path, path_names
from paths.validation import find_self_intersection


def test_indy_trace_is_a_closed_2_97_km_loop():
    from paths.registry import _data

    data = _data("indy.csv")
    assert data.closed and len(data.points) == 138
    loop = np.vstack([data.points, data.points[:1]])
    assert np.hypot(*np.diff(loop, axis=0).T).sum() == pytest.approx(2970.0, rel=0.005)
    extent = np.ptp(data.points, axis=0)
    assert extent == pytest.approx([1051.0, 549.0], abs=15.0)


@pytest.mark.parametrize(("name", "length"), [("indy", 2887.0), ("indy-fine", 2943.0)])
def test_indy_fits_are_closed_smooth_and_simple(name, length):
    path = get_path(name)
    assert path.closed
    assert path.length == pytest.approx(length, rel=2e-3)  # the 2.97 km trace, corners cut by the fit
    assert path.length == pytest.approx(2970.0, rel=0.03)
    assert find_self_intersection(path) is None
    # Closed: position and derivatives agree across the seam.
    d_start = path.derivatives(np.array(0.0))
    d_end = path.derivatives(np.array(path.length - 1e-9))
    assert np.allclose(d_start[:4], d_end[:4], atol=1e-6)


@pytest.mark.parametrize("name", ["indy", "indy-fine", "ontario", "indy-graph", "ontario-coarse"])
def test_c3_at_every_knot(name):
    path = get_path(name)
    inner = path.breaks[1:-1] if not path.closed else path.breaks[:-1]
    segments = np.arange(len(inner)) + (1 if not path.closed else 0)
    right = path._derivs(inner, segments, 4)
    left_seg = (segments - 1) % (len(path.breaks) - 1)
    left_u = np.where(segments == 0, path.breaks[-1], inner)
    left = path._derivs(left_u, left_seg, 4)
    for order in range(4):  # position, and derivatives 1..3 continuous
        scale = np.abs(right[:, order]).max() + 1e-12
        assert np.abs(left[:, order] - right[:, order]).max() < 1e-9 * max(scale, 1.0), f"order {order}"


def test_indy_38_knot_quartic_like_the_thesis():
    path = get_path("indy")
    assert path.degree == 4 and len(path.breaks) - 1 == 38


def test_ontario_is_open_and_runs_west_to_east():
    for name, km in (("ontario", 27.7), ("ontario-long", 53.7)):
        path = get_path(name)
        assert not path.closed
        assert path.length / 1000 == pytest.approx(km, rel=0.03)
        start, end = path.position(np.array([0.0, path.length]))
        assert end[0] - start[0] > 0.6 * path.length  # eastward overall
        assert find_self_intersection(path) is None


def test_ontario_coarse_is_a_3_knot_graph_spline():
    path = get_path("ontario-coarse")
    assert isinstance(path, GraphSpline) and len(path.knots) == 3 and path.degree == 4
    assert np.all(np.diff(path.polyline()[:, 0]) > 0)  # a graph over y1


def test_path_specs_with_options_and_errors():
    assert get_path("circle:radius=12.5").radius == 12.5
    assert get_path("circle:radius=5,clockwise=1").direction == -1
    sine = get_path("sine:amplitude=100,wavelength=628.3185307179587")
    assert sine.w == pytest.approx(100.0)
    with pytest.raises(PathError, match=r"unknown path 'indi'; did you mean 'indy'"):
        get_path("indi")
    with pytest.raises(PathError, match=r"no option 'raduis'; did you mean 'radius'"):
        get_path("circle:raduis=3")
    with pytest.raises(PathError, match="malformed"):
        get_path("circle:radius")
    with pytest.raises(PathError, match="not a number"):
        get_path("circle:radius=big")
    with pytest.raises(ValueError, match="radius must be a positive"):
        get_path("circle:radius=-1")
    assert set(path_names()) >= {"indy", "indy-fine", "ontario", "ontario-coarse", "circle", "sine", "line"}

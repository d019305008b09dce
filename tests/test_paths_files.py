"""User paths from CSV and GeoJSON files, and the validation of waypoints and paths."""

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from paths import PathError, get_path, spline_through
from paths.files import read_geojson
from paths.validation import check_followable, check_offset, check_path, validate_waypoints


def loop_points(n=40, a=100.0, b=60.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[a * np.cos(t), b * np.sin(t)]


def test_csv_with_comment_header_and_extra_columns(tmp_path):
    pts = loop_points()
    lines = ["# x_m,y_m,w_tr_right_m,w_tr_left_m"] + [f"{x},{y},4.0,5.5" for x, y in pts]
    file = tmp_path / "track.csv"
    file.write_text("\n".join(lines))
    path = get_path(str(file))
    assert path.closed  # a race-track file does not repeat its first point
    assert path.length == pytest.approx(2 * np.pi * np.sqrt((100**2 + 60**2) / 2), rel=0.02)
    right, left = path.half_width(np.array([0.0, 100.0]))
    assert right == pytest.approx([4.0, 4.0]) and left == pytest.approx([5.5, 5.5])


def test_csv_with_named_header_open_and_stated_closed(tmp_path):
    pts = loop_points()[:20]
    file = tmp_path / "open.csv"
    file.write_text("x,y,speed\n" + "\n".join(f"{x},{y},3" for x, y in pts))
    assert not get_path(str(file)).closed
    assert get_path(f"{file}:closed=1").closed


def test_csv_repeated_last_point_means_closed(tmp_path):
    pts = loop_points()
    file = tmp_path / "loop.csv"
    file.write_text("\n".join(f"{x},{y}" for x, y in np.vstack([pts, pts[:1]])))
    assert get_path(str(file)).closed


def test_geojson_linestring_projected_to_metres(tmp_path):
    # A square of 0.001 deg around Toronto: about 80 m east-west, 111 m north-south.
    lon, lat = -79.38, 43.64
    ring = [[lon, lat], [lon + 0.001, lat], [lon + 0.001, lat + 0.001], [lon, lat + 0.001], [lon, lat]]
    dense = []
    for (a, b), (c, d) in itertools.pairwise(ring):
        dense += [[a + (c - a) * k / 10, b + (d - b) * k / 10] for k in range(10)]
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [*dense, dense[0]]},
                "properties": {},
            }
        ],
    }
    file = tmp_path / "square.geojson"
    file.write_text(json.dumps(doc))
    data = read_geojson(file)
    assert data.closed and data.origin_lonlat == (lon, lat)
    # WGS84 at 43.64 N: a degree of longitude is (pi/180) N cos(lat) = 80.68 km, of latitude
    # (pi/180) M = 111.11 km, with N, M the prime-vertical and meridian radii of curvature.
    e2, lat_r = 6.69437999014e-3, np.radians(lat)
    n = 6378137.0 / np.sqrt(1 - e2 * np.sin(lat_r) ** 2)
    m = 6378137.0 * (1 - e2) / (1 - e2 * np.sin(lat_r) ** 2) ** 1.5
    assert np.ptp(data.points[:, 0]) == pytest.approx(np.radians(0.001) * n * np.cos(lat_r), abs=0.01)
    assert np.ptp(data.points[:, 1]) == pytest.approx(np.radians(0.001) * m, abs=0.01)
    assert get_path(str(file), smoothing=0.5).closed


def test_file_errors(tmp_path):
    with pytest.raises(PathError, match="cannot read path file"):
        get_path(str(tmp_path / "missing.csv"))
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n3,4\nfive,6\n")
    with pytest.raises(PathError, match=r"bad.csv:3: not a row of numbers"):
        get_path(str(bad))
    empty = tmp_path / "empty.geojson"
    empty.write_text('{"type": "FeatureCollection", "features": []}')
    with pytest.raises(PathError, match="no LineString"):
        get_path(str(empty))
    with pytest.raises(PathError, match=r"option .smooth. is unknown; did you mean .smoothing."):
        get_path(f"{bad}:smooth=3")


@pytest.mark.parametrize(
    ("points", "message"),
    [
        (np.zeros((3, 2)), "3 waypoints; at least 4"),
        (np.array([[0, 0], [1, 0], [np.nan, 1], [2, 2], [3, 3]]), "waypoint 2 is not finite"),
        (np.array([[0, 0], [1, 0], [1, 0], [2, 1], [3, 3]]), "waypoints 1 and 2 coincide"),
        (np.array([[0, 0], [1, 0], [2, 0], [1.0, 0.01], [0.0, 0.02]]), "cusp at waypoint 2"),
    ],
)
def test_bad_waypoints_are_named(points, message):
    with pytest.raises(PathError, match=message):
        validate_waypoints(points, closed=False, name="test")


def test_closed_path_listing_first_point_twice_is_explained():
    pts = loop_points(10)
    with pytest.raises(PathError, match="drop the repeated last point"):
        validate_waypoints(np.vstack([pts, pts[:1]]), closed=True, name="loop")


def test_self_intersection_reports_both_arc_lengths():
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    eight = spline_through(np.c_[100 * np.sin(t), 50 * np.sin(2 * t)], closed=True)
    with pytest.raises(PathError, match=r"crosses itself at s = [0-9.]+ m and s = 30[0-9.]+ m"):
        check_path(eight)
    check_path(get_path("indy"))


def test_curvature_limit_and_tube_checks():
    circle = get_path("circle:radius=10")
    check_followable(circle, max_curvature=0.2)
    with pytest.raises(PathError, match=r"radius 10 m.*more than the car can follow.*radius 20 m"):
        check_followable(circle, max_curvature=0.05, vehicle="the car")
    check_offset(circle, 9.0)
    with pytest.raises(PathError, match=r"offset 12 m is outside the tube.*radius 10"):
        check_offset(circle, 12.0)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True)), max_size=12))
def test_arbitrary_waypoints_give_a_path_or_a_path_error(points):
    try:
        path = spline_through(np.array(points, dtype=float).reshape(-1, 2), closed=False)
    except PathError:
        return
    except ValueError as error:  # numerical failure of the fit must still be a clear error
        assert "path" in str(error) or "spline" in str(error)
        return
    assert np.isfinite(path.length) and path.length > 0


def test_csv_columns_by_header_name_and_semicolons(tmp_path):
    pts = loop_points()
    s = np.arange(len(pts)) * 10.0
    lines = ["# s_m; x_m; y_m; psi_rad; w_tr_right_m; w_tr_left_m"]
    lines += [f"{si};{x};{y};0.0;3.0;4.0" for si, (x, y) in zip(s, pts)]
    file = tmp_path / "raceline.csv"
    file.write_text("\n".join(lines))
    path = get_path(str(file))
    assert path.project(pts[5]).distance == pytest.approx(0.0, abs=0.05)
    assert path.half_width(np.array(0.0))[0] == pytest.approx(3.0)


def test_self_intersecting_file_is_rejected(tmp_path):
    t = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    file = tmp_path / "eight.csv"
    file.write_text("\n".join(f"{100 * np.sin(a)},{50 * np.sin(2 * a)}" for a in t))
    with pytest.raises(PathError, match="crosses itself"):
        get_path(f"{file}:closed=1")

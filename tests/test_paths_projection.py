"""Closest-point projection agrees with a brute-force dense search; warm, cold and batched agree."""

import inspect

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from path_strategies import closed_paths, open_paths, query_points
from scipy.optimize import minimize_scalar

from paths import Circle, Curve, Sine, get_path, line, spline_through
from paths.compiled import cold_project as compiled_cold_project
from paths.compiled import frames_at, path_data, project_from_many
from paths.compiled import newton as compiled_newton
from paths.compiled import u_at as compiled_u_at
from paths.projection import cold_project, project_from, project_many, travelled


def brute_force_distance(path, y: np.ndarray) -> float:
    """Unsigned distance by dense sampling of the curve parameter, then bounded Brent refinement.

    Brent stops within ~sqrt(eps) |u| of the minimiser, which puts a point on the curve ~1e-9 m
    off it: within a micrometre of the curve (not at an open end) the distance is measured from
    the tangent line there instead (off by the curvature times the square of that)."""

    def points(u: np.ndarray, order: int = 0) -> np.ndarray:
        return path._derivs(u, path.segment_of(u), order)

    n = 40_000
    u = np.linspace(path.breaks[0], path.breaks[-1], n + 1)
    d2 = np.sum((points(u)[..., 0, :] - y) ** 2, axis=1)
    h = (path.breaks[-1] - path.breaks[0]) / n
    best = float(np.sqrt(d2.min()))
    for i in np.argsort(d2)[:8]:
        r = minimize_scalar(
            lambda x: float(np.sum((points(np.array(x))[0] - y) ** 2)),
            bounds=(max(path.breaks[0], u[i] - h), min(path.breaks[-1], u[i] + h)),
            method="bounded",
            options={"xatol": 1e-13},
        )
        distance = float(np.sqrt(r.fun))
        if distance < 1e-6 and (path.closed or path.breaks[0] + 1e-9 < r.x < path.breaks[-1] - 1e-9):
            (point, tangent) = points(np.array(r.x), 1)
            offset = y - point
            distance = abs(tangent[0] * offset[1] - tangent[1] * offset[0]) / np.hypot(*tangent)
        best = min(best, distance)
    return best


SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(st.data())
def test_project_matches_brute_force_on_random_loops(data):
    path = data.draw(closed_paths())
    y = data.draw(query_points(path))
    p = path.project(y)
    assert abs(abs(p.distance) - brute_force_distance(path, y)) < 1e-9
    assert np.hypot(*(np.array(p.point) - y)) == pytest.approx(abs(p.distance), abs=1e-9)


@SETTINGS
@given(st.data())
def test_project_matches_brute_force_on_random_open_paths(data):
    path = data.draw(open_paths())
    y = data.draw(query_points(path))
    p = path.project(y)
    reference = brute_force_distance(path, y)
    assert abs(np.hypot(*(np.array(p.point) - y)) - reference) < 1e-9
    assert abs(abs(p.distance) - reference) < 1e-9  # also at the ends


def assert_compiled_cold_search_is_pythons(path, points) -> int:
    """The compiled cold search against Python's, point by point: the same numbers exactly where
    it answers. Returns how many it left to Python (its derivative-free part)."""
    data, declined = path_data(path), 0
    for y in points:
        u, segment, distance, at_end, found = compiled_cold_project(data, float(y[0]), float(y[1]))
        if not found:
            declined += 1
            continue
        p = cold_project(path, float(y[0]), float(y[1]))
        assert (u, segment, distance, at_end) == (p.u, p.segment, p.distance, p.at_end), y
    return declined


@SETTINGS
@given(st.data())
def test_compiled_cold_search_gives_pythons_numbers_on_random_paths(data):
    path = data.draw(closed_paths() if data.draw(st.booleans()) else open_paths())
    # Where it declines (an open path's end, a flat distance) is bounded on the named paths below.
    assert_compiled_cold_search_is_pythons(path, [data.draw(query_points(path)) for _ in range(5)])


@pytest.mark.parametrize("name", ["indy", "indy-graph", "ontario", "sine", "line", "ontario-coarse"])
def test_compiled_cold_search_gives_pythons_numbers_on_the_named_paths(name):
    path = get_path(name)
    rng = np.random.default_rng(5)
    frame = path.frenet(rng.uniform(0.0, path.length, 150))
    reach = min(path.tube_radius, 0.3 * path.length)
    points = frame["point"] + rng.uniform(-1.5, 1.5, (150, 1)) * reach * frame["N"]  # in, at and past the tube
    far = path.position(np.array([0.0, path.length])) + np.array([[-3.0, 2.0], [2.0, -3.0]]) * reach
    # It declines a start whose bracket shows no minimum inside (a branch's first or last sample):
    # a few points in a hundred here at most.
    assert assert_compiled_cold_search_is_pythons(path, [*points, *far]) <= 8


def test_compiled_cold_search_leaves_a_flat_distance_to_python():
    # At a circle's centre every point is as far: the slope shows no side, scipy's search decides.
    circle = Circle(center=(3.0, -2.0), radius=50.0)
    assert compiled_cold_project(path_data(circle), 3.0, -2.0)[4] is False
    assert cold_project(circle, 3.0, -2.0).distance == pytest.approx(50.0, abs=1e-9)  # left of travel


@pytest.mark.parametrize("name", ["indy", "indy-graph", "ontario", "sine", "circle"])
def test_compiled_starts_are_pythons(name):
    """A vector env's restarts: the arc-length look-up gives the one-value route's numbers exactly;
    the frames Path.frenet's to ~1e-11 m; the projections from the feet project_from's exactly
    (where the compiled cold search answers)."""
    path = get_path(name)
    data = path_data(path)
    rng = np.random.default_rng(6)
    s = rng.uniform(-0.2 * path.length, 1.2 * path.length, 60)
    assert [compiled_u_at(data, v) for v in s.tolist()] == [path._u_at_uncached(v) for v in s.tolist()]
    frames = np.empty((len(s), 7))
    frames_at(data, s, frames)
    frenet = path.frenet(s)
    assert np.allclose(frames[:, :2], np.c_[frenet["u"], frenet["segment"]], rtol=0, atol=1e-12 * path.period)
    assert np.allclose(frames[:, 2:4], frenet["point"], rtol=0, atol=1e-11)
    assert np.allclose(frames[:, 4:6], frenet["T"], rtol=0, atol=1e-12)
    assert np.allclose(frames[:, 6], frenet["kappa"], rtol=1e-9, atol=1e-15)
    reach = min(path.tube_radius, 0.3 * path.length)
    y = frenet["point"] + rng.uniform(-1.2, 1.2, (len(s), 1)) * reach * frenet["N"]
    u0, seg0 = frenet["u"], frenet["segment"]
    seg0[::7] = -1  # no foot: the cold search at once
    feet = np.empty((len(s), 6))
    project_from_many(data, y, u0, seg0, feet)
    for i, (u, segment, distance, at_end, arc, found) in enumerate(feet.tolist()):
        p = project_from(path, *y[i], float(u0[i]), int(seg0[i])) if seg0[i] >= 0 else cold_project(path, *y[i])
        if found:
            assert (u, segment, distance, bool(at_end), arc) == (p.u, p.segment, p.distance, p.at_end, p.s)


@SETTINGS
@given(st.data())
def test_warm_start_from_any_hint_equals_cold_start(data):
    """A hint is only a starting point: a stale or far one must not change the answer."""
    path = data.draw(closed_paths())
    y = data.draw(query_points(path))
    hint_s = data.draw(st.floats(0.0, path.length * 0.999))
    hint = path.project(path.position(np.array(hint_s)))
    warm, cold = path.project(y, hint=hint), path.project(y)
    assert abs(warm.distance - cold.distance) < 1e-9


def assert_canonical(path, u: float, segment: int, route: str) -> None:
    """The one parameter of a point: u in [breaks[0], breaks[-1]) on a closed path (the seam's point
    is the start, never the period's end), [breaks[0], breaks[-1]] on an open one; its segment the
    one whose [start, end) holds it (the last one an open path's end too)."""
    start, end, last = path.breaks[0], path.breaks[-1], len(path.breaks) - 2
    assert start <= u < end or (not path.closed and u == end), (route, u)
    assert path.breaks[segment] <= u < path.breaks[segment + 1] or (segment == last and u == end), (route, u, segment)


@pytest.mark.parametrize("name", ["indy", "ontario", "sine", "circle"])
def test_projection_from_the_arc_length_of_a_start_equals_the_search(name):
    # A start placed beside arc length s within the tube: Newton from the foot at s (a vehicle's
    # reset) finds the search's closest point; at an open path's end it is the search's own answer.
    path = get_path(name)
    rng = np.random.default_rng(5)
    arcs = np.concatenate([[0.0, path.length], rng.uniform(0.0, path.length, 60)])
    for s in arcs:
        frame = path.frenet(np.array(s))
        offset = rng.uniform(-0.9, 0.9) * path.tube_radius
        y = path.position(np.array(s)) + offset * np.asarray(frame["N"])
        placed, searched = path.project(y, near_s=float(s)), path.project(y)
        assert placed.at_end == searched.at_end, s
        assert_canonical(path, placed.u, placed.segment, f"placed at {s}")
        assert_canonical(path, searched.u, searched.segment, f"searched at {s}")
        # The same point: a foot within rounding of a loop's start may be found either side of it.
        assert abs(travelled(placed.u - searched.u, path.period, path.closed)) <= 1e-9 * path.period, s
        assert placed.distance == pytest.approx(searched.distance, abs=1e-9)


def test_hint_from_another_path_is_ignored():
    circle, track = Circle(10.0), get_path("indy-fine")
    hint = track.project(track.position(np.array(100.0)))
    assert circle.project(np.array([3.0, 4.0]), hint=hint).distance == pytest.approx(5.0)


def pinched_loop() -> np.ndarray:
    """A 400 m x 100 m loop whose top dips to 10 m above its bottom at x = 200 (a narrow
    waist), with every radius of curvature at least 8.9 m."""
    bottom = np.c_[np.linspace(0, 400, 81)[:-1], np.zeros(80)]
    right = np.c_[
        400 + 50 * np.cos(np.linspace(-np.pi / 2, np.pi / 2, 31)),
        50 + 50 * np.sin(np.linspace(-np.pi / 2, np.pi / 2, 31)),
    ][:-1]
    x = np.linspace(400, 0, 161)[:-1]
    top = np.c_[x, 100 - 90 * np.exp(-(((x - 200) / 40) ** 2))]
    left = np.c_[
        50 * np.cos(np.linspace(np.pi / 2, 1.5 * np.pi, 31)), 50 + 50 * np.sin(np.linspace(np.pi / 2, 1.5 * np.pi, 31))
    ][:-1]
    return np.vstack([bottom, right, top, left])


def test_tube_radius_sees_a_narrow_waist():
    loop = spline_through(pinched_loop(), closed=True)
    waist = 10.0
    assert 1.0 / loop.max_curvature > 0.5 * waist + 3.0  # curvature alone would allow a tube of 8.9 m
    assert 0.5 * waist - 2 * loop.samples.max_spacing <= loop.tube_radius <= 0.5 * waist + 1e-6
    # Half-way across the waist the distance has a kink: no valid implicit function there.
    assert not loop.implicit(np.array([200.0, 5.0])).valid
    assert loop.implicit(np.array([200.0, 2.0])).valid
    # Warm starts near the waist still agree with the cold search.
    hint = loop.project(np.array([200.0, 1.0]))
    for y in np.c_[np.full(9, 200.0), np.linspace(0.5, 9.5, 9)]:
        assert loop.project(y, hint=hint).distance == pytest.approx(loop.project(y).distance, abs=1e-9)


def test_point_just_past_the_start_of_an_open_path():
    """Regression (found by hypothesis in CI): the cold search's zoom at an open end used the
    slope from before its last zoom and stopped 9e-6 m short of the foot point."""
    n = 31
    heading = np.concatenate([[0.0], np.cumsum(np.r_[0.0, 0.3 * np.sin(np.arange(n - 2))])])
    points = np.concatenate([[[0, 0]], np.cumsum(100.0 * np.c_[np.cos(heading), np.sin(heading)], axis=0)])
    path = spline_through(points, closed=False)
    y = np.array([0.001, 0.0])
    p = path.project(y)
    assert abs(np.hypot(*(np.array(p.point) - y)) - brute_force_distance(path, y)) < 1e-9
    assert abs(abs(p.distance) - np.hypot(*(np.array(p.point) - y))) < 1e-12


def test_sign_convention_left_positive():
    circle = Circle(10.0)  # counter-clockwise: the inside is on the left
    assert circle.project(np.array([3.0, 4.0])).distance == pytest.approx(5.0)
    assert circle.project(np.array([0.0, -20.0])).distance == pytest.approx(-10.0)
    cw = Circle(10.0, clockwise=True)
    assert cw.project(np.array([3.0, 4.0])).distance == pytest.approx(-5.0)


def test_closed_form_circle_and_arc_length():
    circle = Circle(7.0, center=(1.0, 2.0))
    rng = np.random.default_rng(0)
    for y in rng.uniform(-20, 20, size=(50, 2)):
        p = circle.project(y)
        e = y - np.array([1.0, 2.0])
        assert p.distance == pytest.approx(7.0 - np.hypot(*e), abs=1e-12)
        assert p.s == pytest.approx(np.mod(np.arctan2(e[1], e[0]), 2 * np.pi) * 7.0, abs=1e-9)


def test_near_self_approach_picks_the_right_branch():
    # A long thin loop: two straights 20 m apart; points between them go to the nearer side.
    path = get_path("indy")
    rng = np.random.default_rng(3)
    samples = path.polyline()
    for y in samples[rng.integers(0, len(samples), 40)] + rng.normal(0, 15.0, (40, 2)):
        assert abs(path.project(y).distance) == pytest.approx(brute_force_distance(path, y), abs=1e-9)


def test_warm_start_follows_a_moving_point_like_cold_start():
    path = get_path("indy-fine")
    s = np.linspace(0.0, 3 * path.length, 3000)  # three laps
    points = path.position(s) + 3.0 * path.frenet(s)["N"] * np.sin(s / 40.0)[:, None]
    hint = None
    for y in points:
        warm = path.project(y, hint=hint)
        cold = path.project(y)
        assert warm.distance == pytest.approx(cold.distance, abs=1e-9)
        gap = abs(warm.s - cold.s)
        assert min(gap, path.length - gap) < 1e-6
        hint = warm


@pytest.mark.parametrize("name", ["indy", "ontario", "sine"])
def test_batched_projection_equals_scalar(name):
    path = get_path(name)
    rng = np.random.default_rng(1)
    s = rng.uniform(0, path.length, 200)
    y = path.position(s) + rng.normal(0, 0.2 * min(path.tube_radius, 20.0), (200, 2))
    u0, _, d0 = path.project_many(y)
    scalar = [path.project(p) for p in y]
    assert np.allclose(d0, [p.distance for p in scalar], atol=1e-9)
    # Warm-started batch: one vehicle step (2.5 cm) with the default 2 iterations,
    # a 0.7 m jump with 4.
    step = y + 0.025 * rng.normal(size=y.shape)
    _, _, d1 = path.project_many(step, hint_u=u0)
    assert np.allclose(d1, [path.project(p).distance for p in step], atol=1e-9)
    _, _, d2 = path.project_many(y + 0.5, hint_u=u0, iterations=4)
    assert np.allclose(d2, [path.project(p).distance for p in y + 0.5], atol=1e-9)


def test_open_path_end_is_reported():
    sine = Sine(100.0, 100.0, x_start=0.0, x_end=500.0)
    p = sine.project(np.array([600.0, 0.0]))
    assert p.at_end and p.point[0] == pytest.approx(500.0)
    assert not sine.implicit(np.array([600.0, 0.0])).valid


def points_at_the_seam(path) -> np.ndarray:
    """Points beside the start of a closed path whose feet lie on the seam or within rounding
    of it, on either side, inside the tube and on the path."""
    frame = path.frenet(np.array(0.0))
    point, tangent, normal = np.asarray(frame["point"]), np.asarray(frame["T"]), np.asarray(frame["N"])
    along = [-1e-7, -1e-10, -1e-12, -1e-13, -1e-14, 0.0, 1e-14, 1e-13, 1e-12, 1e-10, 1e-7]
    across = [-0.5 * path.tube_radius, -1e-3, 0.0, 1e-3, 0.5 * path.tube_radius]
    return np.array([point + a * tangent + c * normal for a in along for c in across])


@pytest.mark.parametrize("name", ["circle", "indy", "indy-fine"])
def test_a_closed_path_gives_one_parameter_at_its_seam(name):
    """Warm, cold, batched and compiled projections of points at the seam: the foot's parameter is
    in [start, end) and its segment holds it, from any start including the end itself."""
    path = get_path(name)
    data = path_data(path)
    start, end, last = float(path.breaks[0]), float(path.breaks[-1]), len(path.breaks) - 2
    starts = [(start, 0), (end, last), (np.nextafter(end, start), last), (start + 1e-9, 0), (end - 1e-9, last)]
    y = points_at_the_seam(path)
    for point in y:
        y1, y2 = float(point[0]), float(point[1])
        p = cold_project(path, y1, y2)
        assert_canonical(path, p.u, p.segment, "cold")
        u, segment, _, _, found = compiled_cold_project(data, y1, y2)
        if found:
            assert_canonical(path, u, segment, "compiled cold")
        for u0, seg0 in starts:
            p = project_from(path, y1, y2, u0, seg0)
            assert_canonical(path, p.u, p.segment, f"warm from {u0!r}")
            u, segment, _, _, _ = compiled_newton(data, y1, y2, u0, seg0)
            assert_canonical(path, u, segment, f"compiled warm from {u0!r}")
    u, segment, _ = path.project_many(y)
    for u0, seg0 in [(None, None), *starts]:
        if u0 is not None:
            u, segment, _ = path.project_many(y, hint_u=np.full(len(y), u0), hint_segment=np.full(len(y), seg0))
        for ui, si in zip(u.tolist(), segment.tolist()):
            assert_canonical(path, ui, si, f"batched from {u0!r}")
        feet = np.empty((len(y), 6))
        # No start (a segment of -1): the compiled cold search at once.
        hint_u, hint_segment = np.full(len(y), start if u0 is None else u0), np.full(len(y), -1 if u0 is None else seg0)
        project_from_many(data, y, hint_u, hint_segment, feet)
        for ui, si in feet[feet[:, 5] == 1.0][:, :2].tolist():
            assert_canonical(path, ui, int(si), f"compiled starts from {u0!r}")


@SETTINGS
@given(st.data())
def test_random_loops_give_one_parameter_at_their_seam(data):
    """A point beside a random loop within a micrometre of its start, either side: every route's
    parameter in [start, end), its segment holding it, and the same point the short way round."""
    path = data.draw(closed_paths())
    compiled = path_data(path)
    s = data.draw(st.floats(-1e-6, 1e-6)) % path.length
    frame = path.frenet(np.array(s))
    offset = data.draw(st.floats(-0.9, 0.9)) * path.tube_radius
    y1, y2 = (np.asarray(frame["point"]) + offset * np.asarray(frame["N"])).tolist()
    cold = cold_project(path, y1, y2)
    assert_canonical(path, cold.u, cold.segment, "cold")
    u0, seg0 = data.draw(st.sampled_from([(path.breaks[0], 0), (path.breaks[-1], len(path.breaks) - 2)]))
    answers = [(cold.u, cold.segment)]
    warm = project_from(path, y1, y2, float(u0), seg0)
    answers.append((warm.u, warm.segment))
    u, segment, _, _, _ = compiled_newton(compiled, y1, y2, float(u0), seg0)
    answers.append((u, segment))
    u, segment, _, _, found = compiled_cold_project(compiled, y1, y2)
    if found:
        answers.append((u, segment))
    for u, segment in answers:
        assert_canonical(path, u, segment, "a route")
        assert abs(travelled(u - cold.u, path.period, True)) <= 1e-9 * path.period


@pytest.mark.parametrize("name", ["indy", "circle", "ontario"])
def test_cold_search_from_a_point_on_a_samples_normal_finds_that_sample(name):
    """A point on the normal of one of the search's samples (a start placed at s = 0 is one): the
    sample is the foot, and the search returns it to rounding, not a derivative-free search's
    approximation; at the start of a loop, as one branch through the seam."""
    path = get_path(name)
    samples = path.samples
    for i in [0, 1, len(samples.u) // 3, len(samples.u) - 1]:
        frame = path.frenet(np.array(samples.s[i]))
        for offset in (-0.5, 0.5):
            y = samples.xy[i] + offset * path.tube_radius * np.asarray(frame["N"])
            p = cold_project(path, float(y[0]), float(y[1]))
            gap = travelled(p.u - float(samples.u[i]), path.period, path.closed)
            assert abs(gap) <= 1e-12 * path.period, (i, offset, gap)


#: What :class:`paths.curve.Curve` declares: everything projection may read of a path.
CURVE_MEMBERS = frozenset(name for name in vars(Curve) if not name.startswith("_"))


class OnlyCurve:
    """A path seen through :class:`paths.curve.Curve` alone: reading anything else fails."""

    def __init__(self, path) -> None:
        self._path = path

    def __getattr__(self, name):
        if name not in CURVE_MEMBERS:
            raise AttributeError(f"projection read {name!r}, which paths.curve.Curve does not declare")
        return getattr(self._path, name)


@pytest.mark.parametrize("path", [Circle(3.0), Sine(1.0, 2.0), line((0.0, 0.0), 0.3, 5.0), get_path("indy")], ids=str)
def test_every_path_offers_the_curve_interface_with_its_signatures(path):
    for name in CURVE_MEMBERS:
        declared = getattr(Curve, name)
        inspect.getattr_static(path, name)  # present (read without computing a cached property)
        if callable(declared) and not isinstance(declared, property):
            assert inspect.signature(getattr(path, name)).parameters.keys() == (
                inspect.signature(declared).parameters.keys() - {"self"}
            ), name


@pytest.mark.parametrize("name", ["indy", "circle", "sine"])
def test_projection_needs_only_the_curve_interface(name):
    """Projection through an object offering only :class:`paths.curve.Curve` gives the path's
    own numbers, warm, cold and batched."""
    path = get_path(name)
    curve = OnlyCurve(path)
    rng = np.random.default_rng(5)
    s = rng.uniform(0.0, path.length, 12)
    frame = path.frenet(s)
    y = frame["point"] + rng.uniform(-0.3, 0.3, (12, 1)) * path.tube_radius * frame["N"]
    for i, point in enumerate(y):
        cold, cold_curve = cold_project(path, *point), cold_project(curve, *point)
        assert cold[:5] == cold_curve[:5]
        warm = project_from(path, *point, float(frame["u"][i]), int(frame["segment"][i]))
        warm_curve = project_from(curve, *point, float(frame["u"][i]), int(frame["segment"][i]))
        assert warm[:5] == warm_curve[:5]
        assert (warm_curve.s, warm_curve.tangent, warm_curve.normal) == (warm.s, warm.tangent, warm.normal)
    hint = (frame["u"], frame["segment"])
    for hint_u, hint_segment in [(None, None), (hint[0], None), hint]:
        mine = project_many(path, y, hint_u, 2, hint_segment)
        theirs = project_many(curve, y, hint_u, 2, hint_segment)
        assert all(np.array_equal(a, b) for a, b in zip(mine, theirs))

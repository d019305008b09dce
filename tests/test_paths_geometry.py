"""Arc-length derivatives, curvature derivatives and the implicit functions' partials
against finite differences and closed forms."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from path_strategies import closed_paths
from scipy.integrate import quad

from paths import Circle, GraphSpline, Sine, get_path


def central(f, x, h):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("name", ["indy", "indy-fine", "ontario", "sine", "ontario-coarse"])
def test_arc_length_derivatives_match_finite_differences(name):
    path = get_path(name)
    rng = np.random.default_rng(0)
    s = rng.uniform(0.05 * path.length, 0.95 * path.length, 20)
    h = 1e-3 * min(path.tube_radius, 10.0)
    d = path.derivatives(s, order=4)
    for k in range(1, 5):
        fd = central(lambda x, k=k: path.derivatives(x, order=k - 1)[:, k - 1, :], s, h)
        scale = np.abs(d[:, k, :]).max() + 1e-12
        assert np.abs(fd - d[:, k, :]).max() < 1e-4 * scale + 1e-9, f"order {k}"
    assert np.allclose(np.hypot(*d[:, 1, :].T), 1.0, atol=1e-12)  # unit speed in s


@pytest.mark.parametrize("name", ["indy", "indy-graph", "ontario-coarse"])
def test_one_point_derivatives_are_the_vectorised_ones_bit_for_bit(name):
    """A start's single point takes a Python-float route; it must give the arrays' numbers."""
    path = get_path(name)
    rng = np.random.default_rng(1)
    seg = rng.integers(0, len(path.breaks) - 1, 200)
    u = path.breaks[seg] + rng.uniform(0.0, 1.0, 200) * np.diff(path.breaks)[seg]
    for order in range(5):
        one = np.array([path._derivs(np.array(a), np.array(b), order) for a, b in zip(u, seg)])
        assert np.array_equal(one, path._derivs(u, seg, order)), f"order {order}"
        # A few at once (up to FEW_VALUES) go point by point: the same numbers again, in their shape.
        few = path._derivs(u[:6].reshape(2, 3), seg[:6].reshape(2, 3), order)
        assert np.array_equal(few.reshape(6, order + 1, 2), one[:6]), f"order {order}, few"


def test_remembered_arc_length_look_up_is_the_fresh_one():
    path = get_path("indy")
    for s in (10.0, 10.0, 250.5, 10.0, -3.0, path.length + 1.0, 250.5):
        assert path._u_at(s) == path._u_at_uncached(s)
        u, seg = path.u_of_s(np.array(s))
        assert (float(u), int(seg)) == path._u_at_uncached(s)


@pytest.mark.parametrize("name", ["indy", "indy-graph", "sine"])
def test_few_arc_lengths_take_the_one_value_route_and_agree_with_many(name):
    """A vector env restarts a car or two at a time: up to FEW_VALUES arc lengths go value by value
    (the one-value route's numbers exactly); many go vectorised, to ~1e-12 of the same."""
    from paths.arc_length import FEW_VALUES

    path = get_path(name)
    s = np.random.default_rng(3).uniform(-0.5 * path.length, 1.5 * path.length, 4 * FEW_VALUES)
    few = s[:FEW_VALUES].reshape(2, -1)  # any shape comes back in that shape
    u, seg = path.u_of_s(few)
    assert u.shape == seg.shape == few.shape and seg.dtype.kind == "i"
    assert [(a, b) for a, b in zip(u.ravel().tolist(), seg.ravel().tolist())] == [
        path._u_at_uncached(v) for v in few.ravel().tolist()
    ]
    u_many, seg_many = path.u_of_s(s)  # vectorised: more than FEW_VALUES
    assert np.array_equal(seg_many[:FEW_VALUES], seg.ravel())
    assert np.allclose(u_many[:FEW_VALUES], u.ravel(), rtol=0.0, atol=1e-12 * max(1.0, path.period))
    frame = path.frenet(few)  # the parameter it used comes with the frame
    assert np.array_equal(frame["u"], u) and np.array_equal(frame["segment"], seg)


@pytest.mark.parametrize("name", ["indy", "ontario", "sine"])
def test_curvature_derivatives_match_finite_differences(name):
    path = get_path(name)
    s = np.linspace(0.1 * path.length, 0.9 * path.length, 15)
    h = 1e-3 * min(path.tube_radius, 10.0)
    f = path.frenet(s)
    dk = central(lambda x: path.frenet(x)["kappa"], s, h)
    d2k = central(lambda x: path.frenet(x)["dkappa"], s, h)
    assert np.allclose(dk, f["dkappa"], rtol=1e-4, atol=1e-9 * path.max_curvature)
    assert np.allclose(d2k, f["d2kappa"], rtol=1e-3, atol=1e-6 * np.abs(f["d2kappa"]).max())


@pytest.mark.parametrize("name", ["indy", "ontario"])
def test_arc_length_table_matches_adaptive_quadrature(name):
    path = get_path(name)

    def speed(v):
        d = path._derivs(np.array(v), path.segment_of(np.array(v)), 1)
        return float(np.hypot(*d[1]))

    breaks = path.breaks
    for u in np.random.default_rng(2).uniform(breaks[0], breaks[-1], 10):
        # Adaptive quadrature over whole segments, then the partial one.
        seg = int(path.segment_of(np.array(u)))
        total = sum(quad(speed, breaks[i], breaks[i + 1], epsabs=1e-12, epsrel=1e-13)[0] for i in range(seg))
        total += quad(speed, breaks[seg], u, epsabs=1e-12, epsrel=1e-13)[0]
        assert path.s_of_u(np.array(u)) == pytest.approx(total, abs=1e-8)
        assert path.u_of_s(path.s_of_u(np.array(u)))[0] == pytest.approx(u, abs=1e-9)


def test_sine_length_and_curvature_closed_form():
    sine = Sine(100.0, 100.0, x_start=0.0, x_end=200 * np.pi)
    exact, _ = quad(lambda x: np.sqrt(1 + np.sin(x / 100) ** 2), 0, 200 * np.pi, epsabs=1e-12)
    assert sine.length == pytest.approx(exact, rel=1e-12)
    s_top = sine.s_of_u(np.array(0.0))
    assert sine.curvature(s_top) == pytest.approx(-100 / 100**2, rel=1e-9)  # crest: turning right


def implicit_fd_check(path, y, kind, h=1e-4):
    imp = path.implicit(y, kind=kind)
    assert imp.valid
    e = np.eye(2) * h
    grad_fd = np.array(
        [
            (path.implicit(y + e[i], kind=kind).value - path.implicit(y - e[i], kind=kind).value) / (2 * h)
            for i in range(2)
        ]
    )
    hess_fd = np.array(
        [
            (path.implicit(y + e[i], kind=kind).grad - path.implicit(y - e[i], kind=kind).grad) / (2 * h)
            for i in range(2)
        ]
    )
    third_fd = np.array(
        [
            (path.implicit(y + e[i], kind=kind).hess - path.implicit(y - e[i], kind=kind).hess) / (2 * h)
            for i in range(2)
        ]
    )
    assert np.allclose(grad_fd, imp.grad, atol=1e-7)
    # The gradient is exact to ~1e-9 (the foot point's accuracy, e.g. across a closed spline's
    # seam), which a central difference of step h turns into an error of ~1e-9 / h.
    assert np.allclose(hess_fd, imp.hess, atol=1e-6 * max(1.0, np.abs(imp.hess).max()) + 1e-9 / h)
    # third[i, j, k] = d^3 gamma / dy_i dy_j dy_k; the FD index is the last (k) in ours, first in third_fd.
    third_atol = 1e-5 * max(1e-3, np.abs(imp.third).max()) + 1e-9 / h  # the same for the hessian
    assert np.allclose(np.moveaxis(third_fd, 0, -1), imp.third, atol=third_atol)
    assert np.allclose(imp.third, np.transpose(imp.third, (1, 0, 2)))  # symmetric
    assert np.allclose(imp.third, np.transpose(imp.third, (2, 1, 0)))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_signed_distance_partials_match_finite_differences(data):
    path = data.draw(closed_paths())
    s = data.draw(st.floats(0.0, path.length * 0.999))
    offset = data.draw(st.floats(-0.5, 0.5)) * path.tube_radius
    y = path.position(np.array(s)) + offset * path.frenet(np.array(s))["N"]
    implicit_fd_check(path, y, "distance", h=1e-5 * path.tube_radius)


def test_circle_signed_distance_closed_form():
    circle = Circle(5.0)
    y = np.array([1.0, 2.0])
    r = np.hypot(*y)
    imp = circle.implicit(y)
    assert imp.value == pytest.approx(5.0 - r)
    assert imp.grad == pytest.approx(-y / r)
    assert imp.hess == pytest.approx(-(np.eye(2) - np.outer(y, y) / r**2) / r)
    implicit_fd_check(circle, y, "distance")
    implicit_fd_check(circle, y, "polynomial")


def test_graph_implicit_functions():
    sine = Sine(100.0, 100.0)
    implicit_fd_check(sine, np.array([471.0, 3.0]), "graph", h=1e-3)
    graph = get_path("ontario-coarse")
    assert isinstance(graph, GraphSpline)
    y = graph.position(np.array(7000.0)) + np.array([0.0, 50.0])
    implicit_fd_check(graph, y, "graph", h=1e-2)
    # gamma_i is zero on the path and uses the offset a_0 (eq. 4.9 prints j from 1).
    on_path = graph.position(np.array([1000.0, 15000.0]))
    for p in on_path:
        assert graph.implicit(p, kind="graph").value == pytest.approx(0.0, abs=1e-8)
    assert np.any(graph.graph_coefficients[:, 0] != 0)


def test_unknown_implicit_kind():
    with pytest.raises(ValueError, match="offers implicit functions"):
        get_path("indy").implicit(np.zeros(2), kind="graph")

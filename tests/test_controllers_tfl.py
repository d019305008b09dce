"""TFL controllers: compiled laws against their sympy expressions and a hand derivation,
and closed-loop behaviour on the ideal (ODE) model."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from controllers import GainError, TFLController, gains_from_poles, make_controller
from controllers.lie import jet_symbols
from controllers.synthesis import abstract_law
from models import VEHICLES, get_vehicle
from paths import Circle, get_path
from tflsim.sim.ideal import sampled_run


@pytest.mark.parametrize("name", list(VEHICLES))
def test_compiled_law_equals_sympy_expression(name):
    vehicle = get_vehicle(name)
    law, compiled = abstract_law(vehicle.spec, 3 if name == "trailer" else None)
    x, params, jets = law.args
    rng = np.random.default_rng(7)
    for _ in range(5):
        values = {s: rng.uniform(-1.5, 1.5) for s in (*x, *jets)}
        values.update({p: rng.uniform(0.5, 2.0) for p in params})
        xi, drift, gain = compiled([values[s] for s in x], [values[p] for p in params], [values[j] for j in jets])
        exact = [float(e.subs(values)) for e in (*law.xi, law.drift, law.gain)]
        assert np.allclose([*xi, drift, gain], exact, rtol=1e-12, atol=1e-12)


def test_relative_degrees_match_the_thesis():
    degrees = {name: abstract_law(VEHICLES[name])[0].relative_degree for name in ("unicycle", "car", "hovercraft")}
    assert degrees == {"unicycle": 2, "car": 3, "hovercraft": 3}
    # The trailer's path constraint: L_g alpha = 0 but L_g L_f alpha is not identically zero.
    trailer, _ = abstract_law(VEHICLES["trailer"])
    assert trailer.relative_degree == 2
    approximate, _ = abstract_law(VEHICLES["trailer"], 3)
    assert approximate.approximate and len(approximate.ignored) == 1


def test_unicycle_on_unit_circle_matches_hand_derivation():
    """Section 4.1.1 with the factor 2v the printed law drops from its k2 term:
    u = (-2v^2 - k1 (x1^2 + x2^2 - 1) - k2 2v (x1 cos x3 + x2 sin x3)) / (2v (x2 cos x3 - x1 sin x3))."""
    v, k1, k2 = 1.3, 2.0, 3.0
    unicycle = get_vehicle("unicycle", v=v, u_max=1e9)
    controller = TFLController(unicycle, Circle(1.0), implicit="polynomial", gains=(k1, k2))
    rng = np.random.default_rng(0)
    for x1, x2, x3 in rng.uniform(-2, 2, (20, 3)):
        c, s = math.cos(x3), math.sin(x3)
        expected = (-2 * v**2 - k1 * (x1**2 + x2**2 - 1) - k2 * 2 * v * (x1 * c + x2 * s)) / (2 * v * (x2 * c - x1 * s))
        assert controller.control(np.array([x1, x2, x3])).u_raw == pytest.approx(expected, rel=1e-10)


def on_circle_state(name: str, vehicle, radius: float) -> np.ndarray:
    """A point of Gamma* for a counter-clockwise circle: at (R, 0), moving up."""
    if name == "unicycle":
        return np.array([radius, 0.0, math.pi / 2])
    if name == "car":
        return np.array([radius, 0.0, math.pi / 2, math.atan(vehicle.params["l"] / radius)])
    # Hovercraft: the velocity points at heading + 45 deg; yaw rate = path speed * curvature.
    return np.array([radius, 0.0, math.pi / 4, math.sqrt(2) * vehicle.v / radius])


def closed_loop(vehicle, controller, x0, duration, *, rtol=1e-11, samples=400):
    def rhs(t, x):
        return vehicle.xdot(x, controller.control(x, t).u)

    t = np.linspace(0.0, duration, samples)
    sol = solve_ivp(rhs, (0.0, duration), x0, method="DOP853", rtol=rtol, atol=rtol, t_eval=t)
    assert sol.success
    return sol.t, sol.y.T


@pytest.mark.parametrize("name", ["unicycle", "car", "hovercraft"])
def test_started_on_gamma_star_the_vehicle_stays_on_the_path(name):
    radius = {"unicycle": 1.0, "car": 100.0, "hovercraft": 100.0}[name]
    vehicle = get_vehicle(name)
    circle = Circle(radius)
    controller = TFLController(vehicle, circle)
    speed = abs(vehicle.v) * (math.sqrt(2) if name == "hovercraft" else 1.0)
    lap = 2 * math.pi * radius / speed
    _, x = closed_loop(vehicle, controller, on_circle_state(name, vehicle, radius), lap)
    outputs = np.array([vehicle.output(state) for state in x])
    error = np.abs(np.hypot(outputs[:, 0], outputs[:, 1]) - radius)
    assert error.max() < 1e-8
    # And it went round: the output's angle advanced by 2 pi.
    angle = np.unwrap(np.arctan2(outputs[:, 1], outputs[:, 0]))
    assert angle[-1] - angle[0] == pytest.approx(2 * math.pi, rel=1e-6)


@pytest.mark.parametrize(
    ("name", "gains"), [("unicycle", (1.0, 1.0)), ("car", (6.0, 7.0, 8.0)), ("hovercraft", (6.0, 11.0, 6.0))]
)
def test_off_the_path_the_transverse_error_follows_the_designed_dynamics(name, gains):
    radius = {"unicycle": 5.0, "car": 200.0, "hovercraft": 200.0}[name]
    vehicle = get_vehicle(name, u_max=1e6)
    controller = TFLController(vehicle, Circle(radius), gains=gains)
    x0 = on_circle_state(name, vehicle, radius)
    x0[0] += 0.3  # 0.3 m outside (to the right of the path)
    t, x = closed_loop(vehicle, controller, x0, 6.0, samples=61)
    xi = np.array([controller.transverse(state)[0] for state in x])
    r = len(gains)
    A = np.zeros((r, r))
    A[:-1, 1:] = np.eye(r - 1)
    A[-1, :] = -np.array(gains)
    w, V = np.linalg.eig(A)
    predicted = np.array([(V @ np.diag(np.exp(w * tk)) @ np.linalg.solve(V, xi[0])).real for tk in t])
    assert np.abs(xi - predicted).max() < 1e-6 * max(1.0, np.abs(xi[0]).max())
    assert abs(xi[-1, 0]) < 0.05 * abs(xi[0, 0])


def test_gains_from_poles_and_hurwitz_checks():
    assert gains_from_poles([-1, -2, -3]) == pytest.approx((6.0, 11.0, 6.0))
    car, path = get_vehicle("car"), Circle(100.0)
    assert TFLController(car, path, poles=[-1, -2, -3]).gains == pytest.approx((6.0, 11.0, 6.0))
    assert TFLController(car, path).gains == (6.0, 7.0, 8.0)  # the thesis's
    with pytest.raises(GainError, match="not Hurwitz"):
        TFLController(car, path, gains=(6.0, 1.0, 1.0))  # k2 k3 < k1
    with pytest.raises(GainError, match="give 3"):
        TFLController(car, path, gains=(1.0, 1.0))
    with pytest.raises(GainError, match="negative real parts"):
        TFLController(car, path, poles=[-1, 2, -3])


def test_singularity_saturates_and_is_reported():
    """Heading along the normal of the circle: L_g L_f alpha = 0 (eq. 4.5)."""
    unicycle = get_vehicle("unicycle")
    controller = TFLController(unicycle, Circle(1.0), implicit="polynomial")
    out = controller.control(np.array([2.0, 0.0, 0.0]))  # on the x axis, heading radially out
    assert out.singular and out.saturated and abs(out.u) == unicycle.input_limit
    assert math.isfinite(out.u)
    car = get_vehicle("car")
    beyond = TFLController(car, Circle(10.0)).control(np.array([10.0, 0.0, 1.5, 1.5]))
    assert beyond.singular  # steering beyond max_steer


def rk4_zero_order_hold(vehicle, controller, x0, *, dt, steps):
    """States (steps + 1, n) of the ideal model under the sampled controller."""
    states = [np.array(x0, dtype=float)]
    states += [x for _, x, _ in sampled_run(vehicle, controller, x0, dt=dt, steps=steps)]
    return np.array(states)


def test_trailer_approximate_law_converges_on_the_sinusoid():
    trailer = get_vehicle("trailer")
    path = get_path("sine")
    controller = TFLController(trailer, path, implicit="graph", relative_degree=3)
    assert not controller.is_tfl  # Remark 4.4.2: not a TFL solution
    # The trailer axle 1 m to the right of the path at y1 = 100 m, both headings along it.
    foot = path.project(np.array([100.0, 100 * math.cos(1.0)]))
    f = path.frenet(np.array(foot.s))
    heading = math.atan2(f["T"][1], f["T"][0])
    axle = np.array(foot.point) - 1.0 * f["N"]
    tractor = axle + trailer.params["L"] * np.array([math.cos(heading), math.sin(heading)])
    x = rk4_zero_order_hold(trailer, controller, [*tractor, heading, heading], dt=0.02, steps=6000)
    alpha = np.array([controller.transverse(state)[0][0] for state in x[::100]])
    assert abs(alpha[0]) > 0.9
    assert np.abs(alpha[-10:]).max() < 1e-4  # converged, although L_g L_f alpha was ignored


def test_graph_spline_switches_segments_bumplessly():
    """The car on the thesis's graph-spline form: alpha_i per knot interval (eq. 4.8-4.9)."""
    car = get_vehicle("car", v=20.0)
    path = get_path("indy-graph")
    controller = TFLController(car, path, implicit="graph")
    d = path.derivatives(np.array(0.0))
    heading = math.atan2(d[1, 1], d[1, 0])
    x0 = np.array([*d[0], heading, math.atan(car.params["l"] * float(path.curvature(np.array(0.0))))])
    _, x = closed_loop(car, controller, x0, 0.8 * path.length / 20.0, rtol=1e-10, samples=800)
    segments = {path.implicit(car.output(state), kind="graph").segment for state in x}
    assert len(segments) > 5  # it crossed several knots
    alpha = np.array([controller.transverse(state)[0][0] for state in x])
    assert np.abs(alpha).max() < 1e-6
    # At each knot the law of the left and the right interval agree (the spline is C^3).
    for knot in path.knots[1:-1]:
        state = np.array([knot, float(np.interp(knot, x[:, 0], x[:, 1])) + 0.5, heading, 0.05])
        shift = np.array([1e-9, 0.0, 0.0, 0.0])
        left = controller.control(state - shift).u_raw
        right = controller.control(state + shift).u_raw
        assert left == pytest.approx(right, rel=1e-5, abs=1e-6)


def test_registry_errors():
    car, path = get_vehicle("car"), Circle(50.0)
    assert make_controller("tfl", car, path).name == "tfl"
    with pytest.raises(ValueError, match="unknown controller 'tlf'; did you mean 'tfl'"):
        make_controller("tlf", car, path)
    with pytest.raises(ValueError, match="no option 'gain'; did you mean 'gains'"):
        make_controller("tfl", car, path, gain=(1, 2, 3))


def test_jet_symbols_order_matches_the_path_jet():
    assert [s.name for s in jet_symbols(3)] == [
        "g",
        "g_1",
        "g_2",
        "g_11",
        "g_12",
        "g_22",
        "g_111",
        "g_112",
        "g_122",
        "g_222",
    ]
    assert sp.Symbol("g_12", real=True) in jet_symbols(2)


@pytest.mark.parametrize("name", ["unicycle", "car", "hovercraft"])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_state_on_path_is_on_gamma_star(name, direction):
    """Forward and in reverse (v < 0: the vehicle runs the path backwards, its yaw rate changes sign)."""
    vehicle = get_vehicle(name)
    vehicle = get_vehicle(name, v=direction * vehicle.params["v"])
    path = get_path("indy-fine")
    controller = TFLController(vehicle, path)
    for s in (100.0, 1500.0):
        f = path.frenet(np.array(s))
        x = vehicle.state_on_path(path.position(np.array(s)), math.atan2(f["T"][1], f["T"][0]), float(f["kappa"]))
        assert np.abs(controller.transverse(x)[0]).max() < 1e-8


def test_user_defined_controller_registers():
    from controllers import CONTROLLERS, Controller, register_controller

    @register_controller
    class Straight(Controller):
        name = "straight-test"

        def _law(self, x, t):
            return 0.0, False, ()

    try:
        assert make_controller("straight-test", get_vehicle("unicycle"), Circle(5.0)).control(np.zeros(3)).u == 0.0
    finally:
        CONTROLLERS.pop("straight-test")


@pytest.mark.parametrize("name", ["unicycle", "car", "hovercraft"])
def test_started_on_gamma_star_of_a_spline_the_vehicle_stays_on_it(name):
    """Where the curvature varies, u = 0 would leave the path: the law must do the work."""
    vehicle = get_vehicle(name, v=20.0)
    path = get_path("indy-fine")
    controller = TFLController(vehicle, path)
    f = path.frenet(np.array(200.0))
    x0 = vehicle.state_on_path(path.position(np.array(200.0)), math.atan2(f["T"][1], f["T"][0]), float(f["kappa"]))
    _, x = closed_loop(vehicle, controller, x0, 15.0, rtol=1e-11, samples=300)
    errors = [abs(path.project(vehicle.output(state)).distance) for state in x]
    assert max(errors) < 1e-7
    # The steering input really varied: an open-loop u = 0 would not have done this.
    inputs = [controller.control(state).u for state in x]
    assert np.ptp(inputs) > 1e-2


def test_trailer_path_constraint_is_refused_without_the_approximation():
    with pytest.raises(ValueError, match=r"no relative degree 2 there.*relative_degree=3"):
        TFLController(get_vehicle("trailer"), get_path("sine"))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"gains": "678"}, "sequence of numbers"),
        ({"gains": (6.0, math.nan, 8.0)}, "finite"),
        ({"poles": []}, "non-empty"),
        ({"relative_degree": 0}, "between 1 and n"),
        ({"relative_degree": 5}, "between 1 and n"),
        ({"singular_tolerance": -1.0}, "singular_tolerance"),
    ],
)
def test_bad_tfl_options(options, message):
    with pytest.raises(ValueError, match=message):
        TFLController(get_vehicle("car"), Circle(50.0), **options)

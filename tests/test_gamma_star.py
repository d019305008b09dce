"""The states on Gamma* of a circle (tflsim.reproduce.gamma_star) against the models' on-path states and
an independent closed-loop integration, and the flow-residual check on flows known to be right or wrong."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from controllers.synthesis import Y1, Y2, derive
from models import get_vehicle
from tflsim.reproduce.gamma_star import RADIUS, SIGMA, THETA, TIME, circle_gamma_star, flow_residuals

VEHICLES = ["unicycle", "car", "hovercraft"]


def _numeric(name: str, speed: float, radius: float):
    """The vehicle at speed ``speed`` (other parameters default) and its Gamma* components as functions of theta."""
    vehicle = get_vehicle(name, v=speed)
    sym = vehicle.symbolic()
    values = {sym.params[k]: p for k, p in vehicle.params.items()} | {RADIUS: radius}
    components = [sp.lambdify(THETA, list(c.subs(values)), "numpy") for c in circle_gamma_star(name)]
    return vehicle, sym, values, components


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("speed", [3.0, -3.0])
def test_the_models_on_path_state_is_the_forward_component(name, speed):
    radius = 25.0
    vehicle, _, _, components = _numeric(name, speed, radius)
    for theta in np.random.default_rng(1).uniform(-math.pi, math.pi, 5):
        point = (radius * math.cos(theta), radius * math.sin(theta))
        model = vehicle.state_on_path(point, theta + math.pi / 2, 1.0 / radius)
        np.testing.assert_allclose(model, components[0](theta), atol=1e-12)


@pytest.mark.parametrize("name", VEHICLES)
@pytest.mark.parametrize("speed", [2.0, -2.0])
def test_started_on_the_derived_gamma_star_the_closed_loop_stays_on_it(name, speed):
    """Integrated by scipy with the TFL law of the circle: the output stays on the circle and the state stays
    the model's on-path state over the output's current point, on both components (forward and reverse)."""
    radius = 10.0
    vehicle, sym, values, components = _numeric(name, speed, radius)
    law = derive(sym, gamma=Y1**2 + Y2**2 - RADIUS**2)
    gains = (1.0, 3.0, 3.0)[: law.relative_degree]  # (s + 1)^r
    u = (-law.drift - sum(k * xi for k, xi in zip(gains, law.xi))) / law.gain
    rhs = sp.lambdify([list(sym.x)], list((sym.f + sym.g * u).subs(values)), "numpy")
    for index, component in enumerate(components):
        start = np.array(component(0.3), dtype=float)
        solution = solve_ivp(
            lambda _t, z: np.asarray(rhs(z), dtype=float).ravel(), (0.0, 4.0), start, rtol=1e-11, atol=1e-12
        )
        end = solution.y[:, -1]
        theta = math.atan2(end[1], end[0])
        assert abs(math.hypot(end[0], end[1]) - radius) < 1e-7
        expected = np.array(component(theta), dtype=float)
        turns = (end[2] - expected[2]) / (2 * math.pi)
        assert abs(turns - round(turns)) < 1e-7, (index, end, expected)
        np.testing.assert_allclose(end[3:], expected[3:], atol=1e-7)
        if index == 0:  # the forward component is what models/<name>.py gives
            model = vehicle.state_on_path(end[:2], theta + math.pi / 2, 1.0 / radius)
            np.testing.assert_allclose(model[3:], end[3:], atol=1e-7)


def test_the_forward_component_comes_first_and_its_heading_is_the_path_direction():
    unicycle, car, hovercraft = (circle_gamma_star(n) for n in VEHICLES)
    assert [sp.simplify(c[2] - THETA) for c in unicycle] == [sp.pi / 2, 3 * sp.pi / 2]
    assert sp.simplify(car[0][3] - sp.atan(sp.Symbol("l", positive=True) / RADIUS)) == 0
    assert sp.simplify(hovercraft[0][2] - THETA) == sp.pi / 4
    with pytest.raises(ValueError, match="not the position"):
        circle_gamma_star("trailer")


def _flow(speed_factor: sp.Expr, heading_offset: sp.Expr) -> list:
    s = speed_factor * TIME
    heading = sp.atan2(SIGMA[3](s), SIGMA[2](s))
    return [SIGMA[0](s), SIGMA[1](s), heading + heading_offset]


@pytest.mark.parametrize("name", VEHICLES)
def test_the_flow_of_f_star_on_gamma_star_has_no_residual_and_a_slower_one_has(name):
    v = get_vehicle(name).symbolic().params["v"]
    speed, offset = {"unicycle": (v, 0), "car": (v, 0), "hovercraft": (sp.sqrt(2) * v, -sp.pi / 4)}[name]
    right = _flow(speed, offset)
    wrong = _flow(speed / 2, offset)
    if name != "unicycle":  # the fourth state: steering arctan(l kappa) or yaw rate sqrt(2) v kappa, kappa = heading'
        rate = sp.Derivative(right[2], TIME)
        fourth = sp.atan(sp.Symbol("l", positive=True) * rate / v) if name == "car" else rate
        right, wrong = [*right, fourth], [*wrong, fourth]
    times = np.linspace(0.2, 2.0, 5)
    assert max(flow_residuals(name, sp.Matrix(right), speeds=(1.5, -1.5), radius=4.0, times=times)) < 1e-9
    assert min(flow_residuals(name, sp.Matrix(wrong), speeds=(1.5, -1.5), radius=4.0, times=times)) > 1e-3

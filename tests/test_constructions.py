"""The flows and systems behind the Sections 3.1, 3.3 and 3.4 claims (tflsim/reproduce/constructions.py)."""

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from controllers.analysis import involutive_closure
from controllers.systems import example_3_5_1
from tflsim.reproduce.cases import bracket_system, cases, polynomial_witness, rank
from tflsim.reproduce.flows import compose_flows, s_coordinates, symbolic_flow

X = sp.Matrix(sp.symbols("x1:4", real=True))
X1, X2, X3 = X
T = sp.Symbol("t", real=True)


def test_composed_flows_match_the_closed_form_of_each_flow():
    # g = x1 d1 + d3 flows to (e^t x1, x2, x3 + t); (x3 - 1) d1 to (x1 + (x3 - 1) t, x2, x3).
    g, adfg = sp.Matrix([X1, 0, 1]), sp.Matrix([X3 - 1, 0, 0])
    start = np.array([0.3, -0.2, 0.5])
    end = compose_flows([adfg, g], [0.7, -0.4], X, start)
    middle = start + np.array([(start[2] - 1) * 0.7, 0, 0])
    expected = np.array([np.exp(-0.4) * middle[0], middle[1], middle[2] - 0.4])
    assert np.allclose(end, expected, atol=1e-10)


def test_a_symbolic_flow_solves_its_ode_like_solve_ivp():
    field = sp.Matrix([X1 * X3, 1, X1])  # x1' needs x3 and x3' needs x1: not triangular
    with pytest.raises(ValueError, match="triangular"):
        symbolic_flow(field, X, T, list(X))
    field = sp.Matrix([X1 * X2, 1, X2 * X3])  # x2 = x2(0) + t, then x1 and x3
    flow = symbolic_flow(field, X, T, list(X))
    start = [0.4, -0.3, 0.2]
    closed = np.array(flow.subs(dict(zip(X, start))).subs(T, 0.8).evalf(), dtype=float).ravel()
    rhs = sp.lambdify([list(X)], list(field))
    numeric = solve_ivp(lambda _t, z: rhs(z), (0, 0.8), start, rtol=1e-11, atol=1e-13).y[:, -1]
    assert np.allclose(closed, numeric, atol=1e-9)


def test_s_coordinates_invert_the_map_3_4():
    system = example_3_5_1()
    x = system.x
    adfg = sp.Matrix([x[2] - 1, 0, 0])
    image, inverse, s = s_coordinates([system.f, adfg, system.g], x, [0, 0, 0])
    back = image.subs(inverse, simultaneous=True)
    assert sp.simplify(back - x) == sp.zeros(3, 1)
    assert sp.simplify(inverse[s[1]] + x[0] * sp.exp(-x[2])) == 0  # Example 3.5.1's alpha (line 969)


def test_the_involutive_closure_grows_by_brackets():
    x1, x3 = sp.symbols("x1 x3", real=True)
    points = np.array([[0.0, 0.0, 0.0, 0.0], [0.1, 0.3, -0.2, 0.1]])
    for fourth, expected in ((x1, 3), (x1 - x3**3 / 6, 4)):
        system = bracket_system("b", fourth)
        x, f, g = system.x, system.f, system.g
        adfg = g.jacobian(x) * f - f.jacobian(x) * g
        closure = involutive_closure([g, adfg], x, points)
        values = sp.lambdify([list(x)], sp.Matrix.hstack(*closure))
        assert rank(np.asarray(values(points[0]), dtype=float)) == expected


def test_the_cases_have_one_dimensional_gamma_star_and_their_points_lie_on_it():
    for case in cases():
        assert case.n_star == 1
        residual = sp.lambdify([list(case.system.x)], list(case.rows))
        assert all(np.abs(residual(p)).max() < 1e-9 for p in case.points), case.name


def test_the_polynomial_search_finds_a_known_solution_and_none_where_none_exists():
    """bracket_a is solved by alpha = x4 (L_(ad_f^2 g) x4 = -1); in bracket_b every alpha with
    L_g alpha = L_(ad_f g) alpha = 0 is a function of x2 - x4, so one vanishing on the x2-axis has
    L_(ad_f^2 g) alpha = 0 at x0; the unicycle's fields are not polynomial."""
    by_name = {c.name: c for c in cases()}
    assert polynomial_witness(by_name["bracket_a"], degree=1) is True
    assert polynomial_witness(by_name["bracket_b"]) is False
    assert polynomial_witness(by_name["unicycle, y = x"]) is None

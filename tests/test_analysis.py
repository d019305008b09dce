"""The Chapter 3 analysis reaches the thesis's conclusions for the four vehicles and Examples
3.1.1, 3.5.1 and 3.5.2 (with the corrections recorded in docs/reproduction/discrepancies.md)."""

import math

import pytest
import sympy as sp

from controllers.analysis import analyze, defining_functions
from controllers.lie import lie_derivative
from controllers.synthesis import Y1, Y2
from controllers.systems import example_3_1_1, example_3_5_1, example_3_5_2, vehicle_system
from models import get_vehicle

THESIS_X0 = (471.19040123, -0.060442363014, 0.78665447694, 0.78412668186)  # Section 4.4.2


def circle(radius):
    return Y1**2 + Y2**2 - radius**2


@pytest.mark.parametrize(
    ("name", "gamma", "x0", "step", "degree"),
    [
        ("unicycle", circle(1.0), (1.0, 0.0, math.pi / 2), 0.3, 2),
        ("car", circle(100.0), (100.0, 0.0, math.pi / 2, math.atan(0.15)), 5.0, 3),
        ("hovercraft", circle(100.0), (100.0, 0.0, math.pi / 4, math.sqrt(2) * 10 / 100), 5.0, 3),
    ],
)
def test_vehicles_solvable_by_corollary_3_1_2(name, gamma, x0, step, degree):
    report = analyze(vehicle_system(get_vehicle(name), gamma, x0), step=step, points=10, per_cube=50)
    assert report.n_star == 1
    assert report.relative_degree == degree and report.relative_degree_uniform
    assert report.transverse_controllable and report.involutive
    assert report.verdict.startswith("solvable: Corollary 3.1.2")


def test_trailer_problems_2_and_3_are_unsolvable():
    trailer = get_vehicle("trailer")
    system = vehicle_system(trailer, Y2 - 100 * sp.cos(Y1 / 100), THESIS_X0)
    report = analyze(system, step=1.0, points=20, per_cube=100)
    assert report.n_star == 1 and len(report.zero_dynamics_rows) == 3  # Gamma* = {H_2 = 0}
    # L_g H_0 = 0; L_g L_f H_0 = 0 on Gamma* but changing sign nearby: no uniform relative degree.
    assert report.relative_degree is None and not report.relative_degree_uniform
    assert any("no relative degree there" in note for note in report.notes)
    assert any("changes sign" in note for note in report.notes)
    # Transverse linear controllability holds at all 2000 random points (Fig. 4.16) ...
    assert report.transverse_controllable and "2000 of 2000" in " ".join(report.notes)
    # ... but span{g, ad_f g} is not involutive and its closure has full rank 4.
    assert not report.involutive and report.involutive_closure_rank == 4
    assert report.verdict.startswith("unsolvable") and "3.3.5" in report.verdict
    # Along Gamma*, L_g L_f H_0 is ~0 (Fig. 4.12) and L_g L_f^2 H_0 is not (Fig. 4.14).
    for point in report.gamma_star_points:
        values = defining_functions(system, point, order=3)
        assert max(abs(h) for h in values["H"]) < 1e-9
        assert abs(values["LgLfH"][0]) < 1e-12 and abs(values["LgLfH"][1]) < 1e-8
        assert abs(values["LgLfH"][2]) > 1e-3


def test_the_thesis_point_x0_is_on_gamma_star():
    system = vehicle_system(get_vehicle("trailer"), Y2 - 100 * sp.cos(Y1 / 100), THESIS_X0)
    values = defining_functions(system, THESIS_X0, order=3)
    # The thesis reports G(x0) = sum of squares = 5.7e-21; with L = 10 m we get the same order.
    assert sum(h * h for h in values["H"]) < 1e-15


def test_example_3_1_1_gamma_star_is_x3_6_not_2():
    report = analyze(example_3_1_1(), step=0.1, points=10, per_cube=20)
    assert report.zero_dynamics_rows == ["x2 - (x1 + 1)**2", "x3 - 6"]
    assert all(p[2] == pytest.approx(6.0) for p in report.gamma_star_points)
    assert report.verdict.startswith("solvable: Corollary 3.1.2")


def test_example_3_5_1_needs_theorem_3_1_4():
    system = example_3_5_1()
    report = analyze(system, step=0.1, points=10, per_cube=20)
    assert report.zero_dynamics_rows == ["x1", "x3"] and report.n_star == 1
    assert not report.relative_degree_uniform  # L_g (gamma o h) = x1 changes sign
    assert report.verdict.startswith("solvable: Theorem 3.1.4")
    # The alpha of the flow construction, -x1 exp(-x3), has relative degree 2 near Gamma*.
    x1, _, x3 = system.x
    alpha = -x1 * sp.exp(-x3)
    assert sp.simplify(lie_derivative(alpha, system.g, system.x)) == 0
    lglf = sp.simplify(lie_derivative(lie_derivative(alpha, system.f, system.x), system.g, system.x))
    assert sp.simplify(lglf - (x3 - 1) * sp.exp(-x3)) == 0


def test_example_3_5_2_needs_theorem_3_1_4():
    system = example_3_5_2()
    report = analyze(system, step=0.1, points=10, per_cube=20)
    assert sorted(report.zero_dynamics_rows) == ["x1", "x3", "x4"] and report.n_star == 1
    assert report.transverse_controllable and report.involutive
    assert report.verdict.startswith("solvable: Theorem 3.1.4")
    # alpha = x4 exp(-x3): relative degree 3, with L_g L_f^2 alpha = (1 - x3) exp(-x3)
    # (the thesis prints the opposite sign).
    x, f, g = system.x, system.f, system.g
    alpha = x[3] * sp.exp(-x[2])
    lf = lie_derivative(alpha, f, x)
    assert sp.simplify(lie_derivative(alpha, g, x)) == 0 and sp.simplify(lie_derivative(lf, g, x)) == 0
    lglf2 = lie_derivative(lie_derivative(lf, f, x), g, x)
    assert sp.simplify(lglf2 - (1 - x[2]) * sp.exp(-x[2])) == 0


def test_defining_functions_at_a_user_state_with_user_parameters():
    car = get_vehicle("car", v=2.0, l=3.0)
    system = vehicle_system(car, circle(10.0), (10.0, 0.0, math.pi / 2, math.atan(0.3)))
    # At (10, 0) heading 0: H_1 = L_f (|y|^2 - R^2) = 2 v (x1 cos x3 + x2 sin x3) = 40.
    assert defining_functions(system, (10.0, 0.0, 0.0, 0.2), order=3)["H"][:2] == pytest.approx([0.0, 40.0])
    # Heading pi/2: L_g L_f^2 H_0 = (v^2 / l) sec^2 x4 (dgamma/dy2 cos x3 - dgamma/dy1 sin x3)
    #             = (4 / 3) sec^2(0.2) (0 - 20) (eq. 4.7), and L_g H_0 = L_g L_f H_0 = 0.
    values = defining_functions(system, (10.0, 0.0, math.pi / 2, 0.2), order=3)
    expected = 4.0 / 3.0 * (1 + math.tan(0.2) ** 2) * -20.0
    assert values["LgLfH"] == pytest.approx([0.0, 0.0, expected], abs=1e-12)

"""The symbolic twins are the thesis's equations (with its misprints corrected and shown to be misprints)."""

import numpy as np
import pytest
import sympy as sp

from models import get_vehicle
from models.hovercraft import vessel_model
from tflsim.reproduce.printed import parse


def bracket(f: sp.Matrix, g: sp.Matrix, x: sp.Matrix) -> sp.Matrix:
    """Lie bracket [f, g] = (dg/dx) f - (df/dx) g, the convention of the thesis's (4.16)."""
    return sp.simplify(g.jacobian(x) * f - f.jacobian(x) * g)


def twin(name):
    sym = get_vehicle(name).symbolic()
    return sym, sym.x, sym.params


def assert_equal(a: sp.Matrix, b: sp.Matrix) -> None:
    assert sp.simplify(a - b) == sp.zeros(*a.shape)


def test_unicycle_is_4_1():
    sym, (x1, x2, x3), p = twin("unicycle")
    v = p["v"]
    assert_equal(sym.f, sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), 0]))
    assert_equal(sym.g, sp.Matrix([0, 0, 1]))
    assert_equal(sym.h, sp.Matrix([x1, x2]))
    # Section 4.1.2: ad_f g = col(v sin x3, -v cos x3, 0).
    assert_equal(bracket(sym.f, sym.g, sym.x), sp.Matrix([v * sp.sin(x3), -v * sp.cos(x3), 0]))


def test_car_is_4_6():
    sym, (x1, x2, x3, x4), p = twin("car")
    v, l = p["v"], p["l"]
    assert_equal(sym.f, sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), v / l * sp.tan(x4), 0]))
    assert_equal(sym.g, sp.Matrix([0, 0, 0, 1]))
    assert_equal(sym.h, sp.Matrix([x1, x2]))
    adfg = bracket(sym.f, sym.g, sym.x)
    # Section 4.2.1: ad_f g = -(v/l)(1 + tan^2 x4) d/dx3.
    assert_equal(adfg, sp.Matrix([0, 0, -v / l * (1 + sp.tan(x4) ** 2), 0]))
    # ad_f^2 g: the printed form is garbled ("... (1 + tan^2 x4) + d/dx1"); the
    # derived one is (v^2/l) sec^2 x4 (-sin x3, cos x3, 0, 0).
    sec2 = 1 + sp.tan(x4) ** 2
    assert_equal(
        bracket(sym.f, adfg, sym.x),
        sp.Matrix([-(v**2) / l * sp.sin(x3) * sec2, v**2 / l * sp.cos(x3) * sec2, 0, 0]),
    )
    # [g, ad_f g] = -(2v/l) sec^2 x4 tan x4 d/dx3 (printed with L for l).
    assert_equal(bracket(sym.g, adfg, sym.x), sp.Matrix([0, 0, -2 * v / l * sec2 * sp.tan(x4), 0]))


def test_hovercraft_is_4_11_at_thesis_choices():
    sym, (x1, x2, x3, x4), p = twin("hovercraft")
    v = p["v"]
    reduced = sym.f.subs({p["m33"]: 1, p["d33"]: 0})
    assert_equal(reduced, sp.Matrix([v * sp.cos(x3) - v * sp.sin(x3), v * sp.sin(x3) + v * sp.cos(x3), x4, 0]))
    assert_equal(sym.g.subs(p["m33"], 1), sp.Matrix([0, 0, 0, 1]))
    assert_equal(sym.h, sp.Matrix([x1, x2]))
    f, g = reduced, sp.Matrix([0, 0, 0, 1])
    adfg = bracket(f, g, sym.x)
    # The thesis prints ad_f g = +d/dx3; with its own bracket convention it is -d/dx3.
    assert_equal(adfg, sp.Matrix([0, 0, -1, 0]))
    # ad_f^2 g as printed (this one the thesis has right).
    assert_equal(
        bracket(f, adfg, sym.x),
        sp.Matrix([-v * sp.sin(x3) - v * sp.cos(x3), v * sp.cos(x3) - v * sp.sin(x3), 0, 0]),
    )


def test_hovercraft_reduction_from_vessel_model():
    """Surge and sway servoed to v with corrected preliminary feedbacks give (4.11)."""
    m, m33, d11, d22, d33, v, k1, k2 = sp.symbols("m m33 d11 d22 d33 v k1 k2", positive=True)
    x, f, G = vessel_model(m, m, m33, d11, d22, d33)
    _, _, _, x4, x5, x6 = x
    # u1, u2 of Section 4.3 with the stabilising sign of the k terms (printed: +k1, +k2)
    # and the Coriolis products of the vessel model.
    u1 = m * (d11 / m * x4 - x5 * x6 - k1 * (x4 - v))
    u2 = m * (x4 * x6 + d22 / m * x5 - k2 * (x5 - v))
    closed = f + G * sp.Matrix([u1, u2, 0])
    assert sp.simplify(closed[3] + k1 * (x4 - v)) == 0
    assert sp.simplify(closed[4] + k2 * (x5 - v)) == 0
    on_manifold = {x4: v, x5: v}
    assert sp.simplify(closed[5].subs(on_manifold) + d33 / m33 * x6) == 0
    # With the printed signs, x4 - v would grow: x4' = +k1 (x4 - v).
    printed_u1 = m * (d11 / m * x4 - x5 * x6 + k1 * (x4 - v))
    assert sp.simplify((f + G * sp.Matrix([printed_u1, 0, 0]))[3] - k1 * (x4 - v)) == 0


def test_the_vessel_models_yaw_row_reduces_to_the_twins_4_11_for_any_mass():
    """The project's vessel model at the thesis's reduction (m11 = m22 = m, m33 = 1, surge = sway = v)
    leaves the twin's (4.11) yaw row for every m; the printed (4.10) yaw row leaves (1 - m) v^2."""
    m, v, d11, d22, d33 = sp.symbols("m v d11 d22 d33", positive=True)
    x, f, G = vessel_model(m, m, sp.Integer(1), d11, d22, d33)
    hover, (*_, h4), p = twin("hovercraft")
    reduction = {x[3]: v, x[4]: v}
    reduced_yaw = (f[5] + G[5, 2] * sp.Symbol("u")).subs(reduction)
    twin_yaw = (hover.f[3] + hover.g[3] * sp.Symbol("u")).subs({h4: x[5], p["m33"]: 1, p["d33"]: d33})
    assert sp.simplify(reduced_yaw - twin_yaw) == 0
    printed = parse("F14", {str(s): s for s in (*x, m, d33)} | {"m11": m, "m22": m, "m33": sp.Integer(1)})
    assert sp.simplify(printed.subs(reduction) - f[5].subs(reduction) - (1 - m) * v**2) == 0


def test_trailer_is_4_13_corrected():
    sym, (x1, x2, x3, x4), p = twin("trailer")
    v, L = p["v"], p["L"]
    assert_equal(sym.f, sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), 0, v / L * sp.sin(x3 - x4)]))
    assert_equal(sym.g, sp.Matrix([0, 0, 1, 0]))
    assert_equal(sym.h, sp.Matrix([x1 - L * sp.cos(x4), x2 - L * sp.sin(x4)]))
    # (4.14): dh has full rank 2 everywhere.
    assert sym.h.jacobian(sym.x) == sp.Matrix([[1, 0, 0, L * sp.sin(x4)], [0, 1, 0, -L * sp.cos(x4)]])
    # (4.16) as printed.
    adfg = bracket(sym.f, sym.g, sym.x)
    assert_equal(adfg, sp.Matrix([v * sp.sin(x3), -v * sp.cos(x3), 0, -v / L * sp.cos(x3 - x4)]))
    # (4.20) as printed.
    assert_equal(
        bracket(sym.g, adfg, sym.x),
        sp.Matrix([v * sp.cos(x3), v * sp.sin(x3), 0, v / L * sp.sin(x3 - x4)]),
    )


def test_trailer_point_x0_of_section_4_4_2_implies_length_10():
    """H0 = gamma(h(x0)) and L_f H0 vanish at the thesis's x0 only for L = 10 m."""
    sym, x, p = twin("trailer")
    y1, y2 = sym.h
    H0 = y2 - 100 * sp.cos(y1 / 100)
    LfH0 = (sp.Matrix([H0]).jacobian(x) * sym.f)[0]
    x0 = dict(zip(x, [471.19040123, -0.060442363014, 0.78665447694, 0.78412668186]))
    values = {}
    for L in (1.0, 5.0, 10.0):
        subs = {**x0, p["L"]: L, p["v"]: 1.0}
        values[L] = (abs(float(H0.subs(subs))), abs(float(LfH0.subs(subs))))
    assert values[10.0][0] < 1e-7 and values[10.0][1] < 1e-7
    assert values[1.0][0] > 1e-3 and values[5.0][0] > 1e-3


def lie(h: sp.Expr, f: sp.Matrix, x: sp.Matrix) -> sp.Expr:
    return (sp.Matrix([h]).jacobian(x) * f)[0]


def test_unicycle_circle_law_terms_and_the_missing_2v():
    """Section 4.1.1: L_f^2 alpha = 2 v^2 and L_g L_f alpha = 2 v (x2 cos x3 - x1 sin x3) as printed,
    but L_f alpha = 2 v (x1 cos x3 + x2 sin x3): the printed law's k2 term lacks the factor 2 v."""
    sym, (x1, x2, x3), p = twin("unicycle")
    v = p["v"]
    alpha = x1**2 + x2**2 - 1
    lf = lie(alpha, sym.f, sym.x)
    assert sp.simplify(lf - 2 * v * (x1 * sp.cos(x3) + x2 * sp.sin(x3))) == 0
    assert sp.simplify(lie(lf, sym.f, sym.x) - 2 * v**2) == 0
    assert sp.simplify(lie(lf, sym.g, sym.x) - 2 * v * (x2 * sp.cos(x3) - x1 * sp.sin(x3))) == 0
    assert sp.simplify(lf - (x1 * sp.cos(x3) + x2 * sp.sin(x3))) != 0


def test_car_relative_degree_condition_4_7():
    """L_g L_f^2 gamma = (v^2/l) sec^2 x4 (gamma_2 cos x3 - gamma_1 sin x3), as (4.7) prints;
    the later printed u* repeats d gamma/d x2 where the second term needs d gamma/d x1."""
    sym, (x1, x2, x3, x4), p = twin("car")
    v, l = p["v"], p["l"]
    gamma = sp.Function("gamma")(x1, x2)
    lf = lie(gamma, sym.f, sym.x)
    assert lie(gamma, sym.g, sym.x) == 0 and sp.simplify(lie(lf, sym.g, sym.x)) == 0
    lglf2 = lie(lie(lf, sym.f, sym.x), sym.g, sym.x)
    g1, g2 = sp.diff(gamma, x1), sp.diff(gamma, x2)
    expected = v**2 / l * (1 + sp.tan(x4) ** 2) * (g2 * sp.cos(x3) - g1 * sp.sin(x3))
    assert sp.simplify(lglf2 - expected) == 0


def test_hovercraft_relative_degree_condition_4_12():
    sym, (x1, x2, x3, _), p = twin("hovercraft")
    v = p["v"]
    gamma = sp.Function("gamma")(x1, x2)
    lf2 = lie(lie(gamma, sym.f, sym.x), sym.f, sym.x)
    lglf2 = lie(lf2, sym.g, sym.x).subs(p["m33"], 1)
    g1, g2 = sp.diff(gamma, x1), sp.diff(gamma, x2)
    expected = v * (g2 * (sp.cos(x3) - sp.sin(x3)) - g1 * (sp.sin(x3) + sp.cos(x3)))
    assert sp.simplify(lglf2 - expected) == 0


def test_trailer_lf_h0_has_a_factor_v_the_printed_h1_omits():
    sym, (_, _, x3, x4), p = twin("trailer")
    v = p["v"]
    y1, y2 = sym.h
    H0 = y2 - 100 * sp.cos(y1 / 100)
    s = sp.sin(y1 / 100)
    printed = s * sp.cos(x3) + sp.sin(x3) - sp.sin(x3 - x4) * sp.cos(x4) + sp.sin(x3 - x4) * s * sp.sin(x4)
    assert sp.simplify(lie(H0, sym.f, sym.x) - v * printed) == 0
    assert lie(H0, sym.g, sym.x) == 0
    # L_g L_f H0 as printed (Section 4.4.2), factor v included there.
    c = sp.cos(x3 - x4)
    printed_lglf = v * (sp.cos(x3) - s * sp.sin(x3) - c * sp.cos(x4) + c * s * sp.sin(x4))
    assert sp.simplify(lie(lie(H0, sym.f, sym.x), sym.g, sym.x) - printed_lglf) == 0


@pytest.mark.parametrize("count", [9, 40])  # state by state, and vectorised
@pytest.mark.parametrize("name", ["unicycle", "car", "hovercraft", "trailer"])
def test_drifts_and_outputs_of_many_states_are_each_states(name, count):
    # The batch form (a vector env's restarts) against the one-state forms, at random states;
    # the unicycle's f has state-free entries, which come back as one number to broadcast.
    vehicle = get_vehicle(name)
    states = np.random.default_rng(4).normal(size=(count, vehicle.n)) * 3.0
    drifts, outputs = vehicle.drifts_and_outputs(states)
    assert drifts.shape == (count, vehicle.n) and outputs.shape == (count, 2)
    for x, f, y in zip(states, drifts, outputs):
        assert np.allclose(f, vehicle.fgh(x)[0], rtol=1e-14, atol=1e-14)
        assert np.allclose(y, vehicle.output(x), rtol=1e-14, atol=1e-14)
    one_drift, one_output = vehicle.drifts_and_outputs(states[:1])
    assert one_drift.shape == (1, vehicle.n) and one_output.shape == (1, 2)
    with pytest.raises(ValueError, match=r"states must be \(k, "):
        vehicle.drifts_and_outputs(states[0])
    with np.errstate(all="ignore"):  # a diverged state: numbers (NaN, inf), not math's domain error
        assert vehicle.drifts_and_outputs(np.full((2, vehicle.n), np.inf))[0].shape == (2, vehicle.n)

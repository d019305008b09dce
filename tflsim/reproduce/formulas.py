"""Printed formulas of Chapters 3 and 4 checked by derivation (the rows the figures do not cover).

Each row parses the printed expression from :mod:`tflsim.reproduce.printed` and compares it with
what tflsim derives from its symbolic twins (sympy) or computes with its path code; the verdict is
that comparison's outcome.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from controllers.lie import bracket, jet_symbol, lie_derivative
from controllers.synthesis import Y1, Y2, derive
from controllers.systems import example_3_5_1, example_3_5_2
from models import get_vehicle
from models.hovercraft import vessel_model
from paths import get_path
from paths.graph import GraphSpline
from tflsim.reproduce.claims import Claim, Reproduction, claims_panel, printed_claim, same
from tflsim.reproduce.claims import symbols_by_name as _names
from tflsim.reproduce.gridding import remark_4_4_1_claims
from tflsim.reproduce.printed import parse
from tflsim.reproduce.trailer_formulas import trailer_formula_claims
from tflsim.reproduce.unicycle_formulas import unicycle_formula_claims


def _foreign(printed, names: dict[str, sp.Basic]) -> list[str]:
    """Names in a printed expression that the model it is compared with does not have."""
    return sorted(str(s) for s in sp.sympify(printed).free_symbols if str(s) not in names)


def continuity_order(spline: GraphSpline, *, tolerance: float = 1e-9) -> int:
    """The largest k with y2(y1) and its first k derivatives continuous at every interior knot."""
    coefficients, knots = spline.graph_coefficients, spline.knots
    degree = coefficients.shape[1] - 1
    for k in range(degree + 1):
        for i in range(len(knots) - 2):
            left = np.polynomial.polynomial.polyder(coefficients[i], k) if k else coefficients[i]
            value = np.polynomial.polynomial.polyval(knots[i + 1] - knots[i], left)
            right = coefficients[i + 1, k] * math.factorial(k)
            if abs(value - right) > tolerance * max(1.0, abs(value)):
                return k - 1
    return degree


def _trailer_claims() -> list[Claim]:
    trailer = get_vehicle("trailer").symbolic()
    x, f, g = trailer.x, trailer.f, trailer.g
    names = _names(x, trailer.params)
    v = trailer.params["v"]
    printed_f = parse("F1", names)
    adfg = bracket(f, g, x)
    g_adfg = sp.simplify(bracket(g, adfg, x))
    printed_bracket = parse("F2", names)
    rank = sp.Matrix.hstack(g, adfg, g_adfg).subs(dict(zip(x, (0.3, -0.2, 0.7, 0.1)))).subs(v, 5).rank()
    h0 = sp.cos(Y1 / 100) * -100 + Y2
    h0 = h0.subs({Y1: trailer.h[0], Y2: trailer.h[1]}, simultaneous=True)
    lf_h0 = sp.simplify(lie_derivative(h0, f, x))
    printed_h0, printed_lf_h0 = parse("F9", names), parse("F10", names)
    return [
        printed_claim(
            "F1",
            f"the state has {len(x)} components (printed names not in it: {_foreign(printed_f, names)}); the "
            f"trailer-axle no-slip constraint gives x4' = {f[3]}; the MuJoCo model's no-slip servo reproduces it "
            "(benchmarks/conformance.py)",
            same(printed_f, f),
            "models/trailer.py twin compared with the printed drift",
        ),
        printed_claim(
            "F2",
            f"[g, ad_f g] = {list(g_adfg)}; rank of (g, ad_f g, [g, ad_f g]) at a test point = {rank}, so it is "
            "outside span{g, ad_f g}",
            same(printed_bracket, g_adfg) and rank == 3,
            "controllers.lie.bracket",
        ),
        printed_claim(
            "F9",
            f"H0 = gamma(h(x)) = {sp.simplify(h0)} (the trailer output (4.15)); the printed row is the tractor's "
            f"constraint: printed - H0 = {sp.simplify(printed_h0 - h0)}",
            same(printed_h0, h0),
            "models/trailer.py output h",
        ),
        printed_claim(
            "F10",
            f"L_f H0 = {lf_h0}; v times the printed row equals it: {same(v * printed_lf_h0, lf_h0)} (the same zero "
            "set, another function)",
            same(printed_lf_h0, lf_h0),
            "sympy Lie derivative of H0 along the twin's f",
        ),
    ]


def _unicycle_and_car_claims() -> tuple[list[Claim], dict[str, float]]:
    unicycle = get_vehicle("unicycle").symbolic()
    k1, k2 = sp.symbols("k1 k2", positive=True)
    u_names = _names(unicycle.x, unicycle.params, (k1, k2))
    law = derive(unicycle, gamma=Y1**2 + Y2**2 - 1)
    u_derived = (-law.drift - k1 * law.xi[0] - k2 * law.xi[1]) / law.gain
    u_printed = parse("F3", u_names)
    x1, x2, x3 = unicycle.x
    factor = sp.simplify(law.xi[1] / (x1 * sp.cos(x3) + x2 * sp.sin(x3)))

    car = get_vehicle("car").symbolic()
    jets = [jet_symbol((0,)), jet_symbol((1,))]
    c_names = _names(car.x, car.params, jets)
    car_law = derive(car)
    adfg = bracket(car.f, car.g, car.x)
    ad2 = sp.simplify(bracket(car.f, adfg, car.x))
    g_adfg = sp.simplify(bracket(car.g, adfg, car.x))
    printed_g_adfg = parse("F5", c_names)
    wheelbase = {sp.Symbol("L"): car.params["l"]}
    printed_gain = parse("F11", c_names)
    printed_power = parse("F4", c_names)
    claims = [
        printed_claim(
            "F3",
            f"u = (-L_f^2 alpha - k1 alpha - k2 L_f alpha) / L_g L_f alpha = {sp.simplify(u_derived)}; "
            f"k2 L_f alpha = k2 * {factor} * (x1 cos x3 + x2 sin x3): the printed law drops the factor {factor}",
            same(u_printed, u_derived),
            "controllers.synthesis.derive with alpha = x1^2 + x2^2 - 1",
        ),
        printed_claim(
            "F4",
            f"relative degree {car_law.relative_degree}: L_g L_f alpha is identically zero, the denominator is "
            f"L_g L_f^{car_law.relative_degree - 1} alpha_i",
            same(printed_power, car_law.relative_degree - 1),
            "controllers.synthesis.derive (abstract gamma)",
        ),
        printed_claim(
            "F11",
            f"L_g L_f^2 gamma = {sp.simplify(car_law.gain)} (g_1, g_2: partials of gamma by y1, y2); with L read "
            f"as the wheelbase l the printed one equals it: {same(printed_gain.subs(wheelbase), car_law.gain)}",
            same(printed_gain, car_law.gain),
            "controllers.synthesis.derive (abstract gamma)",
        ),
        printed_claim(
            "F12",
            f"ad_f^2 g = {list(ad2)}",
            same(parse("F12", c_names), ad2),
            "controllers.lie.bracket",
        ),
        printed_claim(
            "F5",
            f"[g, ad_f g] = {list(g_adfg)}; the car has no parameter L (printed names not in the model: "
            f"{_foreign(printed_g_adfg, c_names)}); with L read as l it holds: "
            f"{same(printed_g_adfg.subs(wheelbase), g_adfg)}",
            same(printed_g_adfg, g_adfg),
            "controllers.lie.bracket",
        ),
    ]
    numbers = {
        "unicycle_factor_is_2v": float(same(factor, 2 * unicycle.params["v"])),
        "car_relative_degree": float(car_law.relative_degree),
    }
    return claims, numbers


def _hovercraft_claims() -> list[Claim]:
    hover = get_vehicle("hovercraft").symbolic()
    p = hover.params
    h_names = _names(hover.x, p)
    f_h = hover.f.subs({p["m33"]: 1, p["d33"]: 0})
    g_h = hover.g.subs(p["m33"], 1)
    adfg_h = sp.simplify(bracket(f_h, g_h, hover.x))

    m11, m22, m33, d11, d22, d33 = sp.symbols("m11 m22 m33 d11 d22 d33", positive=True)
    x, f_vessel, G = vessel_model(m11, m22, m33, d11, d22, d33)
    k1, v = sp.symbols("k1 v", positive=True)
    v_names = _names(x, (m11, m22, m33, d11, d22, d33, k1, v))
    printed_rows = parse("F19", v_names)
    printed_yaw = parse("F14", v_names)
    m = sp.Symbol("m", positive=True)
    reduction = {m11: m, m22: m, m33: 1, d33: 0, x[3]: v, x[4]: v}
    # The printed surge row closed by the printed u1: the rate of the speed error x4 - v.
    u1 = parse("F7", v_names)
    surge = sp.simplify(printed_rows[0] + G[3, 0] * u1)
    error_rate = sp.simplify(sp.diff(surge, x[3]).subs(x[3], v))
    return [
        printed_claim(
            "F6",
            f"ad_f g = {list(adfg_h)} with the bracket convention used for the car and trailer ((4.16))",
            same(parse("F6", h_names), adfg_h),
            "controllers.lie.bracket on the twin at m33 = 1, d33 = 0",
        ),
        printed_claim(
            "F19",
            f"the surface-vessel model of the cited reference (models.hovercraft.vessel_model) has x4' = "
            f"{f_vessel[3]} + u1/m11, x5' = {f_vessel[4]} + u2/m22: Coriolis terms x5 x6 and x4 x6, not x4 x5",
            same(printed_rows, f_vessel[3:5, 0]),
            "models.hovercraft.vessel_model",
        ),
        printed_claim(
            "F14",
            f"at m11 = m22 = m, m33 = 1, d33 = 0, x4 = x5 = v the printed row leaves the drift "
            f"{sp.factor(printed_yaw.subs(reduction))}, so (4.11) would need m = 1; the vessel model's yaw row "
            f"{f_vessel[5]} reduces to {f_vessel[5].subs(reduction)}, (4.11) for any m",
            same(printed_yaw.subs(reduction), f_vessel[5].subs(reduction)),
            "models.hovercraft.vessel_model at the thesis's reduction",
        ),
        printed_claim(
            "F7",
            f"the printed u1 in the printed surge row gives x4' = {surge}: d(x4')/dx4 = {error_rate} at x4 = v, "
            "so the speed error grows for k1 > 0; -k1 (x4 - v) holds the speed (the MuJoCo model's surge and sway "
            "servos do this)",
            bool(sp.ask(sp.Q.negative(error_rate))),
            "sympy, the printed u1 in the printed (4.10) surge row",
        ),
    ]


def _graph_spline_claims() -> list[Claim]:
    graph = get_path("ontario-coarse")
    lower = int(parse("F13", {}))
    knots, a = graph.knots, graph.graph_coefficients
    points = graph.position(np.linspace(0.05, 0.95, 39) * graph.length)
    segment = np.clip(np.searchsorted(knots, points[:, 0], side="right") - 1, 0, len(knots) - 2)
    powers = np.arange(lower, a.shape[1])
    printed_sum = np.sum(a[segment][:, lower:] * (points[:, 0] - knots[segment])[:, None] ** powers, axis=1)
    worst = float(np.abs(points[:, 1] - printed_sum).max())

    hover = get_vehicle("hovercraft").symbolic()
    needed = derive(hover).relative_degree
    printed_degree = int(parse("F15", {}))
    points = graph.position(np.linspace(0.0, graph.length, 200))
    cubic = GraphSpline.fit(points[:, 0], points[:, 1], knots=len(knots), degree=printed_degree)
    smooth = continuity_order(cubic)
    return [
        printed_claim(
            "F13",
            f"on the path alpha_i with the sum from j = {lower} is off by up to {worst:.4g} m (at 39 points of "
            f"ontario-coarse): the segment's offset a_0^i belongs in alpha_i, as in (4.8)",
            worst < 1e-9,
            "paths.GraphSpline coefficients on the ontario-coarse spline",
        ),
        printed_claim(
            "F15",
            f"a least-squares graph spline of degree {printed_degree} through the same shore is C^{smooth} at its "
            f"knots; the hovercraft's law has relative degree {needed} and switches bumplessly only on C^{needed} "
            f"paths (tflsim's ontario-coarse is of degree {graph.degree})",
            smooth >= needed,
            "paths.GraphSpline.fit, controllers.synthesis.derive",
        ),
    ]


def _example_claims() -> list[Claim]:
    ex351 = example_3_5_1()
    names = _names(ex351.x)
    printed_f = parse("F16", names)
    printed_fields = parse("C3.5.10", names)
    adfg_from_printed = sp.simplify(bracket(printed_f, ex351.g, ex351.x))

    example = example_3_5_2()
    ex, ef, eg = example.x, example.f, example.g
    alpha = ex[3] * sp.exp(-ex[2])
    lglf2 = sp.simplify(lie_derivative(lie_derivative(lie_derivative(alpha, ef, ex), ef, ex), eg, ex))
    y = sp.Matrix(sp.symbols("y1:4", real=True))
    printed_gamma2, printed_dimension = parse("F17", _names(y))
    lam = sp.Symbol("lambda", real=True)
    path = {y[0]: 0, y[1]: lam, y[2]: 0}  # sigma(lambda) = col(0, lambda, 0), line 995
    on_path = sp.simplify(printed_gamma2.subs(path))
    return [
        printed_claim(
            "F16",
            f"(3.15) and every later step use f = {list(ex351.f)}: x1' = x3 + x1 u; with the printed (3.16), "
            f"ad_f g = {list(adfg_from_printed)}, not the printed (x3 - 1) d/dx1",
            same(printed_f, ex351.f) and same(adfg_from_printed, printed_fields[:, 1]),
            "controllers.systems.example_3_5_1, controllers.lie.bracket",
        ),
        printed_claim(
            "F17",
            f"the state has n = {example.n} components, so Gamma is in R^{example.n}; the printed gamma_2 on the "
            f"path sigma(lambda) = (0, lambda, 0) is {on_path}, not 0: the second constraint is y3 = x4",
            same(printed_dimension, example.n) and same(on_path, 0),
            "controllers.systems.example_3_5_2",
        ),
        printed_claim(
            "F8",
            f"L_g L_f^2 alpha = {lglf2} (still nonzero near Gamma*, so the conclusion stands)",
            same(parse("F8", _names(ex)), lglf2),
            "sympy Lie derivatives of alpha = x4 e^(-x3)",
        ),
        printed_claim(
            "F18",
            "the car's simulation results are Figure 4.7 (Figure 4.5 shows its coordinates)",
            None,
            "the thesis's figure captions",
        ),
    ]


def printed_formulas(*, reduced: bool = False) -> Reproduction:
    """Printed formulas of Chapters 3 and 4 against their derivation: the trailer's (4.13)-(4.17), (4.20),
    (4.21)'s fields, H1 and M1, the unicycle's and car's laws and brackets, the unicycle's (4.2), (4.3),
    Lemma 4.1.1 and (4.5), the hovercraft's (4.10) and feedbacks, the graph splines, and Examples 3.5.1
    and 3.5.2."""
    car_claims, numbers = _unicycle_and_car_claims()
    unicycle_claims, trailer_claims = unicycle_formula_claims(), trailer_formula_claims()
    gridding_claims = remark_4_4_1_claims(reduced=reduced)
    claims = [
        *_trailer_claims(),
        *trailer_claims,
        *gridding_claims,
        *car_claims,
        *unicycle_claims,
        *_hovercraft_claims(),
        *_graph_spline_claims(),
        *_example_claims(),
    ]

    return Reproduction("formulas", "Printed formulas of Chapters 3 and 4", claims, numbers, claims_panel(claims))

"""Printed formulas of Chapter 4 checked by derivation (the rows of docs/discrepancies.md that the
figures do not already cover), each recomputed here with sympy from the symbolic twins."""

from __future__ import annotations

import numpy as np
import sympy as sp
from matplotlib.figure import Figure

from controllers.lie import bracket, lie_derivative
from controllers.synthesis import Y1, Y2, derive
from controllers.systems import example_3_5_1, example_3_5_2
from models import get_vehicle
from paths import get_path
from tflsim.reproduce.claims import Claim, Reproduction, check


def printed_formulas(*, reduced: bool = False) -> Reproduction:
    """Equations (4.13), Section 4.1.1's law, Section 4.2 brackets and u_i, Section 4.3's ad_f g and
    preliminary feedbacks, (4.20), and Example 3.5.2's L_g L_f^2 alpha."""
    claims = []
    trailer = get_vehicle("trailer").symbolic()
    x3, x4 = trailer.x[2], trailer.x[3]
    v, L = trailer.params["v"], trailer.params["L"]
    row = sp.simplify(trailer.f[3] - v / L * sp.sin(x3 - x4))
    claims.append(
        Claim(
            "F1",
            "(4.13), trailer",
            "last row of f: (v/L) sin(x4 - x5)",
            f"the state has 4 components (no x5); the trailer-axle no-slip constraint gives (v/L) sin(x3 - x4) "
            f"(twin minus it: {row}); the MuJoCo model's no-slip servo reproduces it (benchmarks/conformance.py)",
            "differs",
            "models/trailer.py twin; open-loop conformance against scipy",
        )
    )
    adfg = bracket(trailer.f, trailer.g, trailer.x)
    g_adfg = sp.simplify(bracket(trailer.g, adfg, trailer.x) - trailer.f)
    claims.append(
        Claim(
            "F2",
            "(4.20), trailer",
            "[g, ad_f g] = v cos x3 d1 + v sin x3 d2 + (v/L) sin(x3 - x4) d4, not in span{g, ad_f g}",
            f"[g, ad_f g] - f = {list(g_adfg)}: it is the drift f, outside span{{g, ad_f g}}",
            check(all(e == 0 for e in g_adfg)),
            "controllers.lie.bracket",
        )
    )

    # Section 4.4.2's H1: the constraint on the trailer's output, and L_f H0 with its factor v.
    y = trailer.h
    h0 = y[1] - 100 * sp.cos(y[0] / 100)
    lf_h0 = sp.simplify(lie_derivative(h0, trailer.f, trailer.x))
    scaled = sp.simplify(lf_h0 / v)
    claims.append(
        Claim(
            "F9",
            "Section 4.4.2, H1 first row",
            "x2 - 100 cos(x1 / 100)",
            f"H0 = gamma(h(x)) = {sp.simplify(h0)}: the printed row is the tractor's constraint, not the trailer "
            "output's (4.15)",
            "differs",
            "models/trailer.py output h",
        )
    )
    claims.append(
        Claim(
            "F10",
            "Section 4.4.2, H1 second row",
            "L_f H0 printed without a factor v",
            f"L_f H0 = v * ({scaled}); the printed row is L_f H0 / v: the same zero set, another function",
            "differs" if sp.simplify(sp.diff(scaled, v)) == 0 else "reproduced",
            "sympy Lie derivative",
        )
    )

    unicycle = get_vehicle("unicycle").symbolic()
    u1, u2, u3 = unicycle.x
    law = derive(unicycle, gamma=Y1**2 + Y2**2 - 1)
    factor = sp.simplify(law.xi[1] / (u1 * sp.cos(u3) + u2 * sp.sin(u3)))
    claims.append(
        Claim(
            "F3",
            "Section 4.1.1, unicycle law",
            "numerator term k2 (x1 cos x3 + x2 sin x3)",
            f"k2 L_f alpha = k2 * {factor} * (x1 cos x3 + x2 sin x3): the factor {factor} is dropped",
            check(factor == 1),
            "controllers.synthesis.derive with alpha = x1^2 + x2^2 - 1",
        )
    )

    car = get_vehicle("car").symbolic()
    c4 = car.x[3]
    cv, cl = car.params["v"], car.params["l"]
    car_law = derive(car)
    claims.append(
        Claim(
            "F4",
            "Section 4.2.2, car u_i",
            "denominator L_g L_f alpha_i",
            f"relative degree {car_law.relative_degree}: L_g L_f alpha is identically zero, the denominator is "
            "L_g L_f^2 alpha_i",
            check(car_law.relative_degree == 2),
            "controllers.synthesis.derive (abstract gamma)",
        )
    )
    claims.append(
        Claim(
            "F11",
            "Section 4.2.1, car u* (4.7)",
            "denominator (v^2/L)(dgamma/dx2 cos x3 - dgamma/dx2 sin x3) sec^2 x4",
            f"L_g L_f^2 alpha = {sp.simplify(car_law.gain)} (g_k: partials of gamma): the second partial is "
            "d/dy1 and the wheelbase is l",
            "differs",
            "controllers.synthesis.derive (abstract gamma)",
        )
    )
    car_adfg = bracket(car.f, car.g, car.x)
    car_ad2 = sp.simplify(bracket(car.f, car_adfg, car.x))
    claims.append(
        Claim(
            "F12",
            "Section 4.2.1, car ad_f^2 g",
            "-(v^2/l) sin x3 (1 + tan^2 x4) + d/dx1 + ... (garbled)",
            f"ad_f^2 g = {list(car_ad2)} = (v^2/l) sec^2 x4 (-sin x3 d/dx1 + cos x3 d/dx2)",
            "differs",
            "controllers.lie.bracket",
        )
    )
    g_car = sp.simplify(
        bracket(car.g, car_adfg, car.x) + 2 * cv / cl * (1 + sp.tan(c4) ** 2) * sp.tan(c4) * sp.Matrix([0, 0, 1, 0])
    )
    derived = all(e == 0 for e in g_car)
    claims.append(
        Claim(
            "F5",
            "Section 4.2.1, car [g, ad_f g]",
            "-(2v/L) sec^2 x4 tan x4 d/dx3",
            "-(2v/l) sec^2 x4 tan x4 d/dx3 with the wheelbase l; the car has no parameter L"
            + ("" if derived else " (and the derived bracket is not of that form)"),
            "differs",
            "controllers.lie.bracket",
        )
    )

    hover = get_vehicle("hovercraft").symbolic()
    p = hover.params
    f_h = hover.f.subs({p["m33"]: 1, p["d33"]: 0})
    g_h = hover.g.subs(p["m33"], 1)
    adfg_h = sp.simplify(bracket(f_h, g_h, hover.x))
    claims.append(
        Claim(
            "F6",
            "Section 4.3.1, hovercraft ad_f g",
            "+d/dx3",
            f"ad_f g = {list(adfg_h)} with the bracket convention used for the car and trailer ((4.16))",
            check(adfg_h[2] == 1),
            "controllers.lie.bracket",
        )
    )
    k, t = sp.symbols("k t", positive=True)
    speed = sp.Function("x4")
    printed_loop = sp.dsolve(sp.Eq(speed(t).diff(t), k * (speed(t) - v)), speed(t)).rhs
    grows = sp.limit(sp.diff(printed_loop, t) / (printed_loop - v), t, sp.oo) == k  # e^(+k t)
    claims.append(
        Claim(
            "F7",
            "Section 4.3, preliminary feedbacks u1, u2",
            "+ k1 (x4 - v), + k2 (x5 - v)",
            "as printed x4' = +k1 (x4 - v): the speed error grows as e^(k1 t); - k1 (x4 - v) holds the speed "
            f"(the MuJoCo model's surge and sway servos do this); solution {printed_loop}",
            "differs" if grows else "reproduced",
            "closed-form solution of the printed error dynamics",
        )
    )

    example = example_3_5_2()
    ex, ef, eg = example.x, example.f, example.g
    alpha = ex[3] * sp.exp(-ex[2])
    lglf2 = sp.simplify(lie_derivative(lie_derivative(lie_derivative(alpha, ef, ex), ef, ex), eg, ex))
    printed = -sp.exp(-ex[2]) + ex[2] * sp.exp(-ex[2])
    claims.append(
        Claim(
            "F8",
            "Example 3.5.2",
            "L_g L_f^2 alpha = -e^(-x3) + x3 e^(-x3)",
            f"L_g L_f^2 alpha = {lglf2} (the opposite sign; still nonzero near Gamma*, so the conclusion stands)",
            check(sp.simplify(lglf2 - printed) == 0),
            "sympy Lie derivatives of alpha = x4 e^(-x3)",
        )
    )

    # (4.9): alpha_i = y2 - sum_j a_j^i (y1 - knot_i)^j, printed from j = 1.
    graph = get_path("ontario-coarse")
    points = graph.position(np.linspace(0.1, 0.9, 9) * graph.length)
    with_a0 = max(abs(graph.implicit(p, kind="graph").value) for p in points)
    a0 = graph.graph_coefficients[:, 0]
    claims.append(
        Claim(
            "F13",
            "(4.9), graph splines",
            "alpha_i = y2 - sum from j = 1 of a_j^i (y1 - knot_i)^j",
            f"with j from 0 (the segment's offset a_0^i, as in (4.8)) alpha_i vanishes on the path (max |alpha| = "
            f"{with_a0:.1e} m at 9 points); dropping a_0^i shifts it by |a_0| up to {np.abs(a0).max():.4g} m",
            "differs" if np.abs(a0).max() > 1e-9 and with_a0 < 1e-6 else "reproduced",
            "paths.GraphSpline on the ontario-coarse spline",
        )
    )
    # (4.10)'s yaw row at the reduction of Section 4.3 (m11 = m22 = m, m33 = 1, surge = sway = v).
    m, speed = sp.symbols("m v", positive=True)
    printed_yaw = sp.simplify((m / m - m / 1) * speed * speed)
    claims.append(
        Claim(
            "F14",
            "(4.10), hovercraft yaw row",
            "(m11/m22 - m22/m33) x4 x5, reducing to (4.11)",
            f"at m11 = m22 = m, m33 = 1, x4 = x5 = v it leaves the drift {printed_yaw}: (4.11) needs m = 1; the "
            "vessel model's (m11 - m22)/m33 x4 x5 vanishes and gives (4.11) for any m",
            "differs" if printed_yaw != 0 else "reproduced",
            "sympy",
        )
    )
    claims.append(
        Claim(
            "F15",
            "Section 4.3.2",
            "the coastline is 'a cubic spline with 3 knots', while the section requires C^3 "
            "splines for bumpless switching",
            f"a cubic is only C^2; tflsim's ontario-coarse is a quartic graph spline (degree {graph.degree})",
            "differs",
            "paths.GraphSpline",
        )
    )

    # Text misprints, each checked against the system the rest of the example uses.
    ex351 = example_3_5_1()
    claims.append(
        Claim(
            "F16",
            "Example 3.5.1, (3.16)",
            "x1' = x2 + x1 u",
            f"(3.15) and every later step use f = {list(ex351.f)}: x1' = x3 + x1 u",
            "differs",
            "controllers.systems.example_3_5_1 reproduces the example's Gamma*, ad_f g and alpha (C3.5.1*)",
        )
    )
    claims.append(
        Claim(
            "F17",
            "Example 3.5.2, (3.18)",
            "Gamma subset of R^3; gamma_2 := y2",
            f"the state has n = {example.n} components, so Gamma is in R^4; the second constraint is on y3 = x4",
            "differs",
            "controllers.systems.example_3_5_2",
        )
    )
    claims.append(
        Claim(
            "F18",
            "Section 4.2.2",
            "'Figure 4.5 presents various simulation results'",
            "the car's simulation results are Figure 4.7 (Figure 4.5 shows the car's coordinates)",
            "differs",
            "the thesis's figure list",
        )
    )

    def draw(figure: Figure) -> None:
        axes = figure.subplots()
        axes.axis("off")
        text = "\n".join(f"{c.id} [{c.verdict}] {c.where}: {c.tflsim[:110]}" for c in claims)
        axes.text(0.0, 1.0, text, va="top", family="monospace", fontsize=7)

    numbers = {
        "unicycle_factor_is_2v": float(sp.simplify(factor - 2 * unicycle.params["v"]) == 0),
        "car_relative_degree": float(car_law.relative_degree),
    }
    return Reproduction("formulas", "Printed formulas of Chapters 3 and 4", claims, numbers, draw)

"""The unicycle's printed formulas of Section 4.1 checked by derivation: T Gamma* and x0, the
s-coordinates (4.2) and alpha = s2 (4.3) of Theorem 3.1.4's construction, and Lemma 4.1.1's
derivatives and (4.5).
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from controllers.lie import bracket, jet_symbols, lie_derivative
from controllers.synthesis import Y1, Y2, derive
from models import get_vehicle
from tflsim.reproduce.claims import Claim, printed_claim, same, symbols_by_name
from tflsim.reproduce.flows import compose_flows
from tflsim.reproduce.gamma_star import RADIUS, THETA, circle_gamma_star
from tflsim.reproduce.printed import parse


def tangent_field(alpha: sp.Expr, lf_alpha: sp.Expr, x: sp.Matrix) -> sp.Matrix:
    """The field spanning T Gamma* = ker d(alpha, L_f alpha) of a 3-state system, scaled to a unit
    d/dx3 component: d alpha x d(L_f alpha) / its third entry (valid where that entry is nonzero)."""
    normal = sp.Matrix([alpha]).jacobian(x).T.cross(sp.Matrix([lf_alpha]).jacobian(x).T)
    return sp.simplify(normal / normal[2])


def _coordinates() -> list[Claim]:
    sym = get_vehicle("unicycle").symbolic()
    x, f, g, v = sym.x, sym.f, sym.g, sym.params["v"]
    law = derive(sym, gamma=Y1**2 + Y2**2 - 1)
    alpha, lf_alpha = law.xi
    H = sp.Matrix(law.xi)
    components = [c.subs(RADIUS, 1) for c in circle_gamma_star("unicycle")]
    x0 = components[0].subs(THETA, 0)  # the forward component over (1, 0)
    names = symbols_by_name(x, sym.params)

    printed = parse("V1", names)
    printed_field, printed_x0 = printed[0, :].T, printed[1, :].T
    on_gamma_star = [
        sp.simplify((H.jacobian(x) * printed_field).subs(dict(zip(x, c)), simultaneous=True)) for c in components
    ]
    tangent_ok = all(same(r, sp.zeros(2, 1)) for r in on_gamma_star) and printed_field != sp.zeros(3, 1)
    x0_value = H.subs(dict(zip(x, printed_x0)))

    # (4.2): F is the composition iff it starts at x0 and solves each flow's ODE in its own coordinate.
    s = sp.symbols("s1:4", real=True)
    F = parse("V2", symbols_by_name(names, s))
    field = tangent_field(alpha, lf_alpha, x)
    adfg = bracket(f, g, x)

    def at(vector: sp.Matrix, point: sp.Matrix) -> sp.Matrix:
        return vector.subs(dict(zip(x, point)), simultaneous=True)

    residuals = [
        F.subs(dict.fromkeys(s, 0)) - x0,
        F.diff(s[2]) - at(g, F),
        (F.diff(s[1]) - at(adfg, F)).subs(s[2], 0),
        (F.diff(s[0]) - at(field, F)).subs({s[1]: 0, s[2]: 0}),
    ]
    flows_ok = all(same(r, sp.zeros(3, 1)) for r in residuals)
    det = sp.factor(sp.simplify(F.jacobian(s).det()))
    circle = sp.simplify(alpha.subs(dict(zip(x, F))).subs(s[1], 0))
    local = det.subs(s[1], 0) != 0 and circle == 0

    # (4.3): the printed s2(x) at x = F(s) by numeric flows from x0 must give back s2.
    s2 = parse("V3", names)
    rng = np.random.default_rng(4)
    errors = []
    for speed in (1.5, -1.5):
        fields = [e.subs(v, speed) for e in (field, adfg, g)]
        for _ in range(4):
            times = rng.uniform(-1.0, 1.0, 3) * (1.0, 0.4 / abs(speed), 1.0)  # |v s2| < 1: x0's branch
            point = compose_flows(fields, times, x, [float(c) for c in x0])
            errors.append(abs(float(s2.subs(v, speed).subs(dict(zip(x, point)))) - times[1]))
    inverse_error = max(errors)
    lg, lglf = sp.simplify(lie_derivative(s2, g, x)), lie_derivative(lie_derivative(s2, f, x), g, x)
    lglf_x0 = sp.simplify(lglf.subs(dict(zip(x, x0))))
    parallel = sp.simplify(sp.Matrix([s2]).jacobian(x).T.cross(sp.Matrix([alpha]).jacobian(x).T))
    theorem_ok = lg == 0 and lglf_x0 != 0 and parallel == sp.zeros(3, 1)
    return [
        printed_claim(
            "V1",
            f"H = (alpha, L_f alpha) = ({alpha}, {lf_alpha}); dH X on Gamma*'s components: "
            f"{[list(r) for r in on_gamma_star]}; H(x0) = {list(x0_value)}",
            tangent_ok and same(x0_value, sp.zeros(2, 1)),
            "controllers.synthesis.derive on the unit circle; gamma_star.circle_gamma_star",
        ),
        printed_claim(
            "V2",
            f"with X = {list(field)} (T Gamma*, unit d/dx3 part), ad_f g = {list(adfg)}, g = e3: the printed F "
            f"starts at x0 = {list(x0)} and solves each flow's ODE: {flows_ok}; det dF/ds = {det}, nonzero near "
            f"s2 = 0 (a local diffeomorphism about Gamma*), and alpha(F(s1, 0, s3)) = {circle}: s2 = 0 is the "
            "cylinder Gamma, s2 = s3 = 0 is Gamma*",
            flows_ok and local,
            "controllers.lie.bracket; ODE residuals of F by sympy",
        ),
        printed_claim(
            "V3",
            f"F(s) by numeric flows of X, ad_f g, g from x0 (v = +-1.5, 8 seeded s with |v s2| < 1, x0's branch): "
            f"max |s2(F(s)) - s2| = {inverse_error:.1e}; L_g s2 = {lg}, L_g L_f s2(x0) = {lglf_x0} (relative degree "
            "2), d s2 x d alpha = 0: the same codistribution as alpha = x1^2 + x2^2 - 1 (s2 is not smooth at "
            "x1 = x2 = 0)",
            inverse_error < 1e-8 and theorem_ok,
            "tflsim.reproduce.flows.compose_flows, sympy Lie derivatives",
        ),
    ]


def _lemma_4_1_1() -> list[Claim]:
    sym = get_vehicle("unicycle").symbolic()
    x3, v = sym.x[2], sym.params["v"]
    law = derive(sym)
    names = symbols_by_name(sym.x, sym.params, jet_symbols(2))
    derived = sp.Matrix([law.xi[1], law.drift, law.gain])
    printed = parse("V4", names)
    rows = ["alpha'", "L_f^2 gamma", "L_g L_f gamma"]
    wrong = [rows[i] for i in range(3) if not same(printed[i], derived[i])]
    heading = parse("V5", names)
    g_1 = names["g_1"]
    # The zero set of L_g L_f gamma is tan x3 = tan(printed) (g_1 cos x3 != 0 there): printed + k pi.
    factored = v * g_1 * sp.cos(x3) * (sp.tan(heading) - sp.tan(x3))
    return [
        printed_claim(
            "V4",
            f"alpha' = {law.xi[1]}, L_f^2 gamma = {sp.factor(law.drift)}, L_g L_f gamma = {law.gain}; printed rows "
            f"that differ: {wrong or 'none'}",
            same(printed, derived),
            "controllers.synthesis.derive (abstract gamma)",
        ),
        printed_claim(
            "V5",
            f"L_g L_f gamma = {law.gain} = v (-sin x3, cos x3).grad gamma = v g_1 cos x3 (tan(printed) - tan x3): "
            "zero where the heading is along the normal grad gamma, x3 = printed + k pi (the printed arctan is the "
            "branch in (-pi/2, pi/2)); on Gamma* the heading is tangent, so never there (V6)",
            same(law.gain, factored),
            "controllers.synthesis.derive (abstract gamma)",
        ),
    ]


def unicycle_formula_claims() -> list[Claim]:
    """V1-V5: the unicycle's T Gamma*, x0, (4.2), (4.3), Lemma 4.1.1's derivatives and (4.5)."""
    return [*_coordinates(), *_lemma_4_1_1()]

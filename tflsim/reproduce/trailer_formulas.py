"""The 1-trailer's printed formulas of Section 4.4 checked by derivation: the output Jacobian (4.14),
the brackets (4.16), (4.17) and the fields v3, v4 of (4.21), the rank of dH1 behind M1 = M1^c,
the distribution D of Corollary 3.3.5 and the quantity Fig. 4.14 plots.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from controllers.analysis import numeric_function, zero_dynamics
from controllers.lie import ad, bracket, lie_derivative
from controllers.synthesis import Y1, Y2
from controllers.systems import vehicle_system
from models import get_vehicle
from tflsim.reproduce.claims import Claim, printed_claim, same, symbols_by_name
from tflsim.reproduce.printed import parse


def _brackets() -> list[Claim]:
    trailer = get_vehicle("trailer").symbolic()
    x, f, g, h = trailer.x, trailer.f, trailer.g, trailer.h
    names = symbols_by_name(x, trailer.params)
    dh = h.jacobian(x)
    minor = sp.simplify(dh[:, :2].det())  # columns d/dx1, d/dx2
    adfg = bracket(f, g, x)
    ad2 = sp.simplify(ad(f, g, x, 2))
    g_adfg = sp.simplify(bracket(g, adfg, x))
    fields = parse("V22", names)
    v3, v4 = fields[:, 0], fields[:, 1]
    span = sp.simplify(sp.Matrix.hstack(g, adfg, v3, v4).det())
    return [
        printed_claim(
            "V16",
            f"dh = {dh.tolist()}; its d/dx1, d/dx2 minor is {minor}, so rank dh = 2 at every x",
            same(parse("V16", names), dh) and minor.is_nonzero is True,
            "models/trailer.py output h",
        ),
        printed_claim(
            "V17",
            f"ad_f g = {list(adfg)} (from the corrected (4.13); the printed one has no x4 in its last row)",
            same(parse("V17", names), adfg),
            "controllers.lie.bracket",
        ),
        printed_claim(
            "V18",
            f"ad_f^2 g = {list(ad2)}",
            same(parse("V18", names), ad2),
            "controllers.lie.ad",
        ),
        printed_claim(
            "V22",
            f"-[g, ad_f g] = {list(-g_adfg)}, -ad_f^2 g = {list(-ad2)}; det(g, ad_f g, v3, v4) = {span}: inv D = R^4",
            same(v3, -g_adfg) and same(v4, -ad2) and span != 0,
            "controllers.lie.bracket",
        ),
    ]


def _singular_point(rows: sp.Matrix, x: sp.Matrix, *, trailer_heading: float) -> np.ndarray | None:
    """A point of M1 = {H0 = L_f H0 = 0} on the set where the bodies are square (x3 - x4 = pi/2) with
    rank dH1 < 2, for the given trailer heading x4 (rad); ``None`` if the set is not in M1."""
    square = {x[2]: x[3] + sp.pi / 2}
    if sp.simplify(rows[1].subs(square)) != 0:
        return None
    # On that set H0 = 0 fixes x2; the minor of dH1 by d/dx2, d/dx3 then vanishes at one x1 near the path.
    x2 = sp.solve(rows[0], x[1])[0]
    jacobian = rows.jacobian(x)
    minor = (jacobian[0, 1] * jacobian[1, 2] - jacobian[0, 2] * jacobian[1, 1]).subs(square).subs(x[1], x2)
    minor = minor.subs(x[3], trailer_heading)
    x1 = float(sp.nsolve(minor, x[0], 0.0))
    point = {x[0]: x1, x[3]: trailer_heading}
    return np.array([x1, float(x2.subs(point)), trailer_heading + np.pi / 2, trailer_heading])


def _gamma_star_claims() -> list[Claim]:
    vehicle = get_vehicle("trailer")
    x0 = tuple(float(c) for c in parse("C4.8", {}))
    system = vehicle_system(vehicle, Y2 - 100 * sp.cos(Y1 / 100), x0)
    x, f, g = system.x, system.f, system.g
    h0 = system.constraints[0]
    h1 = sp.Matrix([h0, lie_derivative(h0, f, x)])
    point = _singular_point(h1, x, trailer_heading=0.3)
    jacobian = numeric_function(h1.jacobian(x), x)
    rank_at_x0 = int(np.linalg.matrix_rank(jacobian(x0), tol=1e-9))
    if point is None:
        lowest, where = rank_at_x0, "no square point on M1"
    else:
        lowest = int(np.linalg.matrix_rank(jacobian(point), tol=1e-9))
        residual = float(np.abs(numeric_function(h1, x)(point)).max())
        where = f"at x = {np.round(point, 4).tolist()} (x3 - x4 = pi/2, |H1| = {residual:.0e})"
    printed_rank = parse("V19", {})

    rows, _ = zero_dynamics(system)
    n_star = system.n - len(rows)
    highest = system.n - n_star - 2  # (3.12): D = span{g, ..., ad_f^(n - n* - 2) g}
    printed_power = parse("V20", {})
    printed_d = [g, *(ad(f, g, x, k) for k in range(1, int(printed_power) + 1))]
    at_x0 = dict(zip(x, x0))
    d_rank = sp.Matrix.hstack(*printed_d).subs(at_x0).rank()
    model = vehicle.symbolic()
    lglf2_h = [sp.simplify(lie_derivative(lie_derivative(lie_derivative(c, model.f, model.x), model.f, model.x),
                                          model.g, model.x)) for c in model.h]  # fmt: skip
    return [
        printed_claim(
            "V19",
            f"rank dH1 = {rank_at_x0} at x0 but {lowest} {where}: L_f H0 = 0 holds on the whole set where the "
            "bodies are square, a second branch of M1 crossing the branch of x0 where dH1 drops rank, so M1 = M1^c "
            "only near x0 (where the algorithm uses it)",
            same(printed_rank, lowest),
            "sympy, numpy rank of dH1 (L = 10 m, v = 5 m/s)",
        ),
        printed_claim(
            "V20",
            f"n = {system.n}, n* = {n_star} (zero-dynamics algorithm): (3.12) takes D = span{{g, ..., "
            f"ad_f^{highest} g}}, as line 1564 does (span{{g, ad_f g}}); with ad_f^{highest + 1} g in D, condition "
            f"(2) of Theorem 3.3.3 fails by construction; the printed D has rank {d_rank} at x0 and inv D = R^4 "
            "either way (C4.14)",
            same(printed_power, highest),
            "controllers.analysis.zero_dynamics, controllers.lie.ad",
        ),
        printed_claim(
            "V21",
            f"the text (line 1532) and tflsim (C4.11) plot L_g L_f^2 H0, H0 = gamma o h (a number); L_g L_f^2 h "
            f"is the 2-vector {lglf2_h}",
            None,
            "the thesis's text around Fig. 4.14",
        ),
    ]


def trailer_formula_claims() -> list[Claim]:
    """V16-V22: (4.14), (4.16), (4.17), (4.21)'s v3 and v4, the rank of dH1, D and Fig. 4.14."""
    return [*_brackets(), *_gamma_star_claims()]

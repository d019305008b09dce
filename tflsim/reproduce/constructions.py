"""Sections 3.1, 3.3 and 3.4 reproduced: the normal-form construction (3.1), the output of
Theorem 3.1.4, and (in :mod:`tflsim.reproduce.conditions`) the local and global conditions, all on
the thesis's examples and the systems of :mod:`tflsim.reproduce.cases`.

(3.1) is run as printed: a, b, f~, g~, tau_i, lambda_i derived in sympy from alpha, and phi(x) by
composing the flows of the tau_i numerically (scipy) with the printed flow times; phi(x) must land
on Gamma* and T = (phi, lambda) must be a local diffeomorphism there.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from controllers.analysis import numeric_function
from controllers.lie import ad, lie_derivative
from controllers.synthesis import identically_zero
from tflsim.reproduce.cases import Case, cases, near_points, rank
from tflsim.reproduce.claims import Claim, Reproduction, claims_panel, printed_claim, same
from tflsim.reproduce.conditions import condition_claims
from tflsim.reproduce.flows import compose_flows
from tflsim.reproduce.printed import parse


def normal_form_fields(case: Case) -> tuple[list[sp.Matrix], list[sp.Expr]]:
    """(3.1)'s ingredients for ``case.alpha``: the fields ad_f~^(i-1) g~ (unsigned, i = 1..r) and
    lambda_i = L_f~^(i-1) alpha, with f~ = f + g a, g~ = g b, a = -L_f^r alpha / L_g L_f^(r-1) alpha,
    b = 1 / L_g L_f^(r-1) alpha."""
    x, f, g, alpha, r = case.system.x, case.system.f, case.system.g, case.alpha, case.r
    lie = [alpha]
    for _ in range(r):
        lie.append(lie_derivative(lie[-1], f, x))
    coefficient = lie_derivative(lie[r - 1], g, x)
    f_tilde, g_tilde = f - g * lie[r] / coefficient, g / coefficient
    fields = [ad(f_tilde, g_tilde, x, k) for k in range(r)]
    lambdas = [alpha]
    for _ in range(r - 1):
        lambdas.append(lie_derivative(lambdas[-1], f_tilde, x))
    return fields, lambdas


def _construction_case(
    case: Case, sign_of: sp.Expr, i_symbol: sp.Symbol, phi_signs: sp.Matrix, near: np.ndarray
) -> tuple[float, float, int]:
    """(3.1) on one case with the printed signs: (max |L_tau_i lambda_j - delta_(i+j,r+1)| near Gamma*,
    max |H(phi(x))| near Gamma*, rank of dT at x0)."""
    x, r = case.system.x, case.r
    fields, lambdas = normal_form_fields(case)
    tau = [sign_of.subs(i_symbol, i + 1) * field for i, field in enumerate(fields)]
    # L_tau_i lambda_j = delta_{i+j, r+1} for i + j <= r + 1 (what makes each flow cancel one lambda).
    table = sp.Matrix(r, r, lambda i, j: lie_derivative(lambdas[j], tau[i], x) if i + j <= r - 1 else 0)
    table_fn = numeric_function(table, x)
    target = np.array([[1.0 if i + j == r - 1 else 0.0 for j in range(r)] for i in range(r)])
    duality = float(max(np.abs(table_fn(p) - target).max() for p in near))
    lambda_fn = numeric_function(sp.Matrix(lambdas), x)
    rows_fn = numeric_function(sp.Matrix(case.rows), x)
    signs = [phi_signs[0]] * (r - 1) + [phi_signs[1]]  # the time sign of lambda_1 .. lambda_r

    def phi(p: np.ndarray) -> np.ndarray:
        times = lambda_fn(p).ravel()
        # tau_1 is flowed first, for (sign) lambda_r(x); tau_r last, for (sign) lambda_1(x).
        return compose_flows(tau, [float(signs[r - 1 - k]) * times[r - 1 - k] for k in range(r)], x, p)

    landing = float(max(np.abs(rows_fn(phi(p))).max() for p in near))
    # T = (z(phi(x)), lambda(x)) with z the tangent coordinate of Gamma* at x0: its Jacobian at x0.
    x0, tangent = case.points[0], case.tangent(case.points[0])

    def chart(p: np.ndarray) -> np.ndarray:
        return np.concatenate([tangent.T @ (phi(p) - x0), lambda_fn(p).ravel()])

    step = 1e-5
    jacobian = np.column_stack([(chart(x0 + step * e) - chart(x0 - step * e)) / (2 * step) for e in np.eye(case.n)])
    return duality, landing, rank(jacobian)


def _construction_claims(chosen: list[Case], *, samples: int, seed: int) -> tuple[list[Claim], dict[str, float]]:
    i_symbol = sp.Symbol("i")
    sign_of, phi_signs = parse("T1", {"i": i_symbol}), parse("T2", {})
    results = [_construction_case(c, sign_of, i_symbol, phi_signs, near_points(c, samples, 0.1, seed)) for c in chosen]
    duality, landing, ranks = (list(v) for v in zip(*results))
    numbers = {f"phi_distance_{c.name}": d for c, d in zip(chosen, landing)}
    names = ", ".join(c.name for c in chosen)
    claims = [
        printed_claim(
            "T1",
            f"with tau_i = ({sign_of}) ad_f~^(i-1) g~: max |L_tau_i lambda_j - delta_(i+j, r+1)| (i + j <= r + 1) "
            f"at {samples} points near Gamma* = {', '.join(f'{d:.1e}' for d in duality)} ({names})",
            max(duality) < 1e-8,
            "sympy Lie derivatives of a, b, f~, g~ derived from each alpha; evaluated numerically",
        ),
        printed_claim(
            "T2",
            f"phi(x) with the printed flow times: max distance of phi(x) from Gamma* (|H(phi(x))|) at {samples} "
            f"points near Gamma* = {', '.join(f'{d:.1e}' for d in landing)}; rank of dT at x0 = {ranks} "
            f"(n = {[c.n for c in chosen]}) ({names}); the innermost flow needs -lambda_(n-n*)(x), and the "
            "composition is applied to x",
            max(landing) < 1e-7 and ranks == [c.n for c in chosen],
            "flows of tau_i composed numerically (scipy DOP853, rtol 1e-11); dT by central differences",
        ),
    ]
    return claims, numbers


def _example_3_1_1_claim(case: Case) -> Claim:
    _, lambdas = normal_form_fields(case)
    printed = parse("T3", {str(s): s for s in case.system.x})
    return printed_claim(
        "T3",
        f"(lambda_1, lambda_2) = (alpha, L_f~ alpha) = ({lambdas[0]}, {sp.simplify(lambdas[1])}): the third row "
        f"is L_f alpha = {sp.simplify(lambdas[1])} (Gamma* is x3 = 6, C3.2)",
        same(printed, sp.Matrix(lambdas)),
        "sympy Lie derivatives",
    )


def _theorem_3_1_4_claims(chosen: list[Case]) -> list[Claim]:
    """Lines 576 and 584 on the output alpha = s_{n*+1} constructed by (3.4), (3.5)."""
    top = {c.name: int(parse("T5", {"n": c.n, "n_star": c.n_star})) for c in chosen}
    leading, vanishing, on_gamma = [], [], []
    for case in chosen:
        x, alpha = case.system.x, case.alpha
        fields = case.adjoints(case.r)
        leading.append(sp.factor(sp.simplify(lie_derivative(alpha, fields[case.r - 1], x))))
        # The printed range i = 0 .. top must vanish identically and the next index must not at x0.
        k = top[case.name]
        f, g = case.system.f, case.system.g
        zero = all(identically_zero(lie_derivative(alpha, ad(f, g, x, i), x), list(x)) for i in range(k + 1))
        following = numeric_function(lie_derivative(alpha, ad(f, g, x, k + 1), x), x)(case.points[0])
        vanishing.append(zero and abs(float(following)) > 1e-9)
        on_gamma.append(float(np.abs(numeric_function(alpha, x)(case.points.T)).max()))
    printed = parse("T4", {str(s): s for s in chosen[0].system.x})
    names = [c.name for c in chosen]
    return [
        printed_claim(
            "T4",
            "with the alpha constructed by (3.4)-(3.5): L_(ad_f^(n-n*-1) g) alpha = "
            + ", ".join(f"{e} ({n})" for e, n in zip(leading, names))
            + ": = 1 only on x3 = 0 (the set M, which contains Gamma*), not on a neighbourhood; the proof needs "
            "only != 0 near Gamma*, which holds",
            all(same(printed, e) for e in leading),
            "tflsim.reproduce.flows.s_coordinates (sympy flows and inverse of (3.4)), Lie derivatives",
        ),
        printed_claim(
            "T5",
            f"alpha = {', '.join(str(c.alpha) for c in chosen)} ({', '.join(names)}), from (3.4)-(3.5): zero on "
            f"Gamma* (max |alpha| at its points {max(on_gamma):.0e}); L_(ad_f^i g) alpha vanishes identically for "
            f"i = 0 .. {list(top.values())} and not for the next index, at x0: {vanishing}",
            all(vanishing) and max(on_gamma) < 1e-12,
            "sympy: controllers.synthesis.identically_zero",
        ),
        printed_claim(
            "T6",
            "the proof builds an alpha meeting Theorem 3.1.1, i.e. solves Problem 2 (lines 748, 949 and 1023 cite "
            "Theorem 3.1.4 for Problem 2); the statement names Problem 1 (implied under Assumption 3)",
            None,
            "the text of the proof",
        ),
        printed_claim(
            "T7",
            "the rows of S(x) are differentials: the last is d alpha; Delta is triangular with a nonzero diagonal "
            "on Gamma* by the relative degree (T5)",
            None,
            "the text of the proof",
        ),
    ]


def _lemma_3_1_3_claim(chosen: list[Case]) -> Claim:
    """Line 518 and (3.3) with n* = 1: phi_1, the inverse of t -> Phi^f*_t(x0), has L_f* phi_1 = 1 on
    Gamma*, so T Gamma* = span{f*} and ker d phi_1 = span{d phi_1}^perp sum to R^n."""
    rows = []
    for case in chosen:
        x, x0 = case.system.x, case.points[0]
        clock = numeric_function(case.clock, x)
        # phi_1 inverts the flow: flowing f* from x0 for phi_1(p) reaches p, at each point p of Gamma*.
        reach = max(np.abs(compose_flows([case.f_star], [float(clock(p))], x, x0) - p).max() for p in case.points)
        rate = numeric_function(lie_derivative(case.clock, case.f_star, x), x)
        gradient = numeric_function(sp.Matrix([case.clock]).jacobian(x), x)
        printed = float(parse("T23", {}))
        unit = max(abs(float(rate(p)) - printed) for p in case.points)
        kernels = [np.linalg.svd(np.atleast_2d(gradient(p)))[2][1:].T for p in case.points]
        full = all(rank(np.hstack([case.tangent(p), k])) == case.n for p, k in zip(case.points, kernels))
        rows.append((case.name, str(case.clock), reach, unit, full))
    return printed_claim(
        "T23",
        "(system, phi_1, max |Phi^f*_(phi_1(p))(x0) - p|, max |L_f* phi_1 - printed|, rank [T Gamma*, "
        "span{d phi_1}^perp] = n) on Gamma*: "
        + "; ".join(f"{n}, {c}, {r:.0e}, {u:.0e}, {f}" for n, c, r, u, f in rows),
        all(r < 1e-8 and u < 1e-9 and f for _, _, r, u, f in rows),
        "flow of f* integrated (scipy); sympy Lie derivative; numeric ranks",
    )


def section_3_1_claims(*, reduced: bool = False, seed: int = 0) -> tuple[list[Claim], dict[str, float]]:
    """The claims of Section 3.1: (3.1) on the three examples and the unicycle, Example 3.1.1's T, and the
    output of Theorem 3.1.4 on Examples 3.5.1 and 3.5.2."""
    by_name = {c.name: c for c in cases(seed=seed)}
    thesis = [by_name[k] for k in ("example 3.1.1", "example 3.5.1", "example 3.5.2")]
    samples = 3 if reduced else 8
    claims, numbers = _construction_claims([*thesis, by_name["unicycle, y = x"]], samples=samples, seed=seed)
    claims.append(_example_3_1_1_claim(thesis[0]))
    claims += _theorem_3_1_4_claims(thesis[1:])
    claims.append(_lemma_3_1_3_claim([*thesis, by_name["unicycle, y = x"]]))
    return claims, numbers


def constructions(*, reduced: bool = False, seed: int = 0) -> Reproduction:
    """Sections 3.1, 3.3 and 3.4: the construction (3.1), the output of Theorem 3.1.4, and the local and
    global conditions of Theorems 3.3.1-3.3.3, Corollaries 3.3.4-3.3.5 and Lemmas 3.4.1-3.4.2, with the
    normal form (3.13) and the p = 2 output system (3.14).

    Args:
      reduced: fewer sample points near Gamma* (the verdicts are the same). seed: of those samples.
    """
    claims, numbers = section_3_1_claims(reduced=reduced, seed=seed)
    more, more_numbers = condition_claims(reduced=reduced, seed=seed)
    claims += more
    numbers.update(more_numbers)

    return Reproduction(
        "constructions",
        "Sections 3.1, 3.3 and 3.4: the normal-form construction and the conditions, on the examples",
        claims,
        numbers,
        claims_panel(claims, width=150, fontsize=5),
    )

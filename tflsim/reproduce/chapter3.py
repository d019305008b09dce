"""Chapter 3 reproduced: Example 3.1.1 (Fig. 3.3) and the constructions of Examples 3.5.1 and 3.5.2.

Everything is derived here with sympy from the examples' vector fields
(:mod:`controllers.systems`); nothing is copied from the printed formulas.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from matplotlib.figure import Figure
from scipy.integrate import solve_ivp

from controllers.analysis import System, analyze
from controllers.lie import bracket, lie_derivative
from controllers.systems import example_3_1_1, example_3_5_1, example_3_5_2
from tflsim.reproduce.claims import Reproduction, claims_panel, printed_claim, same
from tflsim.reproduce.printed import PRINTED, parse


def _closed_loop(system: System, u: sp.Expr):
    rhs = sp.lambdify([list(system.x)], list(system.f + system.g * u), "numpy")
    return lambda t, x: np.asarray(rhs(x), dtype=float).ravel()


def example_3_1_1_phase_curves(*, reduced: bool = False) -> Reproduction:
    """Fig. 3.3: the transverse state (alpha, L_f alpha) of Example 3.1.1 under TFL, k1 = 6, k2 = 7."""
    system = example_3_1_1()
    x, f, g = system.x, system.f, system.g
    k1, k2 = sp.symbols("k1 k2", positive=True)
    names = {str(s): s for s in (*x, k1, k2)}
    K1, K2 = (float(k) for k in parse("C3.4", names))  # Fig. 3.3's gains
    alpha = system.constraints[0]
    lf = sp.expand(lie_derivative(alpha, f, x))
    lg, lglf = sp.simplify(lie_derivative(alpha, g, x)), sp.simplify(lie_derivative(lf, g, x))
    lf2 = sp.expand(lie_derivative(lf, f, x))
    on_path = sp.simplify(lf.subs(x[1], (x[0] + 1) ** 2))  # L_f alpha restricted to alpha = 0
    gamma_star = sp.solve(on_path, x[2])
    u_tfl = (-lf2 - K1 * alpha - K2 * lf) / lglf
    u_printed = parse("C3.3", names).subs({k1: K1, k2: K2})
    starts = [(-1.0, 2.0, 0.0), (0.5, -1.0, 9.0), (1.0, 6.0, 3.0), (-2.0, 3.0, 8.0), (0.0, -2.0, 5.0)]
    horizon = 3.0 if reduced else 5.0
    times = np.linspace(0.0, horizon, 301)
    xi_fn = sp.lambdify([list(x)], [alpha, lf], "numpy")
    curves, finals = [], []
    for start in starts:
        sol = solve_ivp(_closed_loop(system, u_tfl), (0.0, horizon), start, t_eval=times, rtol=1e-10, atol=1e-12)
        xi = np.array(xi_fn(sol.y)).reshape(2, -1)
        curves.append(xi)
        finals.append(float(np.hypot(*xi[:, -1]) / max(np.hypot(*xi[:, 0]), 1e-12)))
    printed = solve_ivp(_closed_loop(system, u_printed), (0.0, 20.0), starts[0], rtol=1e-10, atol=1e-12)
    printed_alpha = float(xi_fn(printed.y[:, -1])[0])
    decay = max(finals)
    slowest = float(np.roots([1.0, K2, K1]).real.max())
    expected = float(np.exp(slowest * horizon) * 10)

    def draw(figure: Figure) -> None:
        phase, series = figure.subplots(1, 2)
        for xi, start in zip(curves, starts):
            phase.plot(xi[0], xi[1], lw=1.2, label=f"x(0) = {start}")
            series.plot(times, xi[0], lw=1.2)
        phase.plot(0, 0, "k+", ms=12)
        phase.set(xlabel="xi_1 = alpha", ylabel="xi_2 = L_f alpha", title=f"Example 3.1.1, k1 = {K1:g}, k2 = {K2:g}")
        phase.legend(fontsize=7)
        series.set(xlabel="t", ylabel="alpha", title="the path constraint alpha = x2 - (x1 + 1)^2 -> 0")
        for axes in (phase, series):
            axes.grid(alpha=0.3)

    lf_h = sp.Matrix([sp.simplify(lie_derivative(hi, f, x).subs(x[2], gamma_star[0])) for hi in (x[0], x[1])])
    degree = 1 if lg != 0 else 2 if lglf != 0 else None
    claims = [
        printed_claim(
            "C3.0",
            f"L_f^2 alpha = {sp.simplify(lf2)}, L_g L_f alpha = {lglf}",
            same(parse("C3.0", names), sp.Matrix([lf2, lglf])),
            "sympy Lie derivatives",
        ),
        printed_claim(
            "C3.0b",
            f"L_f h = ({lf_h[0]}, {lf_h[1]}) on Gamma* (x3 = {gamma_star[0]}); still bounded away from 0 by its "
            "first component 3",
            same(parse("C3.0b", names), lf_h),
            "sympy Lie derivatives on Gamma*",
        ),
        printed_claim(
            "C3.1",
            f"L_g alpha = {lg}, L_g L_f alpha = {lglf}: relative degree {degree}",
            same(parse("C3.1", names), degree or 0),
            "sympy Lie derivatives",
        ),
        printed_claim(
            "C3.2",
            f"L_f alpha on Gamma = {on_path}, so Gamma* = {{x3 = {gamma_star[0]}}}",
            sorted(sp.solve(parse("C3.2", names), x[2])) == sorted(gamma_star),
            "zero-dynamics algorithm: L_f alpha restricted to alpha = 0",
        ),
        printed_claim(
            "C3.3",
            f"with that u (k1 = {K1:g}, k2 = {K2:g}) the closed loop settles at alpha = {printed_alpha:.4f} "
            f"(= -k2 x3* / k1 with x3* = {gamma_star[0]}): off the path; u = (-L_f^2 alpha - k1 alpha - k2 L_f "
            "alpha) / L_g L_f alpha does stabilise it",
            abs(printed_alpha) < 1e-3,
            "closed loop integrated 20 s (scipy, rtol 1e-10)",
        ),
        printed_claim(
            "C3.4",
            f"from 5 starts, |xi(T)| / |xi(0)| <= {decay:.2e} after T = {horizon:g} s (roots of s^2 + {K2:g} s + "
            f"{K1:g}: {', '.join(f'{r:g}' for r in np.roots([1.0, K2, K1]).real)})",
            slowest < 0 and decay < expected,
            "closed loop integrated (scipy, rtol 1e-10)",
        ),
    ]
    return Reproduction(
        "example-3.1.1",
        "Fig. 3.3 (Example 3.1.1)",
        claims,
        {"gamma_star_x3": float(gamma_star[0]), "printed_law_alpha": printed_alpha, "decay": decay},
        draw,
    )


def _flow_invariant(system: System, coordinate: int, clock: int) -> sp.Expr:
    """x_coordinate carried along the flow of g back to the slice x_clock = 0 (g_clock = 1 there):
    a function constant along g's flow (L_g alpha = 0) that equals x_coordinate on the slice."""
    x, g = system.x, system.g
    t = sp.Symbol("t", real=True)
    z = [sp.Function(f"z{i}")(t) for i in range(system.n)]
    field = [gi.subs(dict(zip(x, z)), simultaneous=True) for gi in g]
    solution = sp.dsolve(
        [sp.Eq(zi.diff(t), fi) for zi, fi in zip(z, field)], z, ics={zi.subs(t, 0): xi for zi, xi in zip(z, x)}
    )
    flow = {s.lhs: s.rhs for s in solution}
    return sp.simplify(flow[z[coordinate]].subs(t, -x[clock]))


def _relative_degree(alpha: sp.Expr, f: sp.Matrix, g: sp.Matrix, x: sp.Matrix) -> int | None:
    """The first r with L_g L_f^(r-1) alpha not identically zero (``None`` if none up to n)."""
    lie = alpha
    for r in range(1, len(x) + 1):
        if sp.simplify(lie_derivative(lie, g, x)) != 0:
            return r
        lie = lie_derivative(lie, f, x)
    return None


def examples_3_5(*, reduced: bool = False) -> Reproduction:
    """Examples 3.5.1 and 3.5.2: no uniform relative degree of the path constraint, yet solvable by
    Theorem 3.1.4; the alpha built from the flow of g has the claimed relative degree."""
    rows, numbers = [], {}
    points = 5 if reduced else 10
    for tag, system, coordinate in (("3.5.1", example_3_5_1(), 0), ("3.5.2", example_3_5_2(), 3)):
        report = analyze(system, step=0.1, points=points, per_cube=20)
        x, f, g = system.x, system.f, system.g
        adfg = sp.simplify(bracket(f, g, x))
        ad2 = sp.simplify(bracket(f, adfg, x))
        g_adfg = sp.simplify(bracket(g, adfg, x))
        fields = sp.Matrix.hstack(g, adfg) if system.n == 3 else sp.Matrix.hstack(g, adfg, ad2, g_adfg)
        rows.append(
            printed_claim(
                f"C{tag}0",
                f"Gamma* rows {report.zero_dynamics_rows}, n* = {report.n_star}; g = {list(g)}, ad_f g = {list(adfg)}"
                + (f", ad_f^2 g = {list(ad2)}, [g, ad_f g] = {list(g_adfg)}" if system.n == 4 else ""),
                report.n_star == 1 and same(parse(f"C{tag}0", {str(s): s for s in x}), fields),
                "controllers.analysis.zero_dynamics, controllers.lie.bracket",
            )
        )
        names = {str(s): s for s in x}
        printed_alpha, printed_degree = parse(f"C{tag}b", names)
        constructed = _flow_invariant(system, coordinate, 2)
        degrees = [_relative_degree(a, f, g, x) for a in (printed_alpha, constructed)]
        numbers[f"relative_degree_{tag}"] = float(degrees[1] or 0)
        rows.append(
            printed_claim(
                f"C{tag}a",
                f"n* = {report.n_star}, uniform relative degree: "
                f"{report.relative_degree_uniform}; verdict: {report.verdict}",
                report.verdict.startswith(f"solvable: {PRINTED[f'C{tag}a'].expr}"),
                "controllers.analysis.analyze",
            )
        )
        rows.append(
            printed_claim(
                f"C{tag}b",
                f"the printed alpha has relative degree {degrees[0]}; alpha = {constructed} (x{coordinate + 1} along "
                f"g's flow to x3 = 0, vanishing on Gamma* too) has relative degree {degrees[1]}",
                same(printed_degree, degrees[0] or 0) and degrees[1] == degrees[0],
                "sympy dsolve of z' = g(z), Lie derivatives",
            )
        )

    return Reproduction("examples-3.5", "Examples 3.5.1 and 3.5.2", rows, numbers, claims_panel(rows, width=300))

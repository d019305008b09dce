"""Sections 3.3 and 3.4 checked: the local conditions (Theorems 3.3.1 and 3.3.3, Lemma 3.3.2,
Corollaries 3.3.4 and 3.3.5), the Banaszuk-Hauser conditions (Lemmas 3.4.1 and 3.4.2), the normal
form (3.13) and the p = 2 output system (3.14), on the systems of :mod:`tflsim.reproduce.cases`.

Every condition is evaluated numerically at points of Gamma* (and at points near it where the thesis
says "near Gamma*"). Whether Problem 3 is solvable at x0 is decided independently of the printed
conditions: an output alpha meeting Theorem 3.3.1 needs d alpha to annihilate D near x0, hence inv D
(line 796), and T Gamma* (alpha = 0 on Gamma*), and L_(ad_f^(r-1) g) alpha(x0) != 0; with inv D
regular every covector annihilating both is some d alpha (Frobenius), so Problem 3 is solvable at x0
exactly when ad_f^(r-1) g(x0) is not in inv D(x0) + T_x0 Gamma*. Where a case has a known alpha, its
relative degree at x0 confirms the answer.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np
import sympy as sp

from controllers.analysis import analyze, involutive_closure, numeric_function
from controllers.lie import bracket, lie_derivative
from controllers.synthesis import Y1, Y2, identically_zero
from controllers.systems import example_3_1_1, example_3_5_1, vehicle_system
from models import get_vehicle
from tflsim.reproduce.cases import Case, at, cases, near_points, polynomial_witness, rank
from tflsim.reproduce.claims import Claim, printed_claim, same
from tflsim.reproduce.printed import parse


class Facts:
    """What the conditions need of one case, evaluated once: D = span{g .. ad_f^(r-2) g}, its
    involutive closure, and the points of Gamma* (``on``) and near it (``near``, (k, n))."""

    def __init__(self, case: Case, *, near: int, seed: int) -> None:
        self.case, x = case, case.system.x
        self.on = case.points
        self.near = near_points(case, near, 0.1, seed)
        self.fields = case.adjoints(case.r)  # g .. ad_f^(r-1) g
        self.D = self.fields[: case.r - 1]
        self.closure = involutive_closure(self.D, x, np.vstack([self.on, self.near])) if self.D else []
        self.f_star = case.f_star

    def dim_inv_d(self, p: np.ndarray) -> int:
        return rank(at(self.closure, self.case.system.x, p))

    @functools.cached_property
    def involutive(self) -> bool:
        """D involutive at the points: no bracket of two of its fields raises its rank."""
        x = self.case.system.x
        pairs = [bracket(a, b, x) for a, b in itertools.combinations(self.D, 2)]
        return all(
            rank(at([*self.D, v], x, p)) == rank(at(self.D, x, p)) for v in pairs for p in (*self.on, *self.near)
        )

    @functools.cached_property
    def polynomial_witness(self) -> bool | None:
        """:func:`tflsim.reproduce.cases.polynomial_witness` at x0 (reads nothing printed)."""
        return polynomial_witness(self.case)

    def subspace(self, name: str, p: np.ndarray) -> np.ndarray:
        """A printed subspace by name at ``p``: inv_D, T_Gamma or D."""
        x = self.case.system.x
        table = {"inv_D": lambda: at(self.closure, x, p), "T_Gamma": lambda: self.case.tangent(p)}
        table["D"] = lambda: at(self.D, x, p)
        return table[name]()

    def outside(self, vector: np.ndarray, names: list[str], p: np.ndarray) -> bool:
        """``vector`` (n,) not in the span of the named subspaces at ``p``."""
        space = np.hstack([self.subspace(k, p) for k in names] or [np.zeros((len(vector), 0))])
        return rank(np.column_stack([space, vector])) > rank(space)

    def tlc(self, p: np.ndarray, top: int) -> bool:
        """(3.2) at ``p`` with the fields g .. ad_f^top g: rank [T Gamma*, fields] = n."""
        fields = self.case.adjoints(top + 1) if top >= 0 else []
        return rank(np.hstack([self.case.tangent(p), at(fields, self.case.system.x, p)])) == self.case.n

    def solvable(self, p: np.ndarray) -> bool:
        """Problem 3 at ``p`` (module docstring): ad_f^(r-1) g(p) outside inv D(p) + T_p Gamma*."""
        return self.outside(at(self.fields[-1:], self.case.system.x, p)[:, 0], ["inv_D", "T_Gamma"], p)


def first_index(case: Case) -> int | None:
    """The first k with L_(ad_f^k g) alpha not identically zero for the case's alpha (``None``: none < n)."""
    x = case.system.x
    for k, field in enumerate(case.adjoints(case.n)):
        if not identically_zero(lie_derivative(case.alpha, field, x), list(x)):
            return k
    return None


def _indices(case: Case) -> dict[str, int]:
    return {"n": case.n, "n_star": case.n_star, "m": case.system.g.shape[1]}


def _local_claims(facts: list[Facts]) -> list[Claim]:
    """Theorem 3.3.1, Lemma 3.3.2, (3.12) and the index of Theorem 3.3.3 on the cases with an alpha."""
    witnessed = [f for f in facts if f.case.alpha is not None]
    chain, lemma, d_count, index, firsts = [], [], [], [], []
    for fact in witnessed:
        case, x, x0 = fact.case, fact.case.system.x, fact.case.points[0]
        g = case.system.g
        count = int(parse("T8", _indices(case)))
        xi = [case.alpha]
        for _ in range(max(count - 1, 0)):
            xi.append(lie_derivative(xi[-1], case.system.f, x))
        lg = [numeric_function(lie_derivative(e, g, x), x) for e in xi]
        dxi = numeric_function(sp.Matrix(xi).jacobian(x), x)(x0).reshape(len(xi), -1)
        annihilator = np.linalg.svd(at([g], x, x0).T)[2][1:]  # d lambda^0 of line 773 span g's annihilator
        chain.append(
            count >= 1
            and all(np.abs(lg[k](fact.near.T)).max() < 1e-9 for k in range(count - 1))  # xi_k' = xi_(k+1)
            and abs(float(lg[-1](x0))) > 1e-9  # u enters the last
            and max(np.abs(numeric_function(sp.Matrix(xi), x)(fact.on.T)).max(), 0) < 1e-9  # Gamma* in {xi = 0}
            and rank(dxi) == count == case.n - case.n_star  # {xi = 0} has the dimension of Gamma*
            and rank(np.vstack([dxi, annihilator])) == case.n  # n* of the lambda^0 complete T^0
        )
        lemma.append(fact.tlc(x0, int(parse("T9", _indices(case)))))
        first = first_index(case)
        firsts.append(first)
        d_count.append(int(parse("T10", _indices(case))) + 1 == first)
        index.append(int(parse("T11", _indices(case))) == first)
    names = [f.case.name for f in witnessed]
    listed = ", ".join(f"{n}: {k}" for n, k in zip(names, firsts))
    return [
        printed_claim(
            "T8",
            f"xi_k = L_f^(k-1) alpha for k = 1 .. n - n*: chain, Gamma* in {{xi = 0}} of dimension n*, T^0 of rank n "
            f"at x0: {chain} ({', '.join(names)})",
            all(chain),
            "numeric Lie derivatives at x0, near it and on Gamma*",
        ),
        printed_claim(
            "T9",
            f"rank [T Gamma*, g .. ad_f^(n-n*-1) g](x0) = n where alpha has relative degree n - n*: {lemma}",
            all(lemma),
            "numeric rank at x0",
        ),
        printed_claim(
            "T10",
            f"alpha annihilates g .. ad_f^(k-1) g and not ad_f^k g with k = {listed}: D needs k = n - n* - 1 fields, "
            "top index n - n* - 2; m = 1 (one input, line 63) makes the printed top index negative",
            all(d_count),
            "controllers.synthesis.identically_zero on L_(ad_f^k g) alpha",
        ),
        printed_claim(
            "T11",
            f"the index with L_(ad_f^k g) alpha != 0 (and the last field of (3.2)): k = {listed} = n - n* - 1; the "
            "printed m - n* - 1 is negative (m = 1)",
            all(index),
            "controllers.synthesis.identically_zero on L_(ad_f^k g) alpha",
        ),
    ]


def _theorem_claims(facts: list[Facts]) -> tuple[list[Claim], dict[str, float]]:
    """Theorem 3.3.3 (iff at x0), its proof's dimensions and indices, Corollaries 3.3.4 and 3.3.5."""
    at_x0, on_all, cor_5, dims, rows, searched = [], [], [], [], [], []
    printed_x0 = [str(s) for s in parse("T12", {})]
    printed_all = [str(s) for s in parse("T15", {})]
    for fact in facts:
        case, x0 = fact.case, fact.case.points[0]
        adr = at(fact.fields[-1:], case.system.x, x0)[:, 0]
        printed = fact.tlc(x0, case.r - 1) and fact.outside(adr, printed_x0, x0)
        regular = len({fact.dim_inv_d(p) for p in (x0, *fact.near)}) == 1
        solvable = fact.solvable(x0)
        witness = case.alpha is not None and first_index(case) == case.r - 1
        # A polynomial solution found by brute force must be one the criterion calls solvable.
        found = fact.polynomial_witness
        searched.append((case.name, found))
        if regular:  # the theorem's hypothesis; a case outside it says nothing about the theorem
            at_x0.append(printed == solvable and (witness <= solvable) and not (found and not solvable))
        everywhere = [
            fact.tlc(p, case.r - 1) and fact.outside(at(fact.fields[-1:], case.system.x, p)[:, 0], printed_all, p)
            for p in fact.on
        ]
        constant = len({fact.dim_inv_d(p) for p in fact.on}) == 1
        if constant:  # the corollary's hypothesis
            on_all.append(all(everywhere) == all(fact.solvable(p) for p in fact.on))
        full = all(fact.dim_inv_d(p) == int(parse("T16", _indices(case))) for p in fact.on)
        cor_5.append((full, not any(fact.solvable(p) for p in fact.on) and not found))
        dim_d, dim_inv = rank(at(fact.D, case.system.x, x0)), fact.dim_inv_d(x0)
        involutive = fact.involutive
        low = parse("T13", _indices(case))
        dims.append(int(low[0]) == dim_inv if involutive else (int(low[1]) == dim_d + 1 <= dim_inv))
        hat = dim_inv + rank(case.tangent(x0)) - rank(np.hstack([fact.subspace("inv_D", x0), case.tangent(x0)]))
        rows.append(
            f"{case.name}: dim D = {dim_d}, dim inv D = {dim_inv}{'' if involutive else ' (not involutive)'}, "
            f"dim(T Gamma* cap inv D) = {hat}, printed says {'solvable' if printed else 'not'}, Problem 3 "
            f"{'solvable' if solvable else 'unsolvable'}" + (" (alpha known)" if witness else "")
        )
    # G of line 822 on bracket_a (D not involutive, n_hat = 1): the fields in their order of composition.
    a = next(f for f in facts if f.case.name == "bracket_a").case
    n_hat = 1
    order = [f"v{k}" for k in range(n_hat + 1, a.n_star + 1)] + [f"ad{a.r - 1}"]
    order += [f"v{k}" for k in range(1, n_hat + 1)] + [f"ad{k}" for k in range(a.r - 2, -1, -1)]
    positions = (order.index(f"ad{a.r - 2}") + 1, order.index(f"v{n_hat}") + 1)
    printed_positions = tuple(int(v) for v in parse("T14", {"n_star": a.n_star}))
    names = [f.case.name for f in facts]
    claims = [
        printed_claim(
            "T12",
            "at x0 (inv D regular), (1) and (2) as printed vs Problem 3 solvable: "
            + "; ".join(rows)
            + f". A polynomial alpha of degree <= 3 with relative degree n - n* at x0 (brute force): {searched}"
            ". In bracket_b [g, ad_f g] = f* + ad_f^2 g: (1), (2) hold, yet every alpha with L_g alpha = "
            "L_(ad_f g) alpha = 0 near x0 is a function of x2 - x4 and vanishes on Gamma* only with zero "
            "differential, so L_(ad_f^2 g) alpha(x0) = 0; the proof's T_x M cap inv D = T_x Gamma* cap inv D "
            "fails there. (2) needs ad_f^(n-n*-1) g not in inv D + T Gamma*",
            bool(at_x0) and all(at_x0),
            "numeric ranks at x0; inv D by controllers.analysis.involutive_closure",
        ),
        printed_claim(
            "T13",
            f"dimensions {'; '.join(r.split(', printed')[0] for r in rows)}: D has n - n* - 1 independent fields, "
            "so the involutive case is dim inv D = n - n* - 1 and otherwise dim inv D >= n - n* (the printed lower "
            "bound n - n* - 2 holds, one below what is attained; its case split is off by one)",
            all(dims),
            "numeric ranks at x0",
        ),
        printed_claim(
            "T14",
            f"in G, for bracket_a (n = {a.n}, n* = {a.n_star}, n_hat = {n_hat}): composed in the order {order} "
            f"(innermost first), so ad_f^(n-n*-2) g takes p_{positions[0]} and v_hat_(n_hat) p_{positions[1]} "
            "(p_(n*+2), p_(n*+1), as G_2, G_3 use); the printed field also lacks its g",
            printed_positions == positions,
            "counting the fields of G",
        ),
        printed_claim(
            "T15",
            f"(1), (2) as printed at every point of Gamma* vs Problem 3 solvable at each: agree {on_all} ({names})",
            bool(on_all) and all(on_all),
            "numeric ranks at points of Gamma*",
        ),
        printed_claim(
            "T16",
            f"(dim inv D = n on Gamma*, Problem 3 unsolvable at all its points and no polynomial solution of degree "
            f"<= 3 at x0): {cor_5} ({names}); the brute-force search (None: not polynomial) found {searched}",
            all(solved for full, solved in cor_5 if full) and any(full for full, _ in cor_5),
            "numeric ranks at points of Gamma*",
        ),
    ]
    return claims, {"theorem_3_3_3_agrees": float(sum(at_x0)), "cases": float(len(facts))}


class Output:
    """A candidate output alpha of one case, evaluated once: alpha and d alpha on Gamma*, L_(ad_f*^i g)
    alpha (i < ``count``) and L_g L_f^k alpha (k < r) on and near it."""

    def __init__(self, fact: Facts, alpha: sp.Expr, count: int) -> None:
        case, x = fact.case, fact.case.system.x
        lie = [alpha]
        for _ in range(case.r - 1):
            lie.append(lie_derivative(lie[-1], case.system.f, x))
        exprs = [alpha, *(alpha.diff(xi) for xi in x)]
        exprs += [lie_derivative(alpha, v, x) for v in case.adjoints(count, star=True)]
        exprs += [lie_derivative(e, case.system.g, x) for e in lie]
        fn = numeric_function(sp.Matrix(exprs), x)
        on, near = (np.column_stack([fn(p).ravel() for p in points]) for points in (fact.on, fact.near))
        n, self.count = case.n, count
        self.value, self.gradient = on[0], on[1 : n + 1]
        self.star_on, self.star_near = on[n + 1 : n + 1 + count], near[n + 1 : n + 1 + count]
        self.lg_on, self.lg_near = on[n + 1 + count :], near[n + 1 + count :]


def _condition_a(fact: Facts, top: int) -> bool:
    """Section 3.4 (a) with the top index ``top``: rank [f*, g .. ad_f*^top g] = n on Gamma*."""
    x, fields = fact.case.system.x, fact.case.adjoints(top + 1, star=True) if top >= 0 else []
    return all(rank(np.column_stack([at([fact.f_star], x, p), at(fields, x, p)])) == fact.case.n for p in fact.on)


def _banaszuk_hauser(fact: Facts, output: Output, top_a: int, top_b: int) -> bool:
    """Section 3.4's global (a), (b) for an output, with the top indices of (a) and (b.iii)."""
    b1 = np.linalg.norm(output.gradient, axis=0).min() > 1e-9
    b2 = np.abs(output.value).max() < 1e-9
    b3 = np.abs(output.star_near[: top_b + 1]).max(initial=0.0) < 1e-9
    return bool(_condition_a(fact, top_a) and b1 and b2 and b3)


def _theorem_3_1_1(output: Output) -> bool:
    """alpha = 0 on Gamma* and uniform relative degree n - n* over it."""
    lower = np.abs(output.lg_near[:-1]).max(initial=0.0) < 1e-9
    return bool(np.abs(output.value).max() < 1e-9 and lower and np.abs(output.lg_on[-1]).min() > 1e-9)


def _section_3_4_claims(facts: list[Facts]) -> list[Claim]:
    equivalent, necessarily, local = [], [], []
    for fact in facts:
        case, x = fact.case, fact.case.system.x
        bases = [b for b in (case.alpha, case.rows[0], case.rows[-1]) if b is not None]
        candidates = list(dict.fromkeys([*bases, bases[0] ** 2, bases[0] * (2 + sp.sin(x[0]))]))
        top_a, top_b = (int(v) for v in parse("T17", _indices(case)))
        k = int(parse("T18", _indices(case)))
        for alpha in candidates:
            output = Output(fact, alpha, max(case.n - 1, top_b + 1, k + 1))
            equivalent.append(_banaszuk_hauser(fact, output, top_a, top_b) == _theorem_3_1_1(output))
            if _banaszuk_hauser(fact, output, case.n - 2, case.n - 3):
                necessarily.append(bool(np.abs(output.star_on[k]).min() > 1e-9) if k >= 0 else False)
        a = _condition_a(fact, case.n - 2)
        star_in = all(not fact.outside(at([fact.f_star], x, p)[:, 0], ["inv_D"], p) for p in fact.on)
        b = fact.involutive or (all(fact.dim_inv_d(p) == case.n - 1 for p in fact.near) and star_in)
        printed = [str(s) for s in parse("T19", {})]
        corollary = len({fact.dim_inv_d(p) for p in fact.on}) == 1 and all(
            fact.tlc(p, case.r - 1) and fact.outside(at(fact.fields[-1:], x, p)[:, 0], printed, p) for p in fact.on
        )
        local.append((case.name, bool(a and b), corollary))
    return [
        printed_claim(
            "T17",
            f"(a), (b) with the printed indices vs Theorem 3.1.1's conditions, for {len(equivalent)} outputs on "
            f"{len(facts)} systems (n* = 1; the unicycle with y = x, D = S^1): agree {sum(equivalent)} times; (a) "
            "needs n fields f*, g .. ad_f*^(n-2) g (with m = 1 the printed top index is -1)",
            all(equivalent),
            "numeric ranks and Lie derivatives on and near Gamma*; ad_f* with f* = f + g u*",
        ),
        printed_claim(
            "T18",
            f"for the {len(necessarily)} outputs meeting (a), (b): L_(ad_f*^k g) alpha != 0 on Gamma* with the "
            f"printed k: {necessarily}; (b.iii) makes k = n - 3 vanish, the relative degree n - 1 needs k = n - 2",
            bool(necessarily) and all(necessarily),
            "numeric Lie derivatives on Gamma*",
        ),
        printed_claim(
            "T19",
            "(system, Banaszuk-Hauser local (a), (b), Corollary 3.3.4's conditions as printed): "
            f"{local}; (b.ii) asks f* in inv D, which Corollary 3.3.4 (2) does not (bracket_b has y != x and D = R, "
            "so this refutes the equivalence of the local conditions, not the lemma in its global setting)",
            all(bh == cor for _, bh, cor in local),
            "numeric ranks on and near Gamma*",
        ),
    ]


def _normal_form_claim(facts: list[Facts]) -> Claim:
    """(3.13) for n = 3: z with L_f* z = 1 on Gamma*, xi = (alpha, L_f alpha), and the feedback
    u = (-L_f^2 alpha + v) / L_g L_f alpha."""
    v = sp.Symbol("v")
    results = []
    for fact in (f for f in facts if f.case.name in ("unicycle, y = x", "example 3.5.1")):
        case, x, f, g = fact.case, fact.case.system.x, fact.case.system.f, fact.case.system.g
        z, alpha = case.clock, case.alpha
        lf = lie_derivative(alpha, f, x)
        u = (-lie_derivative(lf, f, x) + v) / lie_derivative(lf, g, x)
        rates = [sp.simplify(lie_derivative(e, f, x) + lie_derivative(e, g, x) * u) for e in (z, alpha, lf)]
        printed = parse("T20", {"xi2": lf, "v": v})
        unit = numeric_function(lie_derivative(z, fact.f_star, x), x)(fact.on.T)  # L_f* z on Gamma*
        on_gamma = numeric_function(rates[0].subs(v, 0), x)(fact.on.T)  # z' = 1 + f1(z, 0) with v = 0
        ok = np.abs(unit - 1).max() < 1e-9 and np.abs(on_gamma - float(printed[0])).max() < 1e-9
        results.append(
            (case.name, sp.simplify(sp.diff(rates[0], v)), bool(ok and same(printed[1:, :], sp.Matrix(rates[1:]))))
        )
    return printed_claim(
        "T20",
        "z = atan2(x2, x1) (unicycle, v = 1) and z = x2 (Example 3.5.1), L_f* z = 1 on Gamma*; with u = (-L_f^2 "
        "alpha + v) / L_g L_f alpha: xi1' = xi2, xi2' = v, z' = 1 on Gamma* at v = 0; (system, g0, all hold): "
        f"{results}",
        all(ok for *_, ok in results),
        "sympy Lie derivatives; numeric on Gamma*",
    )


def _output_system_claims(*, reduced: bool) -> list[Claim]:
    """(3.14) and line 917: where y' = gamma o h has a relative degree r (p = 2), r = n - n*."""
    circle = Y1**2 + Y2**2 - 1
    starts = {"unicycle": (1.0, 0.0, 1.6), "car": (1.0, 0.0, 1.6, 0.3), "hovercraft": (1.0, 0.0, 0.8, 1.0)}
    systems = [example_3_1_1()] + [vehicle_system(get_vehicle(k), circle, x0) for k, x0 in starts.items()]
    found, excluded = [], analyze(example_3_5_1(), points=3, per_cube=10, step=0.3)
    for system in systems[:2] if reduced else systems:
        report = analyze(system, points=3, per_cube=10, step=0.3)
        printed = int(parse("T21", {"n": report.n, "n_star": report.n_star}))
        found.append(
            (system.name, report.n, report.n_star, report.relative_degree, report.relative_degree_uniform, printed)
        )
    return [
        printed_claim(
            "T21",
            "(system, n, n*, relative degree of gamma o h, uniform, printed n - n*), circle paths for the vehicles: "
            f"{found}; Example 3.5.1's y' = x1 has none (relative degree {excluded.relative_degree}), the case "
            "(3.14) leaves to Theorem 3.1.4",
            all(uniform and degree == printed for _, _, _, degree, uniform, printed in found),
            "controllers.analysis.analyze (zero dynamics, relative degree near Gamma*)",
        ),
        printed_claim(
            "T22",
            "Gamma is the zero set (gamma o h)^(-1)(0), written gamma o h(x) here (and gamma o h^(-1)(0) at line 927)",
            None,
            "the text",
        ),
    ]


@functools.lru_cache(maxsize=4)
def _facts(reduced: bool, seed: int) -> tuple[Facts, ...]:
    """The Facts of :func:`tflsim.reproduce.cases.cases`, built once (they read nothing printed)."""
    return tuple(Facts(c, near=8 if reduced else 30, seed=seed) for c in cases(seed=seed))


def condition_claims(*, reduced: bool = False, seed: int = 0) -> tuple[list[Claim], dict[str, float]]:
    """The claims of Sections 3.3, 3.4 and (3.14) on the systems of :func:`tflsim.reproduce.cases.cases`."""
    facts = list(_facts(reduced, seed))
    claims = _local_claims(facts)
    theorem, numbers = _theorem_claims(facts)
    claims += (
        theorem + _section_3_4_claims(facts) + [_normal_form_claim(facts)] + _output_system_claims(reduced=reduced)
    )
    return claims, numbers

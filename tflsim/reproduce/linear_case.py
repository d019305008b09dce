"""Section 3.2 reproduced: the LTI case ``x' = A x + b u``, ``y = C x``, path ``ker D``.

Each statement is checked on seeded random integer systems and three hand-worked ones: both sides of an
"iff" are computed independently (a rank test on one side, a constructive feedback verified by the closed
loop's spectrum on the other) and must agree on every system, and the sample must contain both outcomes.
The printed Krylov counts, dimensions and bracket formulas come from :data:`PRINTED`, so a wrong index flips
the verdict. The analysis itself is :mod:`controllers.linear`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy as sp
from matplotlib.figure import Figure
from scipy.linalg import expm

from controllers import linear
from controllers.analysis import System, zero_dynamics
from controllers.lie import ad, bracket
from tflsim.reproduce.claims import Claim, Reproduction, check, printed_claim, same
from tflsim.reproduce.printed import PRINTED, parse

N, P, NSTAR = sp.symbols("n p nstar", integer=True)
SIZES = {"n": N, "p": P, "nstar": NSTAR}


@dataclass(frozen=True)
class Case:
    """One LTI system with its path: A (n, n), b (n,), C (p, n), D (p - 1, p), integer entries."""

    name: str
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @cached_property
    def gamma_star(self) -> np.ndarray:
        return linear.largest_invariant(self.A, self.b, linear.lift(self.C, self.D))

    @property
    def n_star(self) -> int:
        return self.gamma_star.shape[1]

    def size(self, key: str) -> int:
        """A printed count (an expression in n, p, n*) evaluated for this system."""
        return int(parse(key, SIZES).subs({N: self.n, P: self.C.shape[0], NSTAR: self.n_star}))


def hand_cases() -> list[Case]:
    """Worked by hand. "chain": x1' = x2, x2' = x1 + u, x3' = x1 - x3, y = (x1, x3), path y1 = 0: Gamma* =
    span{e3} (n* = 1), [b, Ab, A^2 b] = [e2, e1, (0, 1, 1)] spans R^3, everything holds, alpha = x1.
    "stable-fixed": A = [[1, 1], [0, -1]], b = e1, path y2 = 0: Gamma* = span{e1} = Im b, the fixed mode -1 is
    stable: OSP yes, OSCP / (3.9) / Problem 2 no. "unstable-fixed": the same with the fixed mode +1: OSP no."""
    e = np.eye(3, dtype=int)
    return [
        Case("chain", np.array([[0, 1, 0], [1, 0, 0], [1, 0, -1]]), e[1], e[[0, 2]], np.array([[1, 0]])),
        Case("stable-fixed", np.array([[1, 1], [0, -1]]), np.array([1, 0]), np.eye(2, dtype=int), np.array([[0, 1]])),
        Case("unstable-fixed", np.array([[1, 1], [0, 1]]), np.array([1, 0]), np.eye(2, dtype=int), np.array([[0, 1]])),
    ]


def random_case(rng: np.random.Generator, *, name: str) -> Case:
    """An integer system with n in 2..5, p in 2..min(n, 3) and, half of the time, an uncontrollable part
    (A block triangular with b in the first block, integer fixed modes in {-2, -1, 1, 2}) hidden by an
    integer unimodular change of coordinates. Redrawn while an eigenvalue is within 0.05 of the imaginary
    axis (so that the good/bad split is clear numerically) or C, D are not full rank."""
    while True:
        n = int(rng.integers(2, 6))
        p = int(rng.integers(2, min(n, 3) + 1))
        d = n if rng.random() < 0.5 else int(rng.integers(1, n))
        A = rng.integers(-2, 3, (n, n))
        A[d:, :d] = 0
        A[d:, d:] = np.triu(A[d:, d:], 1) + np.diag(rng.choice([-2, -1, 1, 2], n - d))
        b = np.concatenate([rng.integers(-2, 3, d), np.zeros(n - d, dtype=int)])
        T = np.eye(n, dtype=int)
        for _ in range(2 * n):  # elementary integer row operations: T and T^-1 stay integer
            i, j = rng.choice(n, 2, replace=False)
            step = np.eye(n, dtype=int)
            step[i, j] = rng.choice([-1, 1])
            T = step @ T
        T_inverse = np.rint(np.linalg.inv(T)).astype(int)
        A, b = T @ A @ T_inverse, T @ b
        C, D = rng.integers(-2, 3, (p, n)), rng.integers(-2, 3, (p - 1, p))
        full = np.linalg.matrix_rank(C) == p and np.linalg.matrix_rank(D) == p - 1 and b.any()
        if full and np.min(np.abs(np.linalg.eigvals(A).real)) > 0.05:
            return Case(name, A, b, C, D)


def sample(*, count: int, seed: int) -> list[Case]:
    """The hand-worked cases and ``count`` random ones drawn with ``seed``."""
    rng = np.random.default_rng(seed)
    return hand_cases() + [random_case(rng, name=f"random {k}") for k in range(count)]


def _includes(spectrum: np.ndarray, values: np.ndarray, *, relative: float = 1e-3) -> bool:
    """Whether every value appears in ``spectrum`` (to ``relative`` accuracy: a fixed mode of multiplicity m in
    a Jordan block is computed only to about eps^(1/m), 1e-5 for m = 3)."""
    return all(np.min(np.abs(spectrum - v)) <= relative * max(1.0, abs(v)) for v in values)


@functools.cache
def _bracket_fields(A: tuple[tuple[int, ...], ...], b: tuple[int, ...], count: int) -> np.ndarray:
    """(n, count) the fields g, ad_f g, ..., ad_f^(count-1) g of f = Ax, g = b by controllers.lie (cached: the
    mutation tests rebuild the claims many times, and nothing printed enters here)."""
    x = sp.Matrix(sp.symbols(f"x1:{len(b) + 1}", real=True))
    f, g = sp.Matrix(A) * x, sp.Matrix(b)
    fields = [ad(f, g, x, k) for k in range(count)]
    return np.array(sp.Matrix.hstack(*fields).tolist(), dtype=float) if fields else np.zeros((len(b), 0))


@dataclass(frozen=True)
class Outcomes:
    """What the two sides of each statement come to on one case (see :func:`outcomes`)."""

    wonham: bool  # Theorem 3.2.1's condition with the printed count
    osp: bool  # the constructed feedback makes the output's modes stable
    osp_consistent: bool  # when it does not: a bad fixed mode, seen at the output under every probe feedback
    sum: bool  # (3.9) with the printed count
    oscp: bool  # the constructed feedback puts the output's modes at the requested poles
    oscp_consistent: bool  # when it does not: a fixed mode, seen at the output under every probe feedback
    direct: bool  # (3.10) with the printed count
    tlc: bool  # (3.2) from the Lie brackets
    problem_2: bool  # the transverse output exists and its feedback makes Gamma* invariant and attractive
    intersection: bool | None  # (3.11) under (3.9): Im[b .. A^(e) b] cap Gamma* = 0 (None if (3.9) fails)
    krylov_dimension: bool | None  # under (3.9): dim Im[b .. A^(e) b] = the printed n - n*
    larger_krylov: bool  # dim Im[b .. A^(n-1) b] > n - n* (where a one-too-large count matters)
    combination_only: bool  # Im[b .. A^(e) b] meets Gamma*, yet no single A^k b (k <= e) lies in Gamma*


def outcomes(case: Case, *, probes: int, seed: int) -> Outcomes:
    """Both sides of Theorem 3.2.1, Corollary 3.2.2, Lemma 3.2.3, (3.11), Corollary 3.2.4 and Lemma 3.2.5 on
    ``case``; ``probes`` random feedbacks test that a failing construction has a fixed mode nothing moves."""
    A, b, V, n, r = case.A.astype(float), case.b.astype(float), case.gamma_star, case.n, case.n - case.n_star
    C_path = case.D @ case.C
    poles = -np.arange(1.0, r + 1) - 0.3  # off the integers, where fixed modes of integer systems sit
    F = linear.output_feedback(A, b, V, poles=poles)
    seen = linear.observable_spectrum(C_path, A + np.outer(b, F))
    fixed = linear.fixed_modes(A, b, V)
    rng = np.random.default_rng(seed)
    kept = all(
        _includes(linear.observable_spectrum(C_path, A + np.outer(b, rng.normal(0, 2, n))), fixed)
        for _ in range(probes)
    )
    osp, oscp = linear.is_good(seen), linear.same_spectrum(seen, poles)
    solution = linear.transverse_feedback(A, b, V, poles=poles)
    problem_2 = False
    if solution is not None:
        c = solution.c
        degree = [abs(c @ np.linalg.matrix_power(A, k) @ b) for k in range(r)]
        vanishes = np.max(np.abs(c @ V), initial=0.0) < 1e-9 and max(degree[:-1], default=0.0) < 1e-9
        problem_2 = vanishes and degree[-1] > 1e-9 and linear.stabilizes(A + np.outer(b, solution.F), V, poles=poles)[0]
    holds = linear.sum_condition(A, b, V, columns=case.size("L5") + 1)
    columns = linear.krylov(A, b, columns=case.size("L11") + 1)  # (3.11)'s printed range
    image = linear.column_space(columns)
    meets = V.shape[1] + image.shape[1] > linear.span_sum(V, image).shape[1]
    single = any(linear.contains(V, v[:, None]) for v in columns.T)
    derived_range = linear.column_space(linear.krylov(A, b, columns=r))  # Im[b .. A^(n-n*-1) b], r = n - n*
    fields = _bracket_fields(tuple(map(tuple, case.A.tolist())), tuple(case.b.tolist()), r)
    return Outcomes(
        wonham=linear.wonham_condition(A, b, V, columns=case.size("L4") + 1),
        osp=osp,
        osp_consistent=osp or (not linear.is_good(fixed) and kept),
        sum=holds,
        oscp=oscp,
        oscp_consistent=oscp or (len(fixed) > 0 and kept),
        direct=linear.direct_sum_condition(A, b, V, columns=case.size("L6") + 1),
        tlc=linear.span_sum(V, fields).shape[1] == n,
        problem_2=bool(problem_2),
        intersection=(not meets) if holds else None,
        krylov_dimension=(derived_range.shape[1] == case.size("L12")) if holds else None,
        larger_krylov=linear.column_space(linear.krylov(A, b, columns=n)).shape[1] > r,
        combination_only=meets and not single,
    )


def _iff(name: str, rows: list[Outcomes], left: str, right: str) -> tuple[bool, str]:
    """Whether ``left`` and ``right`` agree on every case with both outcomes present, and the counts."""
    pairs = [(getattr(o, left), getattr(o, right)) for o in rows]
    agree = sum(a == b for a, b in pairs)
    true = sum(a for a, _ in pairs)
    ok = agree == len(pairs) and 0 < true < len(pairs)
    return ok, f"{name}: agree on {agree} of {len(pairs)} systems ({true} where {left} holds)"


def _bracket_claims() -> list[Claim]:
    """Lines 698-700 and 746 on a generic 3-state system (symbolic A, b), brackets by controllers.lie."""
    n = 3
    x = sp.Matrix(sp.symbols("x1:4", real=True))
    A = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"a{i + 1}{j + 1}", real=True))
    b = sp.Matrix(sp.symbols("b1:4", real=True))
    names = {"A": A, "b": b}
    f = A * x
    adfg, ad2 = bracket(f, b, x).expand(), ad(f, b, x, 2).expand()  # polynomials: expanded, equal ones cancel
    rng = np.random.default_rng(0)
    point = {s: int(v) for s, v in zip([*A, *b], rng.integers(-3, 4, n * n + n))}

    def rank(*columns: sp.Matrix) -> int:
        return sp.Matrix.hstack(*columns).subs(point).rank()

    left, right = parse("L9", names)
    pattern = all(same(ad(f, b, x, k).expand(), ((-1) ** k * A**k * b).expand()) for k in range(n + 1))
    krylov = [A**k * b for k in range(n)]
    fields = [ad(f, b, x, k) for k in range(n)]
    spans = all(
        rank(*fields[: k + 1]) == rank(*krylov[: k + 1]) == rank(*fields[: k + 1], *krylov[: k + 1]) for k in range(n)
    )
    constant = [bracket(A**i * b, A**j * b, x) for i in range(n) for j in range(n)]
    printed_zero = parse("L13", names)
    return [
        printed_claim(
            "L7",
            f"[Ax, b] has first entry {adfg[0]} (3 x 3 symbolic A, b)",
            same(parse("L7", names).expand(), adfg),
            "controllers.lie.bracket, the thesis's convention [f, g] = (dg/dx) f - (df/dx) g",
        ),
        printed_claim(
            "L8",
            f"[Ax, [Ax, b]] has first entry {ad2[0]}",
            same(parse("L8", names).expand(), ad2),
            "controllers.lie.ad",
        ),
        printed_claim(
            "L9",
            f"the printed pair has ranks {rank(left)}, {rank(right)} and {rank(left, right)} together; "
            f"ad_f^k g = (-1)^k A^k b for k <= {n}: {pattern}; span{{g .. ad_f^k g}} = "
            f"Im[b .. A^k b] for k < {n}: {spans}",
            rank(left) == rank(right) == rank(left, right) and pattern and spans,
            "controllers.lie.ad on symbolic A (3 x 3), b; ranks at a random integer point",
        ),
        printed_claim(
            "L13",
            f"[A^i b, A^j b] for i, j < {n}: all entries {sorted({str(e) for v in constant for e in v})}",
            all(same(printed_zero, e) for v in constant for e in v),
            "controllers.lie.bracket of constant fields",
        ),
    ]


@functools.cache
def _zero_set(A: tuple[tuple[int, ...], ...], b: tuple[int, ...], row: tuple[int, ...]) -> np.ndarray:
    """Gamma* of x' = Ax + bu for the constraint ``row x = 0`` by the Chapter 3 zero-dynamics algorithm
    (controllers.analysis, symbolic rows), as a subspace (cached like :func:`_bracket_fields`)."""
    x = sp.Matrix(sp.symbols(f"x1:{len(b) + 1}", real=True))
    constraint = (sp.Matrix([row]) * x)[0]
    system = System("LTI", x, sp.Matrix(A) * x, sp.Matrix(b), (constraint,), (0.0,) * len(b))
    rows, _ = zero_dynamics(system, samples=3)
    return linear.kernel(np.array(sp.Matrix(rows).jacobian(x).tolist(), dtype=float))


def _lift_claims(cases: list[Case]) -> list[Claim]:
    """(3.7)-(3.8): Gamma = ker(DC) has dimension n - p + 1 and is where y' = C'x vanishes; Gamma* is the
    zero-dynamics manifold of the nonlinear algorithm (controllers.analysis) for one path constraint."""
    dimension_ok, kernel_ok, zero_ok, compared = True, True, True, 0
    for case in cases:
        n, p = case.n, case.C.shape[0]
        gamma = linear.lift(case.C, case.D)
        dimension_ok &= gamma.shape[1] == case.size("L1")
        # The lift computed as a preimage: x with C x = N z for some z, N a basis of ker D.
        stacked = linear.kernel(np.hstack([case.C, -linear.kernel(case.D)]))
        preimage = linear.column_space(stacked[:n])
        printed_map = parse("L2", {"C": sp.Matrix(case.C.tolist()), "D": sp.Matrix(case.D.tolist())})
        output = np.array(printed_map.tolist(), dtype=int)
        printed = linear.kernel(output)
        kernel_ok &= printed.shape[1] == preimage.shape[1] == linear.span_sum(printed, preimage).shape[1]
        if p == 2 and compared < 4:  # one constraint: the implementation form of the algorithm is exact
            compared += 1
            zero_set = _zero_set(tuple(map(tuple, case.A.tolist())), tuple(case.b.tolist()), tuple(output[0]))
            V = case.gamma_star
            zero_ok &= zero_set.shape[1] == V.shape[1] == linear.span_sum(zero_set, V).shape[1]
    count = f"{len(cases)} systems (C, D full rank)"
    return [
        printed_claim(
            "L1",
            f"dim ker(DC) = {PRINTED['L1'].expr} on all {count}: {dimension_ok}",
            dimension_ok,
            f"SVD kernel of DC, {count}",
        ),
        printed_claim(
            "L2",
            f"ker of the printed y' map = the states with Cx in ker D, on all {count}: {kernel_ok}",
            kernel_ok,
            "SVD kernels; the preimage from ker [C, -ker D]",
        ),
        Claim(
            "L3",
            "Section 3.2, the lift",
            "in the linear setting Gamma* is the largest (A, b)-invariant subspace contained in ker(DC)",
            f"V* algorithm = zero set of the Chapter 3 zero-dynamics algorithm on {compared} systems with p = 2: "
            f"{zero_ok}",
            check(bool(zero_ok) and compared > 0),
            "controllers.linear.largest_invariant vs controllers.analysis.zero_dynamics",
            656,
        ),
    ]


def _statement(id: str, where: str, line: int, thesis: str, parts: list[tuple[bool, str]], how: str) -> Claim:
    """A numbered statement's row: it holds when every computed part does."""
    return Claim(id, where, thesis, "; ".join(t for _, t in parts), check(all(ok for ok, _ in parts)), how, line)


def linear_case(*, reduced: bool = False, seed: int = 0) -> Reproduction:
    """Section 3.2 on ``3 + (40 if reduced else 200)`` systems (:func:`sample` with ``seed``): the claims L1-L15
    and a figure of the outcomes per system and the hand-worked "chain" case's closed loop."""
    cases = sample(count=40 if reduced else 200, seed=seed)
    rows = [outcomes(c, probes=3, seed=seed + k) for k, c in enumerate(cases)]
    under = [o for o in rows if o.sum]
    wonham = _iff("Thm 3.2.1", rows, "wonham", "osp")
    fixed = (all(o.osp_consistent for o in rows), "every failing OSP case has a bad fixed mode no probe moved")
    oscp = _iff("Cor 3.2.2", rows, "sum", "oscp")
    fixed_all = (all(o.oscp_consistent for o in rows), "every failing OSCP case has a fixed mode no probe moved")
    mixed = sum(not o.sum and o.osp for o in rows)
    lemma = _iff("Lemma 3.2.3", rows, "sum", "direct")
    intersection = all(o.intersection for o in under) and any(o.larger_krylov for o in under)
    dimension = all(o.krylov_dimension for o in under)
    claims = [
        *_lift_claims(cases),
        printed_claim(
            "L4",
            f"{wonham[1]}; {mixed} systems with OSP but not (3.9); {fixed[1]}: {fixed[0]}",
            wonham[0] and fixed[0] and mixed > 0,
            "controllers.linear: Schur V_b vs closed-loop spectrum",
        ),
        printed_claim(
            "L5",
            f"{oscp[1]}; {fixed_all[1]}: {fixed_all[0]}",
            oscp[0] and fixed_all[0],
            "controllers.linear: rank of [Gamma*, Krylov] vs the output's closed-loop spectrum",
        ),
        printed_claim("L6", lemma[1], lemma[0], "controllers.linear.sum_condition vs direct_sum_condition"),
        *_bracket_claims(),
        _statement(
            "L10",
            "Corollary 3.2.4, Section 3.2",
            702,
            "OSCP is solvable iff the system is transverse linearly controllable",
            [_iff("Cor 3.2.4", rows, "oscp", "tlc")],
            "closed-loop spectrum vs (3.2) from controllers.lie.ad",
        ),
        printed_claim(
            "L11",
            f"(3.9) => Im[b .. A^(n-n*-1) b] cap Gamma* = 0 on all {len(under)} systems with (3.9): "
            f"{all(o.intersection for o in under)}. (Where (3.9) fails, the intersection is nonzero on "
            f"{sum(o.combination_only for o in rows)} systems with no single A^k b in Gamma*: the proof's "
            "contradiction, which assumes A^k b in Gamma*, must be run on A^k b in Gamma* + Im[b .. A^(k-1) b], "
            "where it works as well.)",
            intersection,
            "dimension of the sum vs the summands",
        ),
        printed_claim(
            "L12",
            f"(3.9) => dim Im[b .. A^(n-n*-1) b] = n - n* on all {len(under)}: {dimension}",
            dimension and len(under) > 0,
            "SVD rank of the Krylov matrix",
        ),
        _statement(
            "L14",
            "Lemma 3.2.5, Section 3.2",
            738,
            "Problem 2 is solvable iff (3.7) is transversally linearly controllable",
            [_iff("Lemma 3.2.5", rows, "problem_2", "tlc")],
            "controllers.linear.transverse_feedback (Gamma* invariant, quotient poles placed) vs (3.2)",
        ),
        _statement(
            "L15",
            "Corollary 3.2.6, Section 3.2",
            752,
            "in the LTI case, Problem 2 is equivalent to OSCP",
            [_iff("Cor 3.2.6", rows, "problem_2", "oscp")],
            "two constructive feedbacks, both verified",
        ),
    ]
    chain = cases[0]
    A, b = chain.A.astype(float), chain.b.astype(float)
    solution = linear.transverse_feedback(A, b, chain.gamma_star, poles=[-1.0, -2.0])
    times = np.linspace(0.0, 6.0, 121)
    start = np.array([1.0, -1.0, 2.0])
    states = np.array([expm((A + np.outer(b, solution.F)) * t) @ start for t in times])
    off = linear.complement(chain.gamma_star)
    distance = np.linalg.norm(states @ off, axis=1)
    keys = ("wonham", "osp", "sum", "oscp", "direct", "tlc", "problem_2")

    def draw(figure: Figure) -> None:
        grid, loop = figure.subplots(1, 2)
        table = np.array([[getattr(o, k) for k in keys] for o in rows], dtype=float).T
        grid.imshow(table, aspect="auto", interpolation="nearest", cmap="RdYlGn")
        grid.set(
            yticks=range(len(keys)),
            yticklabels=keys,
            xlabel="system (3 hand-worked, then random)",
            title="Section 3.2: each side of each iff (green: holds)",
        )
        loop.semilogy(times, distance, label="distance to Gamma*")
        loop.semilogy(times, np.abs(states @ solution.c), "--", label="|alpha| = |c x|")
        loop.set(xlabel="t", title="'chain': u = F x, poles -1, -2")
        loop.legend(fontsize=7)
        loop.grid(alpha=0.3)

    numbers = {
        "systems": float(len(rows)),
        "sum_holds": float(len(under)),
        "osp_holds": float(sum(o.osp for o in rows)),
        "problem_2_holds": float(sum(o.problem_2 for o in rows)),
        "chain_final_distance": float(distance[-1]),
    }
    claims.sort(key=lambda c: int(c.id[1:]))  # the thesis's order
    return Reproduction("linear-case", "Section 3.2 (LTI systems)", claims, numbers, draw)

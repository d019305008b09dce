"""The Chapter 3 feasibility analysis as code: does TFL apply, by which result, or is it impossible?

For a system ``x' = f(x) + g(x) u`` with output ``y = h(x)`` and path constraints
``gamma(y) = 0`` (p - 1 of them), :func:`analyze`

1. runs the zero-dynamics algorithm in its implementation form (Section 4.4.2, for one
   input: it stops at the first row whose ``L_g`` does not vanish, exact for one constraint
   and for the thesis's examples; not the general multi-row step):
   ``H_0 = gamma o h``; a row whose ``L_g`` vanishes on the current manifold gets its
   ``L_f`` appended; the algorithm stops when some row's ``L_g`` does not vanish there.
   "Vanishes on the manifold" is checked symbolically where it is identically zero,
   else numerically at points of the manifold near ``x0`` (the thesis's procedure);
   ``n* = n - rank dH``;
2. finds the relative degree of the lone constraint ``alpha = gamma o h`` (p = 2) and
   whether it is uniform: ``L_g L_f^k alpha`` for ``k < n - n* - 1`` must vanish at
   random points in a cube around points of Gamma* (Section 4.4.3), not just on it;
3. checks transverse linear controllability (3.2): the condition number of
   ``[T Gamma*, g, ..., ad_f^(n-n*-1) g]`` at points of Gamma* and around them (Section 4.4.4);
4. checks involutivity of ``D = span{g, ..., ad_f^(n-n*-2) g}`` and the rank of its
   involutive closure (Theorem 3.3.3, Corollary 3.3.5) at points of Gamma*;
5. names the result that applies: Corollary 3.1.2 with ``alpha = gamma o h``;
   Theorem 3.1.4; or unsolvable by Corollary 3.3.5.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import sympy as sp

from controllers.lie import ad, bracket, lie_derivative
from controllers.synthesis import identically_zero


@dataclass(frozen=True)
class System:
    """A single-input system with path constraints, all in sympy, parameters substituted.

    Attributes:
      name: label.
      x: (n, 1) state symbols. f, g: (n, 1) vector fields.
      constraints: the rows of ``H_0 = gamma o h`` as expressions in ``x``.
      x0: a guess of a point on Gamma* (refined by least squares).
    """

    name: str
    x: sp.Matrix
    f: sp.Matrix
    g: sp.Matrix
    constraints: tuple[sp.Expr, ...]
    x0: tuple[float, ...]

    @property
    def n(self) -> int:
        return self.x.shape[0]


@dataclass
class Report:
    """What :func:`analyze` found; field names match ``tflsim analyze --json``."""

    system: str
    n: int
    n_star: int
    zero_dynamics_rows: list[str]
    relative_degree: int | None
    relative_degree_uniform: bool
    transverse_controllable: bool
    controllability_condition: float
    involutive: bool
    involutive_closure_rank: int
    verdict: str
    gamma_star_points: list[list[float]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, object]:
        """The findings in plain values, as ``tflsim analyze --json`` prints them (the sampled points
        on Gamma* and the system's name left out)."""
        keys = (
            "relative_degree", "relative_degree_uniform", "n_star", "transverse_controllable", "involutive",
            "involutive_closure_rank", "verdict", "zero_dynamics_rows", "notes",
        )  # fmt: skip
        return {key: getattr(self, key) for key in keys}


def numeric_function(exprs, x):
    """``exprs`` of the symbols ``x`` as a numpy function of a state (or a (n, k) batch)."""
    fn = sp.lambdify([list(x)], exprs, modules="numpy")
    return lambda v: np.asarray(fn(np.asarray(v, dtype=float)), dtype=float)


def project_onto_zero_set(rows_fn, jac_fn, guess: np.ndarray) -> np.ndarray:
    """A point of {rows = 0} near ``guess``: minimum-norm Gauss-Newton steps x -= pinv(dH) H."""
    point = np.array(guess, dtype=float)
    for _ in range(100):
        residual = rows_fn(point).reshape(-1)
        step = np.linalg.lstsq(np.atleast_2d(jac_fn(point)), residual, rcond=None)[0]
        point = point - step
        if np.linalg.norm(step) <= 1e-14 * (1.0 + np.linalg.norm(point)):
            break
    return point


def zero_dynamics(
    system: System, *, samples: int = 40, radius: float = 0.5, tolerance: float = 1e-8, seed: int = 0
) -> tuple[list[sp.Expr], np.ndarray]:
    """The rows of ``H`` with Gamma* = {H = 0} near ``x0``, and a point of Gamma*.

    A row's ``L_g`` "vanishes on M_k" when it is identically zero, or when it is below
    ``tolerance`` at ``samples`` points of M_k within ``radius`` of the current point.
    """
    x, f, g = system.x, system.f, system.g
    rng = np.random.default_rng(seed)
    rows: list[sp.Expr] = []
    pending = list(system.constraints)
    point = np.array(system.x0, dtype=float)
    for _ in range(system.n + 1):
        # Keep only rows that add to the rank of dH at the current point.
        for row in pending:
            candidate = sp.Matrix([*rows, row])
            jac = numeric_function(candidate.jacobian(x), x)
            if np.linalg.matrix_rank(jac(point), tol=1e-9) == len(rows) + 1:
                rows.append(row)
        H = sp.Matrix(rows)
        rows_fn, jac_fn = numeric_function(H, x), numeric_function(H.jacobian(x), x)
        point = project_onto_zero_set(rows_fn, jac_fn, point)
        manifold = [
            project_onto_zero_set(rows_fn, jac_fn, point + radius * rng.uniform(-1, 1, system.n))
            for _ in range(samples)
        ]
        pending = []
        for row in rows:
            lg = lie_derivative(row, g, x)
            vanishes = (
                identically_zero(lg, list(x))
                or np.max(np.abs(numeric_function(lg, x)(np.array(manifold).T))) < tolerance
            )
            if vanishes:
                lf = lie_derivative(row, f, x)
                if lf not in rows:
                    pending.append(lf)
            else:
                return rows, point  # u is fixed by this row: M_(k+1) = M_k
        pending = [p for p in pending if p not in rows]
        if not pending:
            return rows, point
    return rows, point


def _manifold_points(rows_fn, jac_fn, start: np.ndarray, count: int, step: float) -> np.ndarray:
    """Points of a curve {H = 0} (n* = 1) a fixed step apart, by the thesis's gridding:
    follow the null direction of dH, projecting back onto the manifold at each step."""
    points = [start]
    direction = None
    for _ in range(count - 1):
        _, _, vt = np.linalg.svd(jac_fn(points[-1]))
        tangent = vt[-1]
        if direction is not None and tangent @ direction < 0:
            tangent = -tangent
        direction = tangent
        points.append(project_onto_zero_set(rows_fn, jac_fn, points[-1] + step * tangent))
    return np.array(points)


def analyze(
    system: System,
    *,
    points: int = 20,
    step: float = 1.0,
    cube: float = 0.1,
    per_cube: int = 100,
    condition_limit: float = 1e8,
    seed: int = 0,
) -> Report:
    """Run the Chapter 3 analysis (see the module docstring) on ``system``.

    Args:
      points: how many points of Gamma* to test (n* = 1: along the curve, ``step`` apart).
      cube, per_cube: the thesis's neighbourhood test: ``per_cube`` uniform random points in a
        cube of half-width ``cube`` around each point of Gamma*.
      condition_limit: a transverse-controllability matrix is well conditioned below this.
    """
    x, f, g, n = system.x, system.f, system.g, system.n
    rng = np.random.default_rng(seed)
    rows, x_star = zero_dynamics(system, seed=seed)
    H = sp.Matrix(rows)
    rows_fn, jac_fn = numeric_function(H, x), numeric_function(H.jacobian(x), x)
    n_star = n - len(rows)
    r = n - n_star
    notes: list[str] = []
    if n_star == 1:
        gamma_star = _manifold_points(rows_fn, jac_fn, x_star, points, step)
    else:
        gamma_star = np.array(
            [project_onto_zero_set(rows_fn, jac_fn, x_star + rng.uniform(-1, 1, n)) for _ in range(points)]
        )
    around = [p + rng.uniform(-cube, cube, (per_cube, n)) for p in gamma_star]

    # Relative degree of the lone path constraint, and its uniformity near Gamma*.
    relative_degree, uniform = None, False
    if len(system.constraints) == 1:
        alpha = system.constraints[0]
        lie = alpha
        for k in range(n):
            lg = lie_derivative(lie, g, x)
            if not identically_zero(lg, list(x)):
                relative_degree = k + 1
                break
            lie = lie_derivative(lie, f, x)
        checks = []
        lie = alpha
        for k in range(r):
            lg = numeric_function(lie_derivative(lie, g, x), x)
            values_near = np.concatenate([np.atleast_1d(lg(c.T)) for c in around])
            values_on = np.atleast_1d(lg(gamma_star.T))
            if k < r - 1:
                checks.append(np.max(np.abs(values_near)) < 1e-9)
                if np.max(np.abs(values_on)) < 1e-8 <= np.max(np.abs(values_near)):
                    signs = np.sign(values_near[np.abs(values_near) > 1e-12])
                    notes.append(
                        f"L_g L_f^{k} (gamma o h) vanishes on Gamma* but not near it"
                        + (" and changes sign there" if len(set(signs.tolist())) > 1 else "")
                    )
            else:
                checks.append(np.min(np.abs(values_on)) > 1e-9)
            lie = lie_derivative(lie, f, x)
        uniform = relative_degree == r and all(checks)
        if relative_degree is not None:
            coefficient = numeric_function(lie_derivative(_lie_power(alpha, f, x, relative_degree - 1), g, x), x)
            if np.max(np.abs(np.atleast_1d(coefficient(gamma_star.T)))) < 1e-8:
                notes.append(
                    f"L_g L_f^{relative_degree - 1} (gamma o h) vanishes on Gamma*: gamma o h has no relative "
                    f"degree there (its generic one, {relative_degree}, fails on Gamma*)"
                )
                relative_degree = None

    # Transverse linear controllability: [ker dH, g, ..., ad_f^(r-1) g].
    fields = [ad(f, g, x, k) for k in range(r)]
    field_fn = numeric_function(sp.Matrix.hstack(*fields), x)

    def condition(q: np.ndarray) -> float:
        _, _, vt = np.linalg.svd(jac_fn(q))
        tangent = vt[len(rows) :].T  # (n, n*) basis of ker dH
        return float(np.linalg.cond(np.hstack([tangent, field_fn(q)])))

    conditions = [condition(p) for p in gamma_star]
    controllable = bool(max(conditions) < condition_limit)  # condition (3.2) holds on Gamma*
    well = sum(int(condition(q) < condition_limit) for c in around for q in c)
    notes.append(
        f"{well} of {len(gamma_star) * per_cube} points around Gamma* give a well-conditioned "
        f"transverse-controllability matrix (condition < {condition_limit:g})"
    )

    # Involutivity of D = span{g, ..., ad_f^(r-2) g} and the rank of its closure.
    generators = fields[: max(r - 1, 0)]
    involutive, closure_rank = _involutivity(generators, x, gamma_star)
    if generators and closure_rank == n:
        notes.append("inv D has full rank n on Gamma*")

    if uniform:
        verdict = "solvable: Corollary 3.1.2 with alpha = gamma o h (uniform relative degree n - n*)"
    elif controllable and involutive:
        verdict = "solvable: Theorem 3.1.4 (transverse linear controllability and D involutive)"
    elif closure_rank == n:
        verdict = "unsolvable: Problems 2 and 3 (Corollary 3.3.5: inv D has dimension n on Gamma*)"
    else:
        verdict = "undecided by Chapter 3's sufficient and necessary conditions"
    return Report(
        system=system.name,
        n=n,
        n_star=n_star,
        zero_dynamics_rows=[str(row) for row in rows],
        relative_degree=relative_degree,
        relative_degree_uniform=bool(uniform),
        transverse_controllable=controllable,
        controllability_condition=float(np.max(conditions)),
        involutive=bool(involutive),
        involutive_closure_rank=int(closure_rank),
        verdict=verdict,
        gamma_star_points=gamma_star.tolist(),
        notes=notes,
    )


def _lie_power(expr: sp.Expr, f: sp.Matrix, x: sp.Matrix, k: int) -> sp.Expr:
    """L_f^k expr."""
    for _ in range(k):
        expr = lie_derivative(expr, f, x)
    return expr


def _ranks(vectors: Sequence[sp.Matrix], x: sp.Matrix, at: np.ndarray) -> np.ndarray:
    """The rank of the fields ``vectors`` at each point of ``at`` ((k, n)): shape (k,)."""
    fn = numeric_function(sp.Matrix.hstack(*vectors), x)
    return np.array([np.linalg.matrix_rank(fn(p), tol=1e-9) for p in at])


def _involutivity(generators: Sequence[sp.Matrix], x: sp.Matrix, at: np.ndarray) -> tuple[bool, int]:
    """(is span{generators} involutive at the points ``at``, rank of its involutive closure there)."""
    if not generators:
        return True, 0
    base = _ranks(generators, x, at)
    brackets = [bracket(a, b, x) for a, b in itertools.combinations(generators, 2)]
    involutive = all(np.array_equal(_ranks([*generators, b], x, at), base) for b in brackets)  # point by point
    return involutive, int(_ranks(involutive_closure(generators, x, at), x, at).max())


def involutive_closure(generators: Sequence[sp.Matrix], x: sp.Matrix, at: np.ndarray) -> list[sp.Matrix]:
    """Fields spanning the involutive closure of span{generators} at the points ``at`` ((k, n)): the
    generators, then brackets of fields already in the list, one at a time, while one raises the
    largest rank over ``at`` (at most n rounds)."""

    def rank(vectors: Sequence[sp.Matrix]) -> int:
        return int(_ranks(vectors, x, at).max())

    closure = list(generators)
    for _ in range(len(x)):  # add brackets until the rank stops growing
        current = rank(closure)
        new = [bracket(a, b, x) for a, b in itertools.combinations(closure, 2)]
        grown = [v for v in new if rank([*closure, v]) > current]
        if not grown:
            return closure
        closure.append(grown[0])
    return closure


def defining_functions(system: System, state: Sequence[float], *, order: int | None = None) -> dict[str, list[float]]:
    """``H_k = L_f^k H_0`` and ``L_g L_f^k H_0`` (k = 0 .. order - 1) at ``state``, for each constraint.

    ``order`` defaults to ``n``. Parameters were substituted when ``system`` was built
    (e.g. by :func:`controllers.systems.vehicle_system` from a vehicle with the user's values).
    """
    x, f, g = system.x, system.f, system.g
    order = system.n if order is None else order
    values = {s: float(v) for s, v in zip(x, state, strict=True)}
    H, LgLfH = [], []
    for row in system.constraints:
        lie = row
        for _ in range(order):
            H.append(float(lie.subs(values)))
            LgLfH.append(float(lie_derivative(lie, g, x).subs(values)))
            lie = lie_derivative(lie, f, x)
    return {"H": H, "LgLfH": LgLfH}

"""The systems the Chapter 3 conditions are checked on, each with its Gamma* sampled near a point.

The thesis's examples (3.6), (3.15), (3.17); the unicycle on the unit circle as a state manoeuvre
(y = x, D = S^1, Section 3.4); and three four-state systems built here so that D = span{g, ad_f g}
is not involutive (the case the thesis's examples never reach): in ``bracket_a`` [g, ad_f g] = f* on
Gamma*, in ``bracket_b`` it is f* + ad_f^2 g, in ``bracket_c`` the closure of D is R^4. All have
Gamma* = the x2-axis, f* = d/dx2.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from controllers.analysis import System, numeric_function, project_onto_zero_set, zero_dynamics
from controllers.lie import bracket, lie_derivative
from controllers.systems import example_3_1_1, example_3_5_1, example_3_5_2
from models import get_vehicle
from tflsim.reproduce.flows import s_coordinates


@dataclass(frozen=True)
class Case:
    """A single-input system, its Gamma* = {rows = 0} and points of it.

    Attributes:
      name: label. system: f, g, the state symbols. rows: the zero-dynamics rows H (Gamma* = {H = 0}).
      points: (k, n) points of Gamma* near the first, ``points[0]`` is the x0 of Section 3.3.
      alpha: an output meeting Theorem 3.3.1 (the thesis's own where it gives one), ``None`` when none is known.
      clock: phi_1 of line 518 where given: the time t with Phi^f*_t(x0) = x on Gamma* (x0 = ``points[0]``).
    """

    name: str
    system: System
    rows: tuple[sp.Expr, ...]
    points: np.ndarray
    alpha: sp.Expr | None
    clock: sp.Expr | None = None

    @property
    def n(self) -> int:
        return self.system.n

    @property
    def n_star(self) -> int:
        return self.system.n - len(self.rows)

    @property
    def r(self) -> int:
        """The relative degree n - n* an output must have."""
        return len(self.rows)

    @functools.cached_property
    def _jacobian(self):
        return numeric_function(sp.Matrix(self.rows).jacobian(self.system.x), self.system.x)

    def tangent(self, point: np.ndarray) -> np.ndarray:
        """(n, n*) orthonormal basis of T Gamma* at ``point`` (the null space of dH)."""
        return np.linalg.svd(np.atleast_2d(self._jacobian(point)))[2][len(self.rows) :].T

    @functools.cached_property
    def f_star(self) -> sp.Matrix:
        """f + g u*, u* = -L_f H_k / L_g H_k for the last row H_k (the row that fixes u): on Gamma* the
        unique u* keeping it invariant, and a smooth extension near it."""
        x, f, g = self.system.x, self.system.f, self.system.g
        last = self.rows[-1]
        return sp.simplify(f + g * (-lie_derivative(last, f, x) / lie_derivative(last, g, x)))

    @functools.cached_property
    def _adjoints(self) -> dict[bool, list[sp.Matrix]]:
        return {False: [self.system.g], True: [self.system.g]}

    def adjoints(self, count: int, *, star: bool = False) -> list[sp.Matrix]:
        """g, ad_f g, ..., ad_f^(count - 1) g (ad_f* with ``star``), each bracket taken once."""
        done, drift = self._adjoints[star], self.f_star if star else self.system.f
        while len(done) < count:
            done.append(sp.simplify(bracket(drift, done[-1], self.system.x)))
        return done[:count]


@functools.lru_cache(maxsize=256)
def _compiled(fields: tuple[sp.ImmutableMatrix, ...], x: sp.ImmutableMatrix):
    return numeric_function(sp.Matrix.hstack(*fields), x)


def at(fields: Sequence[sp.Matrix], x: sp.Matrix, point: np.ndarray) -> np.ndarray:
    """(n, k) the fields' values at ``point`` ((n, 0) for no field); each list of fields compiled once."""
    if not fields:
        return np.zeros((len(x), 0))
    compiled = _compiled(tuple(sp.ImmutableMatrix(f) for f in fields), sp.ImmutableMatrix(x))
    return compiled(point).reshape(len(x), -1)


def rank(matrix: np.ndarray) -> int:
    """Numerical rank (tolerance 1e-9 on the singular values)."""
    return int(np.linalg.matrix_rank(matrix, tol=1e-9)) if matrix.size else 0


def make_case(system: System, alpha: sp.Expr | None, *, count: int = 4, radius: float = 0.6, seed: int = 0) -> Case:
    """``system``'s Gamma* by the zero-dynamics algorithm and ``count`` points of it within about
    ``radius`` of the point found (seeded)."""
    rows, point = zero_dynamics(system, seed=seed)
    H = sp.Matrix(rows)
    rows_fn, jac_fn = numeric_function(H, system.x), numeric_function(H.jacobian(system.x), system.x)
    rng = np.random.default_rng(seed)
    points = [point] + [
        project_onto_zero_set(rows_fn, jac_fn, point + rng.uniform(-radius, radius, system.n)) for _ in range(count - 1)
    ]
    return Case(system.name, system, tuple(rows), np.array(points), alpha)


def near_points(case: Case, count: int, spread: float, seed: int) -> np.ndarray:
    """(count, n) points within ``spread`` of the case's points of Gamma* (seeded)."""
    rng = np.random.default_rng(seed)
    base = case.points[rng.integers(len(case.points), size=count)]
    return base + rng.uniform(-spread, spread, base.shape)


def constructed_alpha(case: Case) -> sp.Expr:
    """Theorem 3.1.4's output (3.5), alpha = s_{n*+1}, for n* = 1: the inverse of the map (3.4) with
    v_1 = f*, flowed first, then ad_f^(r-1) g, ..., g, from x0 = ``case.points[0]`` (rounded)."""
    fields = [case.f_star, *reversed(case.adjoints(case.r))]
    x0 = [round(float(c), 9) for c in case.points[0]]
    _, inverse, s = s_coordinates(fields, case.system.x, x0)
    return inverse[s[case.n_star]]


def unicycle_on_circle() -> System:
    """The unicycle (4.1), v from its defaults, with y = x and Gamma* the unit circle travelled
    anticlockwise: {x1^2 + x2^2 = 1, x1 cos x3 + x2 sin x3 = 0} (heading tangent), D = S^1."""
    vehicle = get_vehicle("unicycle")
    sym = vehicle.symbolic()
    values = {sym.params[k]: v for k, v in vehicle.params.items()}
    x1, x2, x3 = sym.x
    rows = (x1**2 + x2**2 - 1, x1 * sp.cos(x3) + x2 * sp.sin(x3))
    return System("unicycle, y = x", sym.x, sym.f.subs(values), sym.g.subs(values), rows, (1.0, 0.0, np.pi / 2))


def bracket_system(name: str, fourth: sp.Expr) -> System:
    """x1' = -x3, x2' = 1 - x3^2/2, x3' = u, x4' = ``fourth`` (of x1, x3); y = (x1, x2, x4), path
    y1 = y3 = 0 (as in Example 3.5.2): g = d/dx3, ad_f g = (1, x3, 0, -d fourth/dx3). ``fourth`` uses
    the real symbols x1, x3."""
    x = sp.Matrix(sp.symbols("x1:5", real=True))
    f = sp.Matrix([-x[2], 1 - x[2] ** 2 / 2, 0, fourth])
    return System(name, x, f, sp.Matrix([0, 0, 1, 0]), (x[0], x[3]), (0.0, 0.0, 0.0, 0.0))


@functools.lru_cache(maxsize=4)
def cases(*, seed: int = 0) -> tuple[Case, ...]:
    """The systems in the order the claims list them (built once per seed: nothing here is printed)."""
    x1, x2, x3 = sp.symbols("x1:4", real=True)
    speed = get_vehicle("unicycle").params["v"]
    out = [
        replace(make_case(example_3_1_1(), None, seed=seed), alpha=example_3_1_1().constraints[0], clock=x1 / 3),
        make_case(unicycle_on_circle(), None, seed=seed),
    ]
    out[1] = replace(out[1], alpha=out[1].rows[0], clock=sp.atan2(x2, x1) / speed)
    for system in (example_3_5_1(), example_3_5_2()):
        case = make_case(system, None, seed=seed)
        out.append(replace(case, alpha=constructed_alpha(case), clock=x2))
    a = make_case(bracket_system("bracket_a", x1), None, seed=seed)
    out.append(replace(a, alpha=a.system.x[3]))  # alpha = x4: L_(ad_f^2 g) alpha = -1
    out.append(make_case(bracket_system("bracket_b", x1 - x3**2 / 2), None, seed=seed))
    out.append(make_case(bracket_system("bracket_c", x1 - x3**3 / 6), None, seed=seed))
    return tuple(out)


def polynomial_witness(case: Case, *, degree: int = 3, samples: int = 80, seed: int = 0) -> bool | None:
    """Problem 3 at x0 searched by brute force, independently of the conditions: is there a polynomial
    alpha of total degree <= ``degree`` with alpha = 0 on Gamma*, L_g L_f^k alpha = 0 identically for
    k < r - 1 and L_g L_f^(r-1) alpha(x0) != 0 (relative degree r = n - n* at x0)? ``None`` where f or g
    is not polynomial. Linear in alpha's coefficients: an identity is imposed at ``samples`` seeded
    random points (a nonzero polynomial of this degree vanishes at all of them with probability zero),
    vanishing on Gamma* at its sample points; found iff the functional at x0 is nonzero on the null space.
    ``True`` is a constructed solution; ``False`` says none of that degree exists, not that none exists."""
    x, f, g = case.system.x, case.system.f, case.system.g
    if not all(e.is_polynomial(*x) for e in (*f, *g)):
        return None
    monomials = sorted(sp.itermonomials(list(x), degree), key=sp.default_sort_key)
    chains = []  # chains[j][k] = L_g L_f^k m_j
    for m in monomials:
        lie, row = m, []
        for _ in range(case.r):
            row.append(lie_derivative(lie, g, x))
            lie = lie_derivative(lie, f, x)
        chains.append(row)
    rng = np.random.default_rng(seed)
    x0 = case.points[0]
    box = x0 + rng.uniform(-1.0, 1.0, (samples, case.n))
    H = sp.Matrix(case.rows)
    rows_fn, jac_fn = numeric_function(H, x), numeric_function(H.jacobian(x), x)
    # Enough points of Gamma* that a polynomial of this degree vanishing at all of them vanishes on it.
    on_gamma = [project_onto_zero_set(rows_fn, jac_fn, p) for p in box[: 4 * (degree + 1)]]
    values = [numeric_function(m, x) for m in monomials]
    blocks = [np.array([[float(v(p)) for v in values] for p in on_gamma])]
    for k in range(case.r - 1):
        fns = [numeric_function(chains[j][k], x) for j in range(len(monomials))]
        blocks.append(np.array([[float(fn(p)) for fn in fns] for p in box]))
    constraints = np.vstack(blocks)
    _, singular, vt = np.linalg.svd(constraints)
    null = vt[int(np.sum(singular > 1e-9 * singular[0])) :]
    functional = np.array([float(numeric_function(chains[j][-1], x)(x0)) for j in range(len(monomials))])
    return bool(null.size and np.abs(null @ functional).max() > 1e-9 * max(1.0, float(np.abs(functional).max())))

"""Remark 4.4.1 checked: the gridding fields of Section 4.4.2 on the 1-trailer's M1 = {H0 = L_f H0 = 0}.

The thesis grids M1 (a surface in R^4) with the fields v_hat_i = v~_i - mu grad G / max(|grad G|, eps)
(lines 1473-1482): v~_1, v~_2 are the Gram-Schmidt orthonormalisation of two solutions v_1, v_2 of
dH1 v = 0 (line 1506), here the ones with (v_3, v_4) = (1, 0) and (0, 1), i.e. the coordinate fields of
M1 as a graph over (x3, x4); G = H0^2 + (L_f H0)^2, mu = 1, eps = 1e-3. Remark 4.4.1 says the map is
isometric (unit speed on M1), the fields are continuous, M1 attracts them and their flows commute.
Flows commute exactly when the fields' Lie bracket vanishes; it is evaluated here at 50 significant
digits (mpmath) at points of M1 (projected in double precision) and held to the thesis's integration
tolerance; it grows with the distance from M1.
"""

from __future__ import annotations

from dataclasses import dataclass

import mpmath
import numpy as np
import sympy as sp

from controllers.analysis import numeric_function, project_onto_zero_set
from controllers.lie import lie_derivative
from controllers.synthesis import Y1, Y2
from controllers.systems import vehicle_system
from models import get_vehicle
from tflsim.reproduce.claims import Claim, printed_claim
from tflsim.reproduce.printed import parse


@dataclass(frozen=True)
class GriddingFields:
    """The fields of the gridding procedure on M1 as functions of a state (shape (4,))."""

    tangent: list  # mpmath functions: the solutions v_1, v_2 of dH1 v = 0 (graph coordinate fields)
    tangent_jacobian: list  # their exact Jacobians (mpmath)
    rows: object  # numpy: H1(x), shape (2,)
    rows_jacobian: object  # numpy: dH1(x), shape (2, 4)
    gradient: object  # numpy: grad G(x), shape (4,)

    def frame(self, x, *, digits: int = 17) -> tuple:
        """v~_1, v~_2 at ``x``: Gram-Schmidt of v_1, v_2 (mpmath column vectors)."""
        with mpmath.workdps(digits):
            v1, v2 = (mpmath.matrix(field(x)) for field in self.tangent)
            e1 = v1 / mpmath.norm(v1)
            rest = v2 - (e1.T * v2)[0] * e1
            return e1, rest / mpmath.norm(rest)

    def v_hat(self, x: np.ndarray, i: int, *, mu: float = 1.0, eps: float = 1e-3) -> np.ndarray:
        """Step 3 of the procedure (line 1477): v_hat_i at ``x`` (shape (4,))."""
        e = np.array(self.frame(list(x))[i].tolist(), dtype=float).ravel()
        grad = self.gradient(x).ravel()
        return e - mu * grad / max(float(np.linalg.norm(grad)), eps)


def trailer_gridding_fields() -> tuple[GriddingFields, np.ndarray]:
    """The fields on M1 of the 1-trailer (L = 10 m, v = 5 m/s) and y2 = 100 cos(y1 / 100), and the printed x0."""
    x0 = np.array([float(c) for c in parse("C4.8", {})])
    system = vehicle_system(get_vehicle("trailer"), Y2 - 100 * sp.cos(Y1 / 100), tuple(x0))
    x, f = system.x, system.f
    h0 = system.constraints[0]
    rows = sp.Matrix([h0, lie_derivative(h0, f, x)])
    jacobian = rows.jacobian(x)
    unknowns = sp.symbols("a b")
    tangent = []
    for free in ((1, 0), (0, 1)):
        vector = sp.Matrix([*unknowns, *free])
        solution = sp.solve(list(jacobian * vector), unknowns, dict=True)[0]
        tangent.append(vector.subs(solution))
    gradient = sp.Matrix([sum(r**2 for r in rows)]).jacobian(x)
    fields = GriddingFields(
        tangent=[sp.lambdify([list(x)], t, "mpmath") for t in tangent],
        tangent_jacobian=[sp.lambdify([list(x)], t.jacobian(x), "mpmath") for t in tangent],
        rows=numeric_function(rows, x),
        rows_jacobian=numeric_function(jacobian, x),
        gradient=numeric_function(gradient, x),
    )
    return fields, x0


def _points_on_m1(fields: GriddingFields, x0: np.ndarray, *, count: int, spread: float, seed: int) -> np.ndarray:
    """(count, 4) points of M1 near x0: x0 moved in (x3, x4), then projected onto H1 = 0."""
    rng = np.random.default_rng(seed)
    guesses = x0 + np.column_stack([np.zeros((count, 2)), rng.uniform(-spread, spread, (count, 2))])
    guesses[0] = x0
    return np.array([project_onto_zero_set(fields.rows, fields.rows_jacobian, g) for g in guesses])


def _bracket(fields: GriddingFields, x: np.ndarray, *, digits: int) -> np.ndarray:
    """[v~_1, v~_2](x) by central differences of the frame at ``digits`` significant digits."""
    with mpmath.workdps(digits):
        point = [mpmath.mpf(float(c)) for c in x]
        step = mpmath.mpf(10) ** (-(digits // 2 - 3))
        e1, e2 = fields.frame(point, digits=digits)

        def derivative(k: int):  # d v~_k / dx as a 4 x 4 matrix
            columns = []
            for j in range(4):
                up, down = list(point), list(point)
                up[j] += step
                down[j] -= step
                columns.append((fields.frame(up, digits=digits)[k] - fields.frame(down, digits=digits)[k]) / (2 * step))
            return mpmath.matrix([[columns[j][i] for j in range(4)] for i in range(4)])

        value = derivative(1) * e1 - derivative(0) * e2
        return np.array([float(c) for c in value])


def _coordinate_bracket(fields: GriddingFields, x: np.ndarray, *, digits: int) -> np.ndarray:
    """[v_1, v_2](x) of the unnormalised solutions, from their exact Jacobians."""
    with mpmath.workdps(digits):
        point = [mpmath.mpf(float(c)) for c in x]
        v1, v2 = (mpmath.matrix(t(point)) for t in fields.tangent)
        j1, j2 = (mpmath.matrix(t(point)) for t in fields.tangent_jacobian)
        return np.array([float(c) for c in (j2 * v1 - j1 * v2)])


def remark_4_4_1_claims(*, reduced: bool = False, seed: int = 0, tolerance: float = 1e-12) -> list[Claim]:
    """V23 (unit speed on M1, continuity, attraction) and V24 (the flows commute) of Remark 4.4.1.

    Args:
      tolerance: what "commute" is held to: the integration tolerance the thesis grids with (line 1487).
    """
    fields, x0 = trailer_gridding_fields()
    on_m1 = _points_on_m1(fields, x0, count=3 if reduced else 6, spread=0.2, seed=seed)
    speeds = [float(np.linalg.norm(fields.v_hat(p, i))) for p in on_m1 for i in (0, 1)]
    printed_speed = float(parse("V23", {}))
    # Attraction: off M1, G decreases along each v_hat (dG/dt = grad G . v_hat < 0).
    rng = np.random.default_rng(seed + 1)
    off = on_m1 + rng.normal(scale=1e-3, size=on_m1.shape)
    rates = [float(fields.gradient(p).ravel() @ fields.v_hat(p, i)) for p in off for i in (0, 1)]
    # Continuity: the two branches of v_hat meet where |grad G| = eps.
    grad = fields.gradient(off[0]).ravel()
    eps = float(np.linalg.norm(grad))
    jump = float(np.abs(fields.v_hat(off[0], 0, eps=eps * (1 + 1e-12)) - fields.v_hat(off[0], 0, eps=eps)).max())
    unit = max(abs(s - printed_speed) for s in speeds) < 1e-9
    digits = 50
    brackets = [float(np.linalg.norm(_bracket(fields, p, digits=digits))) for p in on_m1[: 2 if reduced else 4]]
    coordinate = max(float(np.linalg.norm(_coordinate_bracket(fields, p, digits=digits))) for p in on_m1[:2])
    printed_bracket = float(parse("V24", {}))
    at_x0 = float(np.linalg.norm(_bracket(fields, x0, digits=digits)))
    x0_off = float(np.linalg.norm(fields.rows(x0)))
    return [
        printed_claim(
            "V23",
            f"at {len(on_m1)} points of M1 near x0, |v_hat_i| = {min(speeds):.12f} .. {max(speeds):.12f} (unit speed: "
            f"isometric); the branches of v_hat meet at |grad G| = eps (jump {jump:.0e}); off M1 (1 mm) dG/dt = "
            f"grad G . v_hat in [{min(rates):.1e}, {max(rates):.1e}] < 0 (attractive)",
            unit and jump < 1e-9 and max(rates) < 0,
            "tflsim.reproduce.gridding: the fields of lines 1473-1482 on the trailer's M1",
        ),
        printed_claim(
            "V24",
            f"on M1 (points projected in double precision), |[v_hat_1, v_hat_2]| = {min(brackets):.1e} .. "
            f"{max(brackets):.1e} at {len(brackets)} points, below the integration tolerance {tolerance:g}: the flows "
            f"commute to that tolerance, not exactly (the unnormalised v_1, v_2 commute: {coordinate:.0e}; off M1 the "
            f"bracket grows with the distance: {at_x0:.1e} at the printed x0, where |H1| = {x0_off:.0e})",
            max(abs(b - printed_bracket) for b in brackets) < tolerance,
            "mpmath (50 digits) central differences of the Gram-Schmidt frame; exact Jacobians of v_1, v_2",
        ),
    ]

"""Flows of vector fields, as the thesis's constructions (3.1) and (3.4) compose them.

``compose_flows`` integrates numerically (scipy); ``symbolic_flow`` solves a field's ODE in closed
form (sympy) for the triangular fields of the thesis's examples, and ``s_coordinates`` builds the
map (3.4) from them and inverts it, giving the output alpha = s_{n*+1} of (3.5).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp


def compose_flows(
    fields: Sequence[sp.Matrix],
    times: Sequence[float],
    x: sp.Matrix,
    point: Sequence[float],
    *,
    rtol: float = 1e-11,
    atol: float = 1e-13,
) -> np.ndarray:
    """``Phi^{fields[-1]}_{times[-1]} o ... o Phi^{fields[0]}_{times[0]}(point)``: the first field's
    flow is applied first (innermost), each for its time (any sign), integrated with DOP853.

    Args:
      fields: (n, 1) sympy fields of the symbols ``x``. times: one flow time each (units of the fields' time).
      point: (n,) start. rtol, atol: the integrator's tolerances.

    Returns:
      (n,) the end point.
    """
    state = np.asarray(point, dtype=float)
    for field, time in zip(fields, times, strict=True):
        if time == 0.0:
            continue
        rhs = sp.lambdify([list(x)], list(field), "numpy")
        solution = solve_ivp(
            lambda _t, z, rhs=rhs: np.asarray(rhs(z), dtype=float).ravel(),
            (0.0, float(time)),
            state,
            method="DOP853",
            rtol=rtol,
            atol=atol,
        )
        if not solution.success:
            raise RuntimeError(f"the flow did not integrate: {solution.message}")
        state = solution.y[:, -1]
    return state


def symbolic_flow(field: sp.Matrix, x: sp.Matrix, time: sp.Symbol, start: Sequence[sp.Expr]) -> sp.Matrix:
    """The flow ``Phi^field_time(start)`` in closed form.

    The components are solved one at a time, each once the components its right-hand side depends on
    (other than itself) are solved: a scalar ODE, linear in its own component for the fields here.

    Raises:
      ValueError: the field is not triangular in that sense (no order of the components works).
    """
    n = len(x)
    z = sp.Function("z")(time)
    solved: dict[int, sp.Expr] = {}
    while len(solved) < n:
        progress = False
        for i in range(n):
            depends = {j for j in range(n) if field[i].has(x[j])} - {i}
            if i in solved or not depends <= set(solved):
                continue
            rhs = field[i].subs({x[j]: solved[j] for j in depends}, simultaneous=True)
            if rhs.has(x[i]):
                ode = sp.Eq(z.diff(time), rhs.subs(x[i], z))
                value = sp.dsolve(ode, z, ics={z.subs(time, 0): start[i]}).rhs
            else:
                tau = sp.Dummy("tau")
                value = start[i] + sp.integrate(rhs.subs(time, tau), (tau, 0, time))
            solved[i] = sp.simplify(value)
            progress = True
        if not progress:
            raise ValueError("the field is not triangular: its flow is not solved component by component")
    return sp.Matrix([solved[i] for i in range(n)])


def s_coordinates(
    fields: Sequence[sp.Matrix], x: sp.Matrix, x0: Sequence[float]
) -> tuple[sp.Matrix, dict[sp.Symbol, sp.Expr], tuple[sp.Symbol, ...]]:
    """The map (3.4), ``s -> Phi^{fields[-1]}_{s_n} o ... o Phi^{fields[0]}_{s_1}(x0)`` (the first field
    flowed first), and its inverse ``x -> s``.

    Returns:
      (F(s) as an (n, 1) matrix, {s_i: s_i(x)}, the symbols s_1..s_n).

    Raises:
      ValueError: the composition has no unique inverse found by ``sympy.solve``.
    """
    s = sp.symbols(f"s1:{len(x) + 1}", real=True)
    t = sp.Symbol("t", real=True)
    point = sp.Matrix([sp.nsimplify(c) for c in x0])
    for field, time in zip(fields, s, strict=True):
        flow = symbolic_flow(field, x, t, list(x))
        point = sp.simplify(flow.subs(t, time).subs(dict(zip(x, point)), simultaneous=True))
    inverse = sp.solve(list(point - x), list(s), dict=True)
    if len(inverse) != 1:
        raise ValueError(f"(3.4) has {len(inverse)} inverses found, not one")
    return point, {k: sp.simplify(v) for k, v in inverse[0].items()}, s

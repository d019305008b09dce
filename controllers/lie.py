"""Lie derivatives and brackets in sympy, with an implicit function gamma(y) left abstract.

The path's implicit function enters the vehicle's transverse output as
``alpha(x) = gamma(h(x))``. Leaving ``gamma`` abstract, every derivative of
``alpha`` is a polynomial in the *jet* of ``gamma`` at ``y = h(x)``: the symbols
``g`` (value), ``g_1, g_2`` (first partials), ``g_11, g_12, g_22``, ... which the
path supplies numerically at run time. :func:`total_derivative` differentiates an
expression in ``x`` and jet symbols by the chain rule through ``h``.
"""

from __future__ import annotations

import functools
import itertools

import sympy as sp


@functools.cache
def jet_symbol(index: tuple[int, ...]) -> sp.Symbol:
    """The symbol of the partial of gamma by ``y_i`` for the sorted ``index``; ``()`` is gamma."""
    return sp.Symbol("g" + ("_" + "".join(str(i + 1) for i in index) if index else ""), real=True)


def jet_symbols(order: int) -> list[sp.Symbol]:
    """All jet symbols up to ``order``, in a fixed order: g, g_1, g_2, g_11, g_12, g_22, ..."""
    out = [jet_symbol(())]
    for k in range(1, order + 1):
        out += [jet_symbol(idx) for idx in itertools.combinations_with_replacement((0, 1), k)]
    return out


def _index_of(symbol: sp.Symbol) -> tuple[int, ...] | None:
    name = symbol.name
    if name == "g":
        return ()
    if name.startswith("g_") and set(name[2:]) <= {"1", "2"}:
        return tuple(int(c) - 1 for c in name[2:])
    return None


def total_derivative(expr: sp.Expr, xi: sp.Symbol, h: sp.Matrix, x: sp.Matrix) -> sp.Expr:
    """d expr / d xi, where jet symbols depend on x through y = h(x).

    d(g_I)/dx_i = sum_j g_(I + j) dh_j/dx_i.
    """
    out = sp.diff(expr, xi)
    for symbol in expr.free_symbols:
        index = _index_of(symbol)
        if index is None:
            continue
        chain = sum(jet_symbol(tuple(sorted((*index, j)))) * sp.diff(h[j], xi) for j in range(h.shape[0]))
        out += sp.diff(expr, symbol) * chain
    return out


def lie_derivative(expr: sp.Expr, field: sp.Matrix, x: sp.Matrix, h: sp.Matrix | None = None) -> sp.Expr:
    """L_field expr = sum_i d expr/d x_i field_i (jet symbols chained through ``h`` if given)."""
    if h is None:
        return sum(sp.diff(expr, xi) * fi for xi, fi in zip(x, field))
    return sum(total_derivative(expr, xi, h, x) * fi for xi, fi in zip(x, field))


def bracket(f: sp.Matrix, g: sp.Matrix, x: sp.Matrix) -> sp.Matrix:
    """Lie bracket [f, g] = (dg/dx) f - (df/dx) g (the thesis's convention, eq. 4.16)."""
    return g.jacobian(x) * f - f.jacobian(x) * g


def ad(f: sp.Matrix, g: sp.Matrix, x: sp.Matrix, k: int) -> sp.Matrix:
    """ad_f^k g."""
    out = g
    for _ in range(k):
        out = bracket(f, out, x)
    return out

"""Transverse feedback linearization derived in sympy from a vehicle's symbolic twin.

With ``alpha = gamma o h`` and relative degree ``r`` (``L_g L_f^k alpha == 0`` for
``k < r - 1``, proved symbolically, and ``L_g L_f^(r-1) alpha != 0``), the
transverse state ``xi = (alpha, L_f alpha, ..., L_f^(r-1) alpha)`` obeys
``xi_r' = L_f^r alpha + L_g L_f^(r-1) alpha u``, and

    u = (-L_f^r alpha - k_1 alpha - ... - k_r L_f^(r-1) alpha) / (L_g L_f^(r-1) alpha)

makes it linear: ``xi^(r) + k_r xi^(r-1) + ... + k_1 xi = 0``.

``gamma`` is either abstract (its partials at ``h(x)`` are supplied by the path at
run time, see :mod:`controllers.lie`) or a concrete sympy expression in ``y1, y2``.
Nothing is simplified on the way (the car's law would take seconds); zero tests
are symbolic only where a random numeric probe finds a candidate zero.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from controllers.lie import jet_symbol, jet_symbols, lie_derivative
from models.spec import SymbolicModel, VehicleSpec

Y1, Y2 = sp.symbols("y1 y2", real=True)


class SynthesisError(ValueError):
    """TFL does not apply as requested (e.g. no relative degree up to n)."""


@dataclass(frozen=True)
class TransverseLaw:
    """The symbolic TFL ingredients for one vehicle and one implicit function.

    Attributes:
      relative_degree: ``r``.
      xi: ``(alpha, L_f alpha, ..., L_f^(r-1) alpha)``.
      drift: ``L_f^r alpha``.
      gain: ``L_g L_f^(r-1) alpha``, the input's coefficient.
      ignored: ``L_g L_f^k alpha`` for ``k < r - 1`` that are *not* identically zero
        but were dropped because a relative degree ``r`` was imposed (the 1-trailer's
        approximate controller, Remark 4.4.2); empty for a true TFL law.
      jet_order: highest partial of gamma used.
      args: argument symbols of the compiled function: (x, params, jet).
    """

    relative_degree: int
    xi: tuple[sp.Expr, ...]
    drift: sp.Expr
    gain: sp.Expr
    ignored: tuple[sp.Expr, ...]
    jet_order: int
    args: tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]

    @property
    def approximate(self) -> bool:
        """True when nonzero ``L_g L_f^k alpha`` terms were dropped: not a TFL solution."""
        return bool(self.ignored)


def _probably_zero(expr: sp.Expr, symbols: list[sp.Symbol], rng: np.random.Generator) -> bool:
    """Numerically zero at a few random points (positive values for positive symbols)."""
    if expr == 0:
        return True
    fn = sp.lambdify(symbols, expr, modules="numpy")
    for _ in range(4):
        values = [rng.uniform(0.3, 2.0) if s.is_positive else rng.uniform(-2.0, 2.0) for s in symbols]
        if abs(complex(fn(*values))) > 1e-9:
            return False
    return True


def identically_zero(expr: sp.Expr, symbols: list[sp.Symbol]) -> bool:
    """Prove ``expr == 0`` for all values: a numeric probe first, then sympy's ``simplify``."""
    if not _probably_zero(expr, symbols, np.random.default_rng(0)):
        return False
    return sp.simplify(expr) == 0


def derive(model: SymbolicModel, *, gamma: sp.Expr | None = None, relative_degree: int | None = None) -> TransverseLaw:
    """Lie derivatives of ``alpha = gamma(h(x))`` and the relative degree.

    Args:
      model: the vehicle's symbolic twin.
      gamma: concrete implicit function of ``Y1, Y2`` (parameters may appear as
        symbols of their own); ``None`` leaves it abstract (jet symbols).
      relative_degree: impose ``r`` (dropping nonzero lower ``L_g L_f^k alpha`` terms,
        reported in ``ignored``); ``None`` finds the true one.

    Raises:
      SynthesisError: no relative degree <= n, or an imposed ``r`` whose input
        coefficient vanishes identically.
    """
    x, f, g, h = model.x, model.f, model.g, model.h
    if gamma is None:
        alpha = jet_symbol(())
        chain = h
    else:
        alpha = gamma.subs({Y1: h[0], Y2: h[1]}, simultaneous=True)
        chain = None
    params = tuple(model.params.values())
    extra = tuple(sorted(alpha.free_symbols - set(x) - set(params) - set(jet_symbols(model.n + 1)), key=str))
    jets = tuple(jet_symbols(model.n)) if gamma is None else ()
    probe_symbols = [*x, *params, *extra, *jets]
    xi = [alpha]
    lg: list[sp.Expr] = []
    target = relative_degree if relative_degree is not None else model.n
    for k in range(target):
        lg.append(lie_derivative(xi[-1], g, x, chain))
        zero = identically_zero(lg[-1], probe_symbols)
        if relative_degree is None and not zero:
            r = k + 1
            break
        xi.append(lie_derivative(xi[-1], f, x, chain))
    else:
        if relative_degree is None:
            raise SynthesisError(
                f"L_g L_f^k alpha vanishes identically for every k < n = {model.n}: no relative degree"
            )
        r = relative_degree
    if identically_zero(lg[r - 1], probe_symbols):
        raise SynthesisError(f"L_g L_f^{r - 1} alpha vanishes identically: the relative degree is not {r}")
    drift = lie_derivative(xi[r - 1], f, x, chain)
    ignored = tuple(e for e in lg[: r - 1] if not identically_zero(e, probe_symbols))
    return TransverseLaw(
        relative_degree=r,
        xi=tuple(xi[:r]),
        drift=drift,
        gain=lg[r - 1],
        ignored=ignored,
        jet_order=r if gamma is None else 0,
        args=(tuple(x), params + extra, tuple(jet_symbols(r)) if gamma is None else ()),
    )


CompiledLaw = Callable[..., tuple]


def compile_law(law: TransverseLaw) -> CompiledLaw:
    """Numeric ``(x, params, jet) -> (xi (r,), drift, gain)`` via ``lambdify`` with common
    subexpression elimination (compiled once per vehicle and implicit function)."""
    fn = sp.lambdify(law.args, [list(law.xi), law.drift, law.gain], modules="math", cse=True)
    return fn


@functools.cache
def abstract_law(spec: VehicleSpec, relative_degree: int | None = None) -> tuple[TransverseLaw, CompiledLaw]:
    """The law for ``spec`` with gamma abstract, derived and compiled once per process."""
    law = derive(spec.symbolic(), relative_degree=relative_degree)
    return law, compile_law(law)

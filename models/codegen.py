"""sympy expressions printed as scalar Python source for numba, for loops that never return to Python.

``lambdify`` gives Python functions, whose call overhead alone, even for a small law, is
as much as a MuJoCo step. Here the same expressions (common subexpressions
eliminated, nothing simplified) are printed as plain scalar code over ``math`` that
numba compiles inside other compiled code (:mod:`tflsim.kernels.closed_loop`).
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter


def scalar_source(name: str, arguments: Sequence[Sequence[sp.Symbol]], outputs: Sequence[sp.Expr]) -> str:
    """Source of ``def name(a0, a1, ..., out)``: each ``a_i`` a float array holding the symbols
    ``arguments[i]`` in order; writes ``outputs[j]`` to ``out[j]``."""
    rename, lines = {}, []
    for i, group in enumerate(arguments):
        for j, symbol in enumerate(group):
            local = sp.Symbol(f"a{i}_{j}", real=True)
            rename[symbol] = local
            lines.append(f"    {local} = a{i}[{j}]")
    exprs = [sp.sympify(e).xreplace(rename) for e in outputs]
    temporaries, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("t"), optimizations="basic")
    printer = PythonCodePrinter({"fully_qualified_modules": True, "standard": "python3"})
    lines += [f"    {t} = {printer.doprint(e)}" for t, e in temporaries]
    lines += [f"    out[{j}] = {printer.doprint(e)}" for j, e in enumerate(reduced)]
    header = f"def {name}({', '.join(f'a{i}' for i in range(len(arguments)))}, out):"
    return "\n".join([header, *lines, "    return None", ""])

"""The TFL law in numbers: what a controller evaluates at each step, without sympy when it can be.

Deriving a law (:func:`controllers.synthesis.abstract_law`) imports sympy and takes longer than a
short run. Its numeric function, the ``lambdify`` source over ``math``, is kept in the cache
(:mod:`tflsim.cache`) with the few facts a controller needs, keyed by everything the derivation
reads: the vehicle's module and spec, the synthesis code and sympy's version. A later process
executes that same source, so it computes the same numbers, bit for bit.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from dataclasses import dataclass

from models.spec import VehicleSpec
from tflsim.cache import digest, kept_function, sources

#: ``(x (n,), params (p,), jet (jet_length,)) -> (xi (r,), L_f^r alpha, L_g L_f^(r-1) alpha)``
LawFunction = Callable[..., tuple]


@dataclass(frozen=True)
class NumericLaw:
    """A vehicle's TFL law as a function of numbers (gamma abstract: its partials are the jet).

    Attributes:
      relative_degree: ``r``.
      approximate: nonzero ``L_g L_f^k alpha`` (k < r - 1) were dropped: not a TFL solution.
      jet_length: how many partials of gamma at ``h(x)`` the function takes (``g, g_1, g_2, ...``).
      evaluate: the law, see :data:`LawFunction`.
    """

    relative_degree: int
    approximate: bool
    jet_length: int
    evaluate: LawFunction


def law_digest(spec: VehicleSpec, relative_degree: int | None) -> str | None:
    """A digest of everything the derivation of ``spec``'s law reads (None: the twin's source is
    not in a file, see :meth:`models.spec.VehicleSpec.twin_digest`)."""
    twin = spec.twin_digest()
    if twin is None:
        return None
    code = sources("controllers.synthesis", "controllers.lie", sys.modules[__name__])
    return digest(twin, repr(relative_degree), code)


@functools.cache
def numeric_law(spec: VehicleSpec, relative_degree: int | None = None) -> NumericLaw:
    """``spec``'s TFL law in numbers, read from the cache or derived (and then kept), once per process.

    Raises:
      controllers.synthesis.SynthesisError: TFL does not apply as requested (from the derivation).
    """

    def derive() -> tuple[LawFunction, dict]:
        from controllers.synthesis import abstract_law  # imports sympy: only when not kept

        law, evaluate = abstract_law(spec, relative_degree)
        facts = {"relative_degree": law.relative_degree, "approximate": law.approximate, "jet_length": len(law.args[2])}
        return evaluate, facts

    key = law_digest(spec, relative_degree)
    evaluate, facts = kept_function("laws", key and f"{spec.name}_{key}", derive, modules="math")
    return NumericLaw(int(facts["relative_degree"]), bool(facts["approximate"]), int(facts["jet_length"]), evaluate)

"""Named physical parameters with units, defaults and valid ranges.

A vehicle's parameters (speed ``v``, wheelbase ``l``, ...) are declared once as
:class:`Parameter` objects; every value a user passes goes through
:func:`resolve_parameters`, which names the parameter and its valid range in
any error, and suggests near names for unknown ones.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass


class ParameterError(ValueError):
    """A parameter value is invalid, or a parameter name is unknown."""


@dataclass(frozen=True)
class Parameter:
    """One scalar parameter of a vehicle.

    Attributes:
      name: identifier used in the API, the CLI (``--param name=value``) and sympy.
      default: value used when the user gives none.
      unit: SI unit, e.g. ``"m/s"``; ``"1"`` for dimensionless.
      description: one line saying what the parameter is.
      lower, upper: bounds of the valid range.
      lower_open, upper_open: whether the bound itself is excluded.
      nonzero: whether zero is excluded (e.g. the constant speed ``v``).
    """

    name: str
    default: float
    unit: str
    description: str
    lower: float = -math.inf
    upper: float = math.inf
    lower_open: bool = True
    upper_open: bool = True
    nonzero: bool = False

    def __post_init__(self) -> None:
        # A declaration whose own default is invalid is a programming error.
        self.validate(self.default)

    @property
    def valid_range(self) -> str:
        """The valid range in interval notation, e.g. ``(0, inf)``."""
        left = "(" if self.lower_open else "["
        right = ")" if self.upper_open else "]"
        text = f"{left}{_fmt(self.lower)}, {_fmt(self.upper)}{right}"
        return f"{text} excluding 0" if self.nonzero else text

    def validate(self, value: float) -> float:
        """Return ``value`` as a float, or raise :class:`ParameterError` naming the range."""
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ParameterError(
                f"parameter {self.name!r} must be a number in {self.valid_range} {self.unit}, got {value!r}"
            ) from None
        below = number < self.lower or (self.lower_open and number == self.lower)
        above = number > self.upper or (self.upper_open and number == self.upper)
        if not math.isfinite(number) or below or above or (self.nonzero and number == 0):
            raise ParameterError(
                f"parameter {self.name!r} = {value!r} is out of range: {self.description} "
                f"must be in {self.valid_range} {self.unit}"
            )
        return number


def _fmt(bound: float) -> str:
    if math.isinf(bound):
        return "-inf" if bound < 0 else "inf"
    return f"{bound:g}"


def suggest(name: str, choices: Iterable[str]) -> str:
    """Return a ``"; did you mean ...?"`` hint for a misspelt ``name``, or ``""``."""
    close = difflib.get_close_matches(name, list(choices), n=3, cutoff=0.5)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def resolve_parameters(declared: Iterable[Parameter], given: Mapping[str, float], *, owner: str) -> dict[str, float]:
    """Merge user values over defaults, validating each.

    Args:
      declared: the owner's parameter declarations.
      given: user values by name (may be empty).
      owner: what the parameters belong to, for error messages (e.g. ``"car"``).

    Returns:
      A dict with every declared name, in declaration order.

    Raises:
      ParameterError: unknown name (with near-name suggestions) or invalid value.
    """
    by_name = {p.name: p for p in declared}
    for name in given:
        if name not in by_name:
            raise ParameterError(
                f"{owner} has no parameter {name!r}{suggest(name, by_name)} (its parameters: {', '.join(by_name)})"
            )
    return {name: p.validate(given[name]) if name in given else p.default for name, p in by_name.items()}

"""What every command's options share: the argparse types, option parsing and the usage error.

Standard library only at module level: every command's parser is built for ``--help``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from typing import TypeVar

T = TypeVar("T")


class UsageError(Exception):
    """Bad command-line input (exit code 2)."""


def argument_type(
    convert: Callable[[str], T], *, kind: str, checks: Sequence[tuple[Callable[[T], bool], str]] = ()
) -> Callable[[str], T]:
    """An argparse type: ``convert`` the text (failing: "'text' is not ``kind``"), then each check in
    turn (failing: its message, formatted with ``text`` and ``value``)."""

    def parse(text: str) -> T:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}") from None
        for accept, message in checks:
            if not accept(value):
                raise argparse.ArgumentTypeError(message.format(text=repr(text), value=value))
        return value

    return parse


_FINITE = (math.isfinite, "{text} is not a finite number")

#: A finite number.
finite = argument_type(float, kind="a number", checks=[_FINITE])
#: A positive finite number.
positive = argument_type(
    float, kind="a number", checks=[_FINITE, (lambda v: v > 0, "{text} must be a positive number")]
)
#: An integer of at least 1.
at_least_one = argument_type(int, kind="a whole number", checks=[(lambda v: v >= 1, "{value} must be at least 1")])
#: A TCP port, 1 to 65535.
port_number = argument_type(
    int, kind="a port number", checks=[(lambda v: 1 <= v <= 65535, "{value} is not a port (1 to 65535)")]
)


def parse_numbers(text: str, *, option: str, example: str) -> list[float]:
    """``"6,7,8"`` -> ``[6.0, 7.0, 8.0]``, every one finite; raises :class:`UsageError` naming ``option``."""
    try:
        values = [float(item) for item in text.split(",")]
    except ValueError:
        raise UsageError(f"{option} {text!r}: write comma-separated numbers, e.g. {option} {example}") from None
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"{option} {text!r}: every number must be finite (no nan or inf), e.g. {option} {example}")
    return values


def number_list(option: str, example: str) -> Callable[[str], list[float]]:
    """An argparse type for ``option``: comma-separated finite numbers (see :func:`parse_numbers`)."""

    def parse(text: str) -> list[float]:
        try:
            return parse_numbers(text, option=option, example=example)
        except UsageError as error:
            raise argparse.ArgumentTypeError(str(error).split(": ", 1)[1]) from None

    return parse


def parse_params(items: Sequence[str]) -> dict[str, float]:
    """``["v=50", "l=15"]`` -> ``{"v": 50.0, "l": 15.0}``; raises :class:`UsageError`."""
    from paths import PathError
    from paths.registry import parse_options

    params: dict[str, float] = {}
    for item in items:
        try:
            params.update(parse_options(item, owner="--param", example="--param v=20"))
        except PathError as error:
            raise UsageError(str(error)) from None
    return params


def add_param(parser: argparse.ArgumentParser, **help: str) -> None:
    """The ``--param NAME=VALUE`` option (repeatable) of the commands that take a vehicle."""
    parser.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", **help)


def split_names(text: str | None) -> list[str] | None:
    """``"a,b"`` -> ``["a", "b"]``; None for no names."""
    return [item for item in (text or "").split(",") if item] or None

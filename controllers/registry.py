"""Controllers by name. Adding one: its module, and one entry in ``CONTROLLERS``."""

from __future__ import annotations

import difflib
import inspect

from controllers.base import Controller
from controllers.learned import PPOPolicy, SACPolicy
from controllers.lqr import LQR
from controllers.mpc import ModelPredictive
from controllers.pure_pursuit import PurePursuit
from controllers.stanley import Stanley
from controllers.tfl import TFLController
from controllers.tracking import TrajectoryTracking
from models import Vehicle
from paths import Path

CONTROLLERS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (TFLController, PurePursuit, Stanley, LQR, TrajectoryTracking, ModelPredictive, PPOPolicy, SACPolicy)
}


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Add a user-defined controller class (a :class:`Controller` subclass with a ``name``);
    usable as a decorator."""
    if not (isinstance(cls, type) and issubclass(cls, Controller) and cls.name):
        raise TypeError("register a Controller subclass that sets a class attribute 'name'")
    CONTROLLERS[cls.name] = cls
    return cls


class UnknownControllerError(ValueError):
    """No controller of that name is registered."""


def suggest_controller(name: str) -> str:
    """The message for an unknown controller ``name``, with near names."""
    close = difflib.get_close_matches(name, list(CONTROLLERS), n=3, cutoff=0.5)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown controller {name!r}{hint} (known: {', '.join(CONTROLLERS)})"


def make_controller(name: str, vehicle: Vehicle, path: Path, **options) -> Controller:
    """Controller ``name`` for ``vehicle`` on ``path``; ``options`` are the controller's keyword arguments.

    Raises:
      UnknownControllerError: no controller of that name.
      controllers.base.MissingExtraError: it needs an extra that is not installed (the message names it).
      ValueError: an option it does not have, or a bad value.
    """
    try:
        cls = CONTROLLERS[name]
    except KeyError:
        raise UnknownControllerError(suggest_controller(name)) from None
    cls.require_available()
    accepted = [p.name for p in inspect.signature(cls.__init__).parameters.values() if p.kind is p.KEYWORD_ONLY]
    for key in options:
        if key not in accepted:
            close = difflib.get_close_matches(key, accepted, n=3, cutoff=0.5)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            raise ValueError(f"controller {name!r} has no option {key!r}{hint} (its options: {', '.join(accepted)})")
    return cls(vehicle, path, **options)


def controller_defaults(name: str, vehicle: Vehicle, path: Path) -> dict[str, object]:
    """Options the CLI and the benchmark add to ``name`` for ``vehicle`` on ``path``.

    TFL on a vehicle whose path constraint has no relative degree on the path (the
    1-trailer, Section 4.4.3) becomes the approximate law of its spec's
    ``approximate_relative_degree`` (Remark 4.4.2: 3, flagged ``is_tfl = False``), with the
    path's graph form where it has one, as the thesis does.
    """
    degree = vehicle.spec.approximate_relative_degree
    if name == "tfl" and degree is not None:
        return {"relative_degree": degree, "implicit": "graph" if "graph" in path.implicit_kinds else "distance"}
    return {}


def applicable(name: str, vehicle: Vehicle) -> bool:
    """Whether controller ``name`` applies to ``vehicle`` (e.g. Stanley only to the car)."""
    targets = CONTROLLERS[name].applies_to
    return targets is None or vehicle.name in targets

"""Path-following controllers: TFL derived with sympy from the vehicles' symbolic twins.

>>> from models import get_vehicle
>>> from paths import get_path
>>> from controllers import make_controller
>>> tfl = make_controller("tfl", get_vehicle("car"), get_path("indy"))   # thesis gains [6, 7, 8]
>>> out = tfl.control(x)            # out.u (saturated input), out.xi, out.singular, out.saturated

Registered: ``tfl``, ``pure-pursuit``, ``stanley`` (car), ``lqr``, ``tracking``, ``mpc`` (CasADi:
the extra ``tflsim[mpc]``).
The Chapter 3 analysis: :func:`controllers.analysis.analyze`.
"""

from controllers.base import Controller, ControlOutput, MissingExtraError
from controllers.gains import GainError, check_hurwitz, gains_from_poles
from controllers.registry import CONTROLLERS, UnknownControllerError, make_controller, register_controller
from controllers.tfl import TFLController

__all__ = [
    "CONTROLLERS",
    "ControlOutput",
    "Controller",
    "GainError",
    "MissingExtraError",
    "TFLController",
    "UnknownControllerError",
    "check_hurwitz",
    "gains_from_poles",
    "make_controller",
    "register_controller",
]

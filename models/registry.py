"""The vehicles tflsim knows, by name. Adding a vehicle: its module, its MJCF file, one entry here."""

from __future__ import annotations

from models.car import CAR
from models.hovercraft import HOVERCRAFT
from models.parameters import ParameterError, suggest
from models.spec import Vehicle, VehicleSpec
from models.trailer import TRAILER
from models.unicycle import UNICYCLE

VEHICLES: dict[str, VehicleSpec] = {spec.name: spec for spec in (UNICYCLE, CAR, HOVERCRAFT, TRAILER)}


class UnknownVehicleError(ParameterError):
    """No vehicle of that name is registered."""


def vehicle_spec(name: str) -> VehicleSpec:
    """The registered spec called ``name``; raises :class:`UnknownVehicleError` with suggestions."""
    try:
        return VEHICLES[name]
    except KeyError:
        raise UnknownVehicleError(
            f"unknown vehicle {name!r}{suggest(name, VEHICLES)} (known: {', '.join(VEHICLES)})"
        ) from None


def get_vehicle(name: str, **params: float) -> Vehicle:
    """Vehicle ``name`` with parameters (SI units; defaults for those not given).

    Example::

        car = get_vehicle("car", v=20.0, l=2.7)
    """
    return vehicle_spec(name).bind(**params)

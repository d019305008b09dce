"""tflsim vehicle models: symbolic twins (the source of truth) and their MJCF files.

>>> from models import get_vehicle, VehiclePhysics
>>> car = get_vehicle("car", v=50.0, l=15.0)
>>> physics = VehiclePhysics.build(car)   # MuJoCo model with the parameters applied
>>> car.symbolic().f                      # sympy drift vector field
"""

from typing import TYPE_CHECKING

from models.parameters import Parameter, ParameterError
from models.registry import VEHICLES, UnknownVehicleError, get_vehicle, vehicle_spec
from models.spec import SymbolicModel, Vehicle, VehicleSpec

if TYPE_CHECKING:
    from models.physics import PhysicsOptions, VehiclePhysics, build_mjspec

#: Names whose module imports MuJoCo: loaded when first asked for, so that listing or describing
#: a vehicle does not pay for it.
_PHYSICS_NAMES = ("PhysicsOptions", "VehiclePhysics", "build_mjspec")


def __getattr__(name: str) -> object:
    if name in _PHYSICS_NAMES:
        from models import physics

        return getattr(physics, name)
    raise AttributeError(f"module 'models' has no attribute {name!r}")


__all__ = [
    "VEHICLES",
    "Parameter",
    "ParameterError",
    "PhysicsOptions",
    "SymbolicModel",
    "UnknownVehicleError",
    "Vehicle",
    "VehiclePhysics",
    "VehicleSpec",
    "build_mjspec",
    "get_vehicle",
    "vehicle_spec",
]

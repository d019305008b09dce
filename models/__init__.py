"""tflsim vehicle models: symbolic twins (the source of truth) and their MJCF files.

>>> from models import get_vehicle, VehiclePhysics
>>> car = get_vehicle("car", v=50.0, l=15.0)
>>> physics = VehiclePhysics.build(car)   # MuJoCo model with the parameters applied
>>> car.symbolic().f                      # sympy drift vector field
"""

from models.parameters import Parameter, ParameterError
from models.physics import PhysicsOptions, VehiclePhysics, build_mjspec
from models.registry import VEHICLES, UnknownVehicleError, get_vehicle, vehicle_spec
from models.spec import SymbolicModel, Vehicle, VehicleSpec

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

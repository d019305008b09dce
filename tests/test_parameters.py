"""Parameter validation: every bad value names the parameter and its valid range."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from models import ParameterError, UnknownVehicleError, get_vehicle, vehicle_spec


@pytest.mark.parametrize(
    ("vehicle", "params", "expected"),
    [
        ("unicycle", {"v": 0.0}, r"'v'.*excluding 0"),
        ("car", {"v": 0}, r"'v'.*excluding 0"),
        ("car", {"l": 0.0}, r"'l'.*\[0.001, 1e\+06\]"),
        ("car", {"l": 1e-9}, r"'l' = 1e-09 is out of range: wheelbase must be in \[0.001, 1e\+06\] m"),
        ("car", {"l": 1e9}, r"'l'.*\[0.001, 1e\+06\] m"),
        ("car", {"l": -2.0}, r"'l'.*wheelbase"),
        ("car", {"max_steer": math.pi / 2}, r"'max_steer'.*\(0, 1.5708\)"),
        ("trailer", {"L": 0.0}, r"'L'.*\[0.001, inf\)"),
        ("trailer", {"L": 1e-9}, r"'L'.*\[0.001, inf\) m"),
        ("trailer", {"L": -1.0}, r"'L'"),
        ("hovercraft", {"m11": -1.0}, r"'m11'.*\[1e-09, inf\) kg"),
        ("hovercraft", {"m11": 1e-16}, r"'m11'.*\[1e-09, inf\) kg"),  # MuJoCo's raw mass error before
        ("hovercraft", {"m33": 0.0}, r"'m33'"),
        ("hovercraft", {"m33": 1e-16}, r"'m33'.*\[1e-09, inf\) kg m\^2"),
        ("hovercraft", {"d33": -0.1}, r"'d33'.*\[0, inf\)"),
        ("car", {"v": math.nan}, r"'v'"),
        ("car", {"v": math.inf}, r"'v'"),
        ("car", {"v": "fast"}, r"'v' must be a number"),
    ],
)
def test_invalid_values_name_parameter_and_range(vehicle, params, expected):
    with pytest.raises(ParameterError, match=expected):
        get_vehicle(vehicle, **params)


def test_unknown_parameter_suggests_near_name():
    with pytest.raises(ParameterError, match=r"no parameter 'wheelbase'.*its parameters: v, l"):
        get_vehicle("car", wheelbase=2.0)
    with pytest.raises(ParameterError, match=r"did you mean 'm11'"):
        get_vehicle("hovercraft", m12=2.0)


def test_unknown_vehicle_suggests_near_names():
    with pytest.raises(UnknownVehicleError, match=r"'hovercaft'.*did you mean 'hovercraft'"):
        vehicle_spec("hovercaft")
    with pytest.raises(UnknownVehicleError, match=r"known: unicycle, car, hovercraft, trailer"):
        vehicle_spec("boat")


def test_defaults_and_overrides():
    car = get_vehicle("car", v=20, l=2.7)
    assert car.params == {"v": 20.0, "l": 2.7, "u_max": 5.0, "max_steer": 1.4}
    assert get_vehicle("trailer").params["L"] == 10.0


@given(st.floats(max_value=0.0) | st.sampled_from([math.nan, math.inf, -math.inf]))
def test_any_nonpositive_wheelbase_is_rejected(value):
    with pytest.raises(ParameterError, match="'l'"):
        get_vehicle("car", l=value)


@given(st.floats(min_value=1e-3, max_value=1e6))
def test_any_wheelbase_in_its_range_is_accepted(value):
    assert get_vehicle("car", l=value).params["l"] == value


@pytest.mark.parametrize(
    ("vehicle", "name", "value"),
    [
        ("car", "l", 1e-3),
        ("car", "l", 1e6),
        ("trailer", "L", 1e-3),
        ("trailer", "L", 1e9),
        ("car", "l", 0.37),
        ("hovercraft", "m11", 1e-9),
        ("hovercraft", "m33", 1e-9),
    ],
)
def test_a_length_in_its_range_builds_a_model_without_a_mujoco_warning(vehicle, name, value):
    import warnings

    from models.physics import VehiclePhysics

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the binding turns a MuJoCo warning at build into a UserWarning
        VehiclePhysics.build(get_vehicle(vehicle, **{name: value}))

"""The Python defaults that are the plant FMUs' start values equal the modelDescriptions'."""

from __future__ import annotations

import dataclasses

import pytest
from support import pythonfmu_winch

from orchestrator.kite.model import KiteParameters
from orchestrator.kite.parameters import (
    UnknownVariableError,
    declared_variables,
    real_start,
    start_value,
)

# KiteParameters field -> (unit, variable)
KITE_PARAMETER_STARTS = {
    "mass": ("KitePlant", "mass"),
    "area": ("KitePlant", "area"),
    "rho_air": ("KitePlant", "rho_air"),
    "gravity": ("KitePlant", "gravity"),
    "tether_diameter": ("KitePlant", "tether_diameter"),
    "tether_density": ("KitePlant", "tether_density"),
    "tether_drag_coefficient": ("KitePlant", "tether_drag_coefficient"),
    "k_alpha": ("KitePlant", "k_alpha"),
    "drum_radius": ("WinchMotor", "drum_radius"),
    "drum_inertia": ("WinchMotor", "inertia"),
    "torque_constant": ("WinchMotor", "torque_constant"),
}


def test_kite_parameters_defaults_are_the_fmu_start_values() -> None:
    defaults = KiteParameters()
    assert {f.name for f in dataclasses.fields(KiteParameters)} == set(KITE_PARAMETER_STARTS)
    for field, (unit, name) in KITE_PARAMETER_STARTS.items():
        assert getattr(defaults, field) == start_value(unit, name), field


def test_pythonfmu_winch_defaults_are_the_c_unit_start_values() -> None:
    winch = declared_variables("WinchMotor")
    parameters = {name: v.start for name, v in winch.items() if v.causality == "parameter"}
    assert pythonfmu_winch.DEFAULTS == parameters


def test_start_values_are_typed_and_in_si_units() -> None:
    assert real_start("KitePlant", "theta_start") == pytest.approx(70.0 * 3.141592653589793 / 180)
    assert start_value("DrydenWind", "seed") == 1
    assert start_value("KitePlant", "polar_file") == "naca4415.csv"
    assert declared_variables("WinchMotor")["efficiency"].min_exclusive


@pytest.mark.parametrize(
    ("unit", "name", "reason"),
    [
        ("KitePlant", "theta", "KitePlant.theta: no start value declared"),
        ("KitePlant", "phi", "KitePlant.phi: not declared"),
        ("Tower", "height", "Tower.*: not a plant unit"),
    ],
)
def test_unknown_variables_are_named(unit: str, name: str, reason: str) -> None:
    with pytest.raises(UnknownVariableError, match=reason.replace("*", r"\*")):
        start_value(unit, name)


def test_the_3d_plant_declares_the_planar_plant_variables_as_they_are() -> None:
    """KitePlant3D is KitePlant plus azimuth and roll: the reader sees KitePlant's
    declarations (value reference, causality, start, range) unchanged, then its own."""
    planar = declared_variables("KitePlant")
    spatial = declared_variables("KitePlant3D")
    assert {name: spatial[name] for name in planar} == dict(planar)
    assert [name for name in spatial if name not in planar] == [
        "phi_start",
        "dphi_start",
        "roll_angle",
        "phi",
        "dphi",
        "y",
    ]
    assert real_start("KitePlant3D", "phi_start") == 0.0
    assert real_start("KitePlant3D", "roll_angle") == 0.0
    assert declared_variables("KitePlant3D")["roll_angle"].max == pytest.approx(
        3.141592653589793 / 2
    )

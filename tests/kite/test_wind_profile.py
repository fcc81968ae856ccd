"""WindProfile: W_n(z) against the formulas written out here, on floats, arrays and casadi."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from orchestrator.errors import WindProfileError
from orchestrator.kite.wind_profile import WindProfile, kite_height

HEIGHTS = np.array([0.5, 6.096, 10.0, 55.0, 171.0, 400.0])


def test_constant_profile_returns_the_reference_speed_itself() -> None:
    p = WindProfile.constant(10.0)
    assert p.speed(171.0) is p.reference_speed  # the same float: results bit for bit
    assert p.slope(3.0) == 0.0


def test_log_profile_is_the_log_law() -> None:
    p = WindProfile(7.0, "log", reference_height=10.0, roughness_length=0.1)
    expected = [7.0 * math.log(z / 0.1) / math.log(10.0 / 0.1) for z in HEIGHTS]
    # floats go through math.log: the same libm call as the formula, exactly
    assert [p.speed(float(z)) for z in HEIGHTS] == expected
    # numpy's log may differ from libm's by an ulp: 4 ulp of slack
    np.testing.assert_allclose(p.speed(HEIGHTS), expected, rtol=4 * np.finfo(float).eps, atol=0.0)
    assert p.speed(10.0) == 7.0
    slopes = [7.0 / (z * math.log(100.0)) for z in HEIGHTS]
    np.testing.assert_allclose([p.slope(float(z)) for z in HEIGHTS], slopes, rtol=1e-15)


def test_power_law_is_the_power_law() -> None:
    p = WindProfile(8.0, "power", reference_height=20.0, exponent=0.2)
    expected = [8.0 * (z / 20.0) ** 0.2 for z in HEIGHTS]
    assert [p.speed(float(z)) for z in HEIGHTS] == expected
    np.testing.assert_allclose(
        [p.slope(float(z)) for z in HEIGHTS],
        [0.2 * e / z for e, z in zip(expected, HEIGHTS, strict=True)],
        rtol=1e-15,
    )


@pytest.mark.parametrize("kind", ["log", "power"])
def test_slope_is_the_derivative_of_speed(kind: str) -> None:
    p = WindProfile(9.0, kind, exponent=0.3)
    z = ca.SX.sym("z")
    derivative = ca.Function("d", [z], [ca.jacobian(p.speed(z), z)])
    for h in HEIGHTS:
        # casadi's exact derivative against the closed form: rounding only
        assert float(derivative(h)) == pytest.approx(p.slope(float(h)), rel=1e-14)


@pytest.mark.parametrize("kind", ["log", "power"])
def test_casadi_expression_evaluates_as_the_float_formula(kind: str) -> None:
    p = WindProfile(9.0, kind, exponent=0.3)
    z = ca.SX.sym("z")
    f = ca.Function("w", [z], [p.speed(z)])
    for h in HEIGHTS:
        # casadi folds the constant ln(z_ref/z0) the same way; a few ulp of slack
        assert float(f(h)) == pytest.approx(p.speed(float(h)), rel=1e-15)


def test_power_law_with_exponent_zero_is_flat() -> None:
    p = WindProfile(10.0, "power", exponent=0.0)
    assert all(p.speed(float(z)) == 10.0 for z in HEIGHTS)


def test_scaled_to_puts_the_wanted_speed_at_the_height() -> None:
    start = kite_height(70.0 * math.pi / 180.0, 500.0)
    assert start == pytest.approx(171.01, abs=0.01)
    p = WindProfile(kind="log", roughness_length=0.1).scaled_to(start, 10.0)
    assert p.speed(start) == pytest.approx(10.0, rel=1e-15)  # one division and back
    assert p.reference_speed == pytest.approx(10.0 * math.log(100.0) / math.log(start / 0.1))


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"kind": "linear"}, "kind"),
        ({"kind": "log", "roughness_length": 0.0}, "roughness_length"),
        ({"kind": "log", "roughness_length": -1.0}, "roughness_length"),
        ({"kind": "log", "roughness_length": 20.0}, "reference_height"),
        ({"reference_height": 0.0}, "reference_height"),
        ({"exponent": -0.1}, "exponent"),
        ({"reference_speed": math.nan}, "reference_speed"),
    ],
)
def test_bad_fields_are_refused_by_name(fields: dict[str, object], name: str) -> None:
    with pytest.raises(WindProfileError) as info:
        WindProfile(**fields)  # type: ignore[arg-type]
    assert info.value.name == name


@pytest.mark.parametrize(("kind", "z"), [("log", 0.05), ("log", 0.0), ("power", 0.0)])
def test_heights_outside_the_domain_are_refused(kind: str, z: float) -> None:
    with pytest.raises(WindProfileError, match="defined for z >"):
        WindProfile(kind=kind).speed(z)

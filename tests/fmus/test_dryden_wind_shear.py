"""DrydenWind's mean wind profile W_n(z): parity with the Python profile, MIL-F-8785C's
W20 in σ_w, the altitude floor, the constant profile as before, and refused parameters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from support.fmu_harness import LoadedFmu

from orchestrator.kite.wind_profile import W20_HEIGHT, WindProfile

PROFILES = [
    WindProfile(6.2, "log", reference_height=10.0, roughness_length=0.1),
    WindProfile(8.0, "power", reference_height=20.0, exponent=0.2),
    WindProfile(9.0, "constant"),
]
ALTITUDES = [171.0, 120.5, 60.0, 30.0, 11.0, 10.0, 7.0, 2.0]


@pytest.fixture(scope="module")
def dryden(fmu_paths: dict[str, Path]) -> Path:
    return fmu_paths["DrydenWind"]


def walk(path: Path, parameters: dict[str, float | int], names: tuple[str, ...]) -> np.ndarray:
    """One sample at each of ALTITUDES (sample time = step = 0.01 s): outputs after it."""
    with LoadedFmu(path) as fmu:
        fmu.initialize(altitude=ALTITUDES[0], **parameters)
        rows = []
        for z in ALTITUDES:
            fmu.set(altitude=z)
            fmu.step(0.01)
            rows.append(fmu.get(*names))
        return np.array(rows)


@pytest.mark.parametrize("profile", PROFILES, ids=lambda p: p.kind)
def test_mean_wind_is_the_python_profile_at_the_floored_altitude(
    dryden: Path, profile: WindProfile
) -> None:
    names = ("wind_mean", "wind_x", "turbulence_x", "sigma_w")
    x = walk(dryden, {**profile.fmu_parameters(), "intensity_factor": 0.1, "seed": 3}, names)
    floor = 10.0  # altitude_min's default: the height σ and L use below it
    # the same operations in C and Python (math.log, pow): equal bit for bit
    assert list(x[:, 0]) == [profile.speed(max(z, floor)) for z in ALTITUDES]
    np.testing.assert_array_equal(x[:, 1], x[:, 0] + x[:, 2])
    # MIL-F-8785C: σ_w = μ W20 at every altitude, W20 the profile at 20 ft
    assert list(x[:, 3]) == [0.1 * profile.speed(W20_HEIGHT)] * len(ALTITUDES)


def test_flat_power_law_gives_the_constant_wind_bit_for_bit(dryden: Path) -> None:
    names = ("wind_x", "wind_y", "wind_z", "sigma_u", "sigma_w", "scale_length_u")
    common = {"wind_nominal": 8.5, "intensity_factor": 0.12, "seed": 21}
    constant = walk(dryden, common, names)
    flat = walk(dryden, {**common, "wind_profile": 2, "shear_exponent": 0.0}, names)
    np.testing.assert_array_equal(constant, flat)  # x**0 == 1 exactly


def test_shear_changes_the_advection_speed_with_nominal_airspeed_source(dryden: Path) -> None:
    """V = W_n(h), the mean wind at the kite: a log profile scaled to 10 m/s at 171 m
    gives the constant 10 m/s run's samples there, and other ones lower down."""
    names = ("turbulence_x", "turbulence_z")
    log = WindProfile(kind="log").scaled_to(171.0, 10.0)
    # σ = μ W20 differs between the two: compare the unit-variance states by σ = 1 m/s
    mu_log = 1.0 / log.speed(W20_HEIGHT)
    with LoadedFmu(dryden) as a, LoadedFmu(dryden) as b:
        a.initialize(altitude=171.0, seed=2, intensity_factor=0.1)
        b.initialize(altitude=171.0, seed=2, intensity_factor=mu_log, **log.fmu_parameters())
        a.step(0.01)
        b.step(0.01)
        # one sample at 171 m: the same T' = T_s W_n(171 m)/L; σ_w 1 against 1 to rounding
        ua, ub = np.array(a.get(*names)), np.array(b.get(*names))
        np.testing.assert_allclose(ub, ua, rtol=1e-13)  # σ_w = mu_log W20: 1 ± rounding
        for fmu in (a, b):
            fmu.set(altitude=40.0)
            for _ in range(50):
                fmu.step(0.01)
        assert not np.allclose(a.get(*names), b.get(*names), rtol=1e-6)


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"wind_profile": 1, "roughness_length": 10.0}, "reference_height = 10 m must exceed"),
        (
            {"wind_profile": 1, "roughness_length": 9.0, "reference_height": 50.0},
            "roughness_length = 9 m must be below 20 ft",
        ),
        (
            {"wind_profile": 1, "roughness_length": 5.0, "altitude_min": 4.0},
            "altitude_min = 4 m must exceed roughness_length = 5 m",
        ),
    ],
)
def test_inconsistent_log_parameters_fail_at_initialisation(
    dryden: Path, parameters: dict[str, float], message: str
) -> None:
    with LoadedFmu(dryden) as fmu:
        with pytest.raises(FMICallException, match="status 3"):
            fmu.initialize(**parameters)
        assert message in fmu.errors()


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("wind_profile", 3),
        ("wind_profile", -1),
        ("roughness_length", 0.0),
        ("roughness_length", -0.1),
        ("reference_height", 0.0),
        ("shear_exponent", -0.5),
        ("shear_exponent", float("inf")),
    ],
)
def test_bad_profile_parameters_are_refused_at_set_and_named(
    dryden: Path, name: str, value: float
) -> None:
    with LoadedFmu(dryden) as fmu:
        with pytest.raises(FMICallException, match="status 3"):
            fmu.set(**{name: value})
        assert f"{name} = " in fmu.errors()

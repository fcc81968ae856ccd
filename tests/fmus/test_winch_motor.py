"""WinchMotor against the analytic solution of J*domega/dt = T*r_d - k_m*u_e."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.fmu_harness import LoadedFmu

R_D, J, K_M, ETA = 0.3, 2.25, 2.0, 0.8  # the paper's values (FMU defaults)


@pytest.mark.parametrize(
    ("tension", "u_e", "speed_start"),
    [(1000.0, 200.0, 0.0), (350.0, 10.0, -3.0), (0.0, -40.0, 1.5)],
)
def test_constant_tension_and_voltage_give_the_analytic_motion(
    fmu_paths: dict[str, Path], tension: float, u_e: float, speed_start: float
) -> None:
    domega = (tension * R_D - K_M * u_e) / J
    omega0 = speed_start / R_D
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize(speed_start=speed_start, length_start=500.0)
        fmu.set(tension=tension, u_e=u_e)
        times, lengths, omegas = [], [], []
        for _ in range(300):
            fmu.step(0.01)
            times.append(fmu.time)
            length, omega = fmu.get("tether_length", "omega")
            lengths.append(length)
            omegas.append(omega)
        t = np.array(times)
        # RK4 integrates this polynomial motion exactly; only rounding remains
        np.testing.assert_allclose(omegas, omega0 + domega * t, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            lengths, 500.0 + R_D * (omega0 * t + 0.5 * domega * t**2), rtol=1e-12
        )
        accel, speed = fmu.get("reel_acceleration", "reel_speed")
        assert accel == pytest.approx(R_D * domega, rel=1e-12)
        assert speed == pytest.approx(R_D * (omega0 + domega * t[-1]), rel=1e-12, abs=1e-12)


def test_power_signs_and_efficiency_direction(fmu_paths: dict[str, Path]) -> None:
    """Reeling in against tension draws power (|P_e| = |P_m|/eta); reeling out delivers."""
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize(speed_start=-6.0)
        # quasi-steady: T = beta_e*u_e, so the drum does not accelerate
        tension = 600.0
        fmu.set(tension=tension, u_e=tension * R_D / K_M)
        p_mech, p_el, torque, accel = fmu.get(
            "power_mechanical", "power_electric", "motor_torque", "reel_acceleration"
        )
        assert accel == pytest.approx(0.0, abs=1e-12)
        assert p_mech == pytest.approx(tension * -6.0)
        assert torque == pytest.approx(-tension * R_D)
        # shaft power equals tether power when the drum does not accelerate
        assert p_el == pytest.approx(p_mech / ETA)
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize(speed_start=2.0)
        fmu.set(tension=5000.0, u_e=5000.0 * R_D / K_M)
        p_mech, p_el = fmu.get("power_mechanical", "power_electric")
        assert p_el == pytest.approx(ETA * p_mech)
        assert p_el > 0


def test_bad_parameters_are_rejected_with_their_names(fmu_paths: dict[str, Path]) -> None:
    for name, value in [
        ("drum_radius", 0.0),
        ("inertia", -2.0),
        ("efficiency", 1.5),
        ("solver_step", 1e-9),
        ("length_start", -5.0),
    ]:
        with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
            with pytest.raises(Exception, match="status 3"):
                fmu.set(**{name: value})
            assert f"{name} = " in fmu.errors()


def test_empty_drum_is_an_error_not_a_negative_length(fmu_paths: dict[str, Path]) -> None:
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize(length_start=1.0, speed_start=-6.0)
        fmu.set(tension=600.0, u_e=90.0)
        with pytest.raises(Exception, match="status 3"):
            for _ in range(100):
                fmu.step(0.01)
        assert "the drum is empty" in fmu.errors()
        # the step that would cross zero is refused: the last good length stays positive
        (length,) = fmu.get("tether_length")
        assert 0.0 < length < 0.1


def test_input_ramps_only_in_the_step_its_slope_was_set_for(fmu_paths: dict[str, Path]) -> None:
    """A slope (fmi2SetRealInputDerivatives) ramps its input over the next doStep only, and
    only that input: the next step holds the value set then, and u_e, without a slope, is
    held in both. The ramped inputs are listed afresh at every doStep."""
    tension, slope, u_e, h = 1000.0, 200.0, 5.0, 0.1  # [N], [N/s], [V], [s]
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize()
        fmu.set(tension=tension, u_e=u_e)
        fmu.slave.setRealInputDerivatives([fmu.vr("tension")], [1], [slope])
        fmu.step(h)
        (first,) = fmu.get("omega")
        fmu.set(tension=2.0 * tension)  # no slope for this step
        fmu.step(h)
        (second,) = fmu.get("omega")
    # J domega/dt = r_d T(t) - k_m u_e; omega is at most quadratic in t, which RK4
    # integrates exactly (up to rounding)
    ramped = (R_D * (tension * h + 0.5 * slope * h * h) - K_M * u_e * h) / J
    held = (R_D * 2.0 * tension - K_M * u_e) * h / J
    assert first == pytest.approx(ramped, rel=1e-12)
    assert second - first == pytest.approx(held, rel=1e-12)

"""The start of the polar's calibration on Table 1 rows (orchestrator/dive/polar_calibration.py)."""

from __future__ import annotations

import pytest

from orchestrator.dive.polar_calibration import INITIAL_PARAMETERS
from orchestrator.kite.aero.build_default_polar import XFOIL_FILE, fit_attached_parameters


def test_calibration_start_is_the_rounded_xfoil_fit() -> None:
    if not XFOIL_FILE.is_file():
        pytest.skip(f"shared data not found at {XFOIL_FILE}")
    fit = fit_attached_parameters()
    p = INITIAL_PARAMETERS
    # defaults are the fit rounded to the digits written in the dataclass
    assert p.zero_lift_angle_deg == pytest.approx(fit["zero_lift_angle_deg"], abs=0.005)
    assert p.lift_slope_per_deg == pytest.approx(fit["lift_slope_per_deg"], abs=5e-5)
    assert p.cd_min == pytest.approx(fit["cd_min"], abs=5e-6)
    assert p.cd_min_angle_deg == pytest.approx(fit["cd_min_angle_deg"], abs=0.005)
    assert p.cd_curvature_per_deg2 == pytest.approx(fit["cd_curvature_per_deg2"], abs=5e-8)

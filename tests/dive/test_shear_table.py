"""The shear table (orchestrator/dive/shear_table.py): its profile and its optimiser columns."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from orchestrator.constants import DEG
from orchestrator.dive.optimizer import PassivePhaseSpec, optimize
from orchestrator.dive.shear_table import (
    OPTIMIZER_COLUMNS,
    log_profile_at_start,
    shear_frame,
    shear_markdown,
)
from orchestrator.dive.table1 import paper_row


def test_the_profile_gives_the_constant_wind_at_the_start_height() -> None:
    profile = log_profile_at_start(PassivePhaseSpec())
    start = 500.0 * math.cos(70.0 * DEG)
    assert profile.speed(start) == pytest.approx(10.0, rel=1e-15)  # scaled there
    # W_n(10 m) = 10 ln(10/0.1)/ln(171.01/0.1) by the log law
    assert profile.reference_speed == pytest.approx(10.0 * math.log(100.0) / math.log(1710.1))


def test_the_table_holds_each_winds_own_optimum(tmp_path: Path) -> None:
    row = paper_row(-2.0, 6.0)
    frame, profile = shear_frame(tmp_path, rows=[row])
    spec = PassivePhaseSpec()
    constant = optimize(-2 * DEG, 6 * DEG, spec=spec).to_json_dict()
    log = optimize(-2 * DEG, 6 * DEG, spec=spec.with_wind_profile(profile)).to_json_dict()
    for key in OPTIMIZER_COLUMNS:
        assert frame[f"{key}_constant"].iloc[0] == constant[key]  # the same solve
        assert frame[f"{key}_log"].iloc[0] == log[key]
    text = shear_markdown(frame, profile)
    change = 100.0 * (log["P_cyc_kW"] / constant["P_cyc_kW"] - 1.0)
    assert "| -2 | 6 | " in text and f"| {change:.1f} |" in text
    assert "W20 = 5.521 m/s" in text  # 6.186 ln(60.96)/ln(100)

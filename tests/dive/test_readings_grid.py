"""bench/readings_grid.py: the grid of readings and its table, on fake records (the grid
itself is a long reproduction, run by hand: docs/robustness.md)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pandas as pd
import pytest

from orchestrator.paths import REPO_ROOT

_SPEC = importlib.util.spec_from_file_location("grid", REPO_ROOT / "bench" / "readings_grid.py")
grid = importlib.util.module_from_spec(_SPEC)  # type: ignore[arg-type]
_SPEC.loader.exec_module(grid)  # type: ignore[union-attr]


def _records(mu: list[float], wt: list[float]) -> pd.DataFrame:
    """Four rows, two per α∘ block, the paper's μ† 10 % and ‖W̄_t‖ 4 m/s on each."""
    return pd.DataFrame(
        {
            "alpha_crit_deg": [-3.0, -3.0, -2.0, -2.0],
            "sigma_ref_deg": [1.0, 2.0, 1.0, 2.0],
            "mu_dagger_pct": mu,
            "mu_dagger_pct_paper": [10.0] * 4,
            "Wt_max_mps": wt,
            "Wt_max_mps_paper": [4.0] * 4,
        }
    )


def test_the_grid_is_every_combination_with_the_default_first_and_empty() -> None:
    names = list(grid.readings())
    assert len(names) == 8 and len(set(names)) == 8
    assert names[0] == "rest-W_n-2" and grid.readings()[names[0]] == {}
    stationary_airspeed = grid.readings()["stationary-airspeed-2"]
    assert stationary_airspeed == {
        "units.wind.parameters.initial_state": 0,
        "units.wind.parameters.airspeed_source": 1,
    }
    assert grid.readings()["rest-W_n-1"] == {"python_units.controller.options.omega": 1.0}
    finer = grid.readings([2.0, 1.5])
    assert len(finer) == 8 and finer["rest-W_n-2"] == {}
    assert finer["rest-W_n-1.5"] == {"python_units.controller.options.omega": 1.5}
    assert "rest-W_n-1" not in finer


def test_summary_counts_rows_within_two_points_per_block() -> None:
    # Δμ† = -2 (within), +3 (not), +2 (within), NaN (infeasible: not within)
    s = grid.summary(_records([8.0, 13.0, 12.0, math.nan], [2.0, 4.0, 5.0, 3.0]))
    assert (s["within"], s["rows"]) == (2.0, 4.0)
    assert (s["within_-3"], s["within_-2"]) == (1.0, 1.0)
    assert s["mu_abs_dev"] == pytest.approx((2 + 3 + 2) / 3)  # NaN skipped, as pandas does
    assert s["wt_rel_-3"] == pytest.approx((-50 + 0) / 2)
    assert s["wt_rel_-2"] == pytest.approx((25 - 25) / 2)
    assert s["wt_abs_-2"] == pytest.approx(1.0)


def test_markdown_has_one_line_per_reading_with_its_axes() -> None:
    frames = {
        "rest-W_n-2": _records([10.0, 10.0, 10.0, 10.0], [4.0] * 4),
        "stationary-airspeed-1": _records([0.0, 0.0, 9.0, 29.0], [1.0, 1.0, 2.0, 2.0]),
    }
    lines = grid.markdown(frames).splitlines()
    assert len(lines) == 4 and lines[0].startswith("| filters at t = 0 | V | ω [rad/s] |")
    assert lines[2].startswith("| rest | W_n | 2 | 4/4 | 2/2 | 2/2 | 0.0 | +0 | +0 |")
    assert lines[3].startswith("| stationary | airspeed | 1 | 1/4 | 0/2 | 1/2 | 10.0 | -75 | -50 |")


def test_the_table_of_the_csv_is_the_table_of_the_records(tmp_path: Path) -> None:
    frames = {
        "rest-W_n-2": _records([10.0, 12.0, 10.0, 10.0], [4.0] * 4),
        "rest-W_n-1": _records([0.0, 0.0, 9.0, 29.0], [1.0, 1.0, 2.0, 2.0]),
    }
    path = tmp_path / "readings.csv"
    pd.concat([f.assign(reading=n) for n, f in frames.items()]).to_csv(path, index=False)
    assert grid.markdown(grid.frames_of_csv(path)) == grid.markdown(frames)

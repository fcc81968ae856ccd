"""A campaign's run store as the tests read it: how many runs it holds, and its records in
a form that two campaigns of the same runs share."""

from __future__ import annotations

import contextlib
import sqlite3
from pathlib import Path

import pandas as pd


def stored_runs(folder: Path) -> int:
    """Runs recorded in ``folder/runs.sqlite`` so far (0 before it exists).

    Read-only, without :class:`~orchestrator.cosim.campaign.RunStore`: safe while a
    campaign process writes the store.
    """
    path = folder / "runs.sqlite"
    if not path.exists():
        return 0
    with contextlib.closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True)) as db:
        try:
            return db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        except sqlite3.OperationalError:  # the driver has not made the table yet
            return 0


def comparable(frame: pd.DataFrame) -> pd.DataFrame:
    """Records without their wall times, sorted by run id.

    Everything else in a record is a function of the run's spec (seed, overrides) alone.
    """
    return frame.drop(columns=["wall_time_s"]).sort_values("run_id").reset_index(drop=True)

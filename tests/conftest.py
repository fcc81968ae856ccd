"""Shared fixtures: the plant FMUs are built once per session (if stale)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from orchestrator.kite.fmus import ensure_fmus
from orchestrator.kite.fmus import fmu_paths as fmu_paths_in


@pytest.fixture(scope="session")
def fmu_paths() -> dict[str, Path]:
    """Model identifier -> path of the built FMU (KitePlant, WinchMotor, DrydenWind).

    With ``KITECOSIM_FMU_DIR`` set, the FMUs in that folder are tested as they
    are (no build): the way to validate FMUs built elsewhere.
    """
    prebuilt = os.environ.get("KITECOSIM_FMU_DIR")
    if prebuilt:
        return fmu_paths_in(Path(prebuilt))
    return ensure_fmus()


@pytest.fixture(scope="module")
def client_two() -> object:
    """A local Dask cluster of 2 worker processes (one thread each), per test module."""
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
    )
    client = Client(cluster)
    yield client
    client.close()
    cluster.close()

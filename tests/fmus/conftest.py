"""Fixtures of the FMU tests: the dive's block FMUs, built with the plant FMUs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from orchestrator.dive.block_fmus import BLOCKS, ensure_fmus
from orchestrator.dive.block_fmus import fmu_paths as all_fmu_paths


@pytest.fixture(scope="session")
def block_fmu_paths() -> dict[str, Path]:
    """Model identifier -> path of the built block FMU (DiveReference, DiveController,
    DiveMonitor); with ``KITECOSIM_FMU_DIR`` set, those in that folder, as they are
    (the ``fmu_paths`` rule)."""
    prebuilt = os.environ.get("KITECOSIM_FMU_DIR")
    paths = all_fmu_paths(Path(prebuilt)) if prebuilt else ensure_fmus()
    return {name: paths[name] for name in BLOCKS}

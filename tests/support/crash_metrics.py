"""Metrics functions for campaign tests, imported by Dask workers (PYTHONPATH=tests/support)."""

from __future__ import annotations

import os

from orchestrator.kite.metrics import plant_metrics

#: a run with this seed kills its worker process (as a segfaulting FMU would)
FATAL_SEED = 666


def crash_on_fatal_seed(result: object) -> dict[str, float]:
    if result.metadata["master_seed"] == FATAL_SEED:  # type: ignore[attr-defined]
        os._exit(1)
    return plant_metrics(result)

"""A campaign's runs: their specs, their seeds and their scenario overrides.

Seeds come from one master seed (:func:`draw_seeds`), so a campaign is reproducible and
every run sees different turbulence. :func:`draw_seeds` is prefix-consistent (the first 10
of 30 seeds are the 10 seeds of a 10-run campaign): a rerun with more runs extends a
campaign.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np

from orchestrator.errors import ScenarioError


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign.

    Attributes
    ----------
    run_id : str
        Unique key in the store.
    seed : int
        Master seed of the run (``run.seed``).
    overrides : dict
        Dotted scenario keys to set, e.g. ``{"units.wind.parameters.intensity_factor": 0.1}``.
    tags : dict
        Extra columns copied into the record (e.g. the level of a search).
    """

    run_id: str
    seed: int
    overrides: dict[str, object] = field(default_factory=dict)
    tags: dict[str, object] = field(default_factory=dict)


def draw_seeds(master_seed: int, count: int, stream: str = "") -> list[int]:
    """``count`` run seeds from one master seed (numpy SeedSequence), stable across
    processes and platforms. ``stream`` separates independent families of runs."""
    key = [master_seed & 0xFFFFFFFF] + [ord(c) for c in stream]
    seq = np.random.SeedSequence(key)
    return [int(s & 0x7FFFFFFF) for s in seq.generate_state(count, dtype=np.uint32)]


def apply_overrides(data: dict, overrides: dict[str, object], file: str) -> dict:
    """A copy of a scenario dict with dotted keys set (tables created as needed)."""
    out = copy.deepcopy(data)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(
                    file, dotted, "override goes through a value that is not a table"
                )
        node[parts[-1]] = value
    return out

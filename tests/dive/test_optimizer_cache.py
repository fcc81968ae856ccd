"""The optimiser's IPOPT solvers through the on-disk function cache
(orchestrator.dive.optimizer.nlp via orchestrator.cosim.native.function_cache): an
optimiser whose solvers are loaded gives the freshly built one's result bit for bit
(IPOPT runs the same arithmetic on the same expression graph), and a changed
definition builds anew."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from orchestrator.constants import DEG
from orchestrator.cosim import native
from orchestrator.dive.optimizer import InfeasibleError, OptimizerResult, SlotOptimizer
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar


def _values(result: OptimizerResult) -> dict[str, object]:
    """Every field but the timings."""
    return {f.name: getattr(result, f.name) for f in dataclasses.fields(result) if f.compare}


def _assert_identical(a: OptimizerResult, b: OptimizerResult) -> None:
    left, right = _values(a), _values(b)
    slots_a, slots_b = left.pop("slots"), right.pop("slots")
    assert left == right  # floats compared with ==: bit for bit
    for f in dataclasses.fields(slots_a):
        assert np.array_equal(getattr(slots_a, f.name), getattr(slots_b, f.name), equal_nan=True), (
            f.name
        )


@pytest.fixture
def cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(native, "CACHE_DIR", tmp_path)
    return tmp_path


def test_loaded_solvers_give_the_built_result_bit_for_bit(cache_dir: Path) -> None:
    polar = read_polar(DEFAULT_POLAR)
    built = SlotOptimizer(polar)
    fresh = built.optimize(-2 * DEG, 6 * DEG)
    with pytest.raises(InfeasibleError) as fresh_infeasible:  # the max-σ solver too
        built.optimize(-2 * DEG, 30 * DEG)
    entries = sorted(p.name for p in (cache_dir / "casadi").iterdir())
    assert any(name.startswith("passive_power_warm_fast_") for name in entries)
    assert any(name.startswith("passive_sigma_") for name in entries)

    loaded = SlotOptimizer(polar)
    again = loaded.optimize(-2 * DEG, 6 * DEG)
    with pytest.raises(InfeasibleError) as loaded_infeasible:
        loaded.optimize(-2 * DEG, 30 * DEG)
    assert loaded.nlp._expressions == {}  # nothing was built: every solver came from disk
    _assert_identical(fresh, again)
    assert loaded_infeasible.value.best_sigma == fresh_infeasible.value.best_sigma
    _assert_identical(fresh_infeasible.value.best, loaded_infeasible.value.best)
    assert sorted(p.name for p in (cache_dir / "casadi").iterdir()) == entries


def test_changed_definition_builds_anew(cache_dir: Path) -> None:
    polar = read_polar(DEFAULT_POLAR)
    SlotOptimizer(polar).nlp.solver("power", "fast")
    first = {p.name for p in (cache_dir / "casadi").iterdir()}
    other = SlotOptimizer(polar, ipopt_options={"ipopt.tol": 1e-9})
    other.nlp.solver("power", "fast")
    assert other.nlp._expressions  # built, not loaded
    second = {p.name for p in (cache_dir / "casadi").iterdir()} - first
    assert len(second) == 1 and next(iter(second)).startswith("passive_power_fast_")

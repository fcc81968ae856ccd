"""Names in scenario files and run folders are a public interface: every ``module:name`` a
shipped or earlier-written scenario (or a ``--metrics`` option) holds still resolves, the
old names of the flat package (before issue 11) to the very objects of the new ones, and an
old-style dive scenario runs bit for bit as the one written today. A stop condition's
status is a label of the scenario's own."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import pandas as pd
import pytest
from support.dive_reference import OMEGA

import orchestrator
from orchestrator.compat import MOVED_MODULES, import_named_module
from orchestrator.constants import DEG
from orchestrator.cosim.campaign import execute_run, resolve_metrics
from orchestrator.cosim.python_unit import python_unit_class
from orchestrator.cosim.scenario import dump_scenario, parse_scenario
from orchestrator.dive.control import Reference
from orchestrator.dive.scenarios import dive_scenario_dict
from orchestrator.errors import ScenarioError

#: Python unit classes: old name -> the name a scenario written today holds
UNIT_CLASSES = {
    "orchestrator.control:TrackingController": "orchestrator.dive.control:TrackingController",
    "orchestrator.control:DiveReference": "orchestrator.dive.control:DiveReference",
    "orchestrator.control:RobustnessMonitor": "orchestrator.dive.control:RobustnessMonitor",
    "orchestrator.python_units:ConstantInputs": "orchestrator.cosim.python_unit:ConstantInputs",
}
#: metrics functions (a campaign's ``--metrics``, kept in its store's job): old -> new
METRICS = {
    "orchestrator.dive:dive_metrics": "orchestrator.dive.scenarios:dive_metrics",
    "orchestrator.campaign:default_metrics": "orchestrator.kite.metrics:plant_metrics",
}
#: a short dive [s]: long enough for the controller and the turbulence to act
STOP_TIME = 3.0
#: the dive's master seed (its turbulence)
SEED = 3


@pytest.mark.parametrize("old", sorted(UNIT_CLASSES))
def test_an_old_unit_class_name_is_the_new_class(old: str) -> None:
    assert python_unit_class(old) is python_unit_class(UNIT_CLASSES[old])


@pytest.mark.parametrize("old", sorted(METRICS))
def test_an_old_metrics_name_is_the_new_function(old: str) -> None:
    assert resolve_metrics(old) is resolve_metrics(METRICS[old])


@pytest.mark.parametrize("old", sorted(MOVED_MODULES))
def test_every_moved_module_imports_under_its_old_name(old: str) -> None:
    assert import_named_module(old) is importlib.import_module(MOVED_MODULES[old])


def test_every_old_name_goes_through_the_map() -> None:
    # guards the lists above: each old module is one the map knows
    for old in [*UNIT_CLASSES, *METRICS]:
        assert old.partition(":")[0] in MOVED_MODULES, old


def stop_document(status: object, tmp_path: Path) -> dict:
    """A scenario document with one stop condition of ``status``."""
    # parse_scenario reads the system (its components' bound values)
    (tmp_path / "empty.ssd").write_text(
        '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/'
        'SystemStructureDescription" version="1.0" name="empty">'
        '<ssd:System name="empty"/></ssd:SystemStructureDescription>'
    )
    return {
        "system": "empty.ssd",
        "stop": [{"signal": "plant.height", "below": 0.0, "status": status}],
    }


@pytest.mark.parametrize("status", ["completed", "landed", "stall_2", "_x", "a" * 32])
def test_a_stop_status_is_a_label_of_the_scenario(status: str, tmp_path: Path) -> None:
    scenario = parse_scenario(stop_document(status, tmp_path), tmp_path / "s.toml")
    assert scenario.stop[0].status == status


@pytest.mark.parametrize("status", ["", "two words", "2nd", "crash!", "a" * 33, "error", 3])
def test_a_malformed_or_reserved_stop_status_is_refused(status: object, tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"s\.toml: stop\[0\]\.status: "):
        parse_scenario(stop_document(status, tmp_path), tmp_path / "s.toml")


def dive_document(old_names: bool) -> dict:
    """A short turbulent dive as a scenario document, naming its classes the old way or the
    new."""
    doc = dive_scenario_dict(
        Reference.from_paper_units(OMEGA), -2 * DEG, intensity_factor=0.1, seed=SEED
    )
    doc["run"]["stop_time"] = STOP_TIME
    if old_names:
        new_to_old = {new: old for old, new in UNIT_CLASSES.items()}
        for unit in doc["python_units"].values():
            unit["class"] = new_to_old[unit["class"]]
    return doc


def assert_bit_identical(a: pd.DataFrame, b: pd.DataFrame) -> None:
    assert list(a.columns) == list(b.columns)
    for column in a.columns:
        x, y = a[column].to_numpy(), b[column].to_numpy()
        if x.dtype.kind == "f":
            assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), column
        else:
            assert x.tolist() == y.tolist(), column


def test_an_old_style_dive_scenario_runs_as_the_new_one(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    files = {}
    for old_names in (False, True):
        path = tmp_path / ("old.toml" if old_names else "new.toml")
        path.write_text(dump_scenario(dive_document(old_names)))
        files[old_names] = path
    assert "orchestrator.control:TrackingController" in files[True].read_text()
    new, old = orchestrator.run(files[False]), orchestrator.run(files[True])
    assert new.status != "error" and len(new.data) > 100, new.reason
    assert (old.status, old.reason, old.end_time) == (new.status, new.reason, new.end_time)
    assert_bit_identical(old.data, new.data)
    # the same as a campaign member, with the metrics named the old way and the new
    old_metrics = "orchestrator.dive:dive_metrics"
    records = [
        execute_run(str(files[True]), {}, SEED, old_metrics),
        execute_run(str(files[False]), {}, SEED, METRICS[old_metrics]),
    ]
    for record in records:
        record.pop("wall_time_s")
    # JSON writes each float with repr: the same text is the same double
    assert json.dumps(records[0]) == json.dumps(records[1])

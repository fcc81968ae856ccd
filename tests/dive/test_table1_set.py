"""``kitecosim table1 --set``: the overrides reach every row's dive and its store's job; a bad
key is refused before any run; without ``--set`` the dives are the ones they always were."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.dask_cluster import refuse_clients
from support.dive_reference import OMEGA

from orchestrator.constants import DEG
from orchestrator.cosim.master import Master
from orchestrator.dive.control import Reference
from orchestrator.dive.optimizer import OptimizerResult
from orchestrator.dive.scenarios import dive_metrics, dive_scenario, dive_scenario_dict
from orchestrator.dive.table1 import paper_row, solve_table1

REFERENCE = Reference.from_paper_units(OMEGA)
INITIAL_STATE = "units.wind.parameters.initial_state"
OMEGA_KEY = "python_units.controller.options.omega"


@pytest.fixture(scope="module")
def solved() -> list:
    outcome = solve_table1([paper_row(-2, 6)])
    assert isinstance(outcome[0][1], OptimizerResult)
    return outcome


def test_no_overrides_leave_the_dive_as_it_was() -> None:
    plain = dive_scenario_dict(REFERENCE, -2 * DEG)
    assert dive_scenario_dict(REFERENCE, -2 * DEG, overrides=None) == plain
    assert dive_scenario_dict(REFERENCE, -2 * DEG, overrides={}) == plain
    assert plain["units"]["wind"]["parameters"]["initial_state"] == 1  # the documented default


def test_an_override_changes_its_key_only_and_is_set_before_completion() -> None:
    plain = dive_scenario_dict(REFERENCE, -2 * DEG)
    doc = dive_scenario_dict(REFERENCE, -2 * DEG, overrides={INITIAL_STATE: 0})
    assert doc["units"]["wind"]["parameters"]["initial_state"] == 0
    doc["units"]["wind"]["parameters"]["initial_state"] = 1
    assert doc == plain
    # set before the completion: the controller's model takes the overridden mass
    heavy = dive_scenario_dict(REFERENCE, -2 * DEG, overrides={"units.kite.parameters.mass": 30.0})
    assert heavy["python_units"]["controller"]["options"]["mass"] == 30.0


def test_a_controller_override_reaches_the_flown_dive() -> None:
    """The closed loop of a slower θ̇ loop tracks less tightly: the override is flown."""
    errors = []
    for overrides in (None, {OMEGA_KEY: 0.5}):
        with Master(dive_scenario(REFERENCE, -2 * DEG, overrides=overrides)) as master:
            errors.append(dive_metrics(master.run(progress=False))["dtheta_error_max_degps"])
    assert errors[1] > errors[0], errors


def test_row_stores_know_the_overrides(solved: list, tmp_path: Path) -> None:
    from orchestrator.cosim.campaign import CampaignError
    from orchestrator.dive.table1_campaign import claim_row_stores

    claim_row_stores(solved, tmp_path, runs=4, overrides={INITIAL_STATE: 0})
    claim_row_stores(solved, tmp_path, runs=4, overrides={INITIAL_STATE: 0})  # same: accepted
    with pytest.raises(CampaignError) as caught:
        claim_row_stores(solved, tmp_path, runs=4)  # the default reading: another job
    assert f"scenario.{INITIAL_STATE}: 0 -> 1" in str(caught.value)


@pytest.mark.parametrize(
    ("setting", "says"),
    [
        ("units.wind.parameters.bogus=1", "has no variable 'bogus'"),
        (f"{INITIAL_STATE}=7", "outside its admissible range"),
        ("python_units.controller.options.omegax=3", "unknown options ['omegax']"),
        ("units.kite.parameters.mass=10", "table1 sets it"),
        ("units.wind.parameters.intensity_factor=0.1", "table1 sets it"),
    ],
)
def test_a_bad_set_is_refused_in_one_line_before_any_run(
    setting: str,
    says: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from orchestrator.cli import main

    refuse_clients(monkeypatch, "orchestrator.dive.table1_campaign.start_client")
    code = main(["table1", "--rows=-2:6", "--runs", "2", "--out", str(tmp_path), "--set", setting])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    key = setting.partition("=")[0]
    assert lines[0].startswith(f"kitecosim table1: --set {key}=") and says in lines[0]
    assert not (tmp_path / "table1.csv").exists()
    assert not (tmp_path / "campaigns").exists()

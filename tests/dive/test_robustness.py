"""μ† search: the two deciding levels are run, failing levels stop early, a rerun
resumes from the store without running anything, and the scenario file round-trips."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from support.dask_cluster import refuse_clients
from support.dive_reference import OMEGA
from support.run_records import stored_runs

from orchestrator.constants import DEG
from orchestrator.cosim.bundle import describe_bundle
from orchestrator.cosim.campaign import CampaignError, RunStore
from orchestrator.cosim.scenario import dump_scenario
from orchestrator.dive.control import Reference
from orchestrator.dive.robustness import admissible_turbulence
from orchestrator.dive.scenarios import dive_scenario_dict


def test_scenario_document_round_trips_through_toml() -> None:
    doc = dive_scenario_dict(Reference.from_paper_units(OMEGA), -2 * DEG)
    assert tomllib.loads(dump_scenario(doc)) == doc  # floats written with repr: bit for bit


def test_search_runs_the_deciding_levels_and_resumes(
    fmu_paths: dict[str, Path], tmp_path: Path, client_two: object
) -> None:
    doc = dive_scenario_dict(Reference.from_paper_units(OMEGA), -2 * DEG)
    doc["run"]["stop_time"] = 12.0  # a shortened dive keeps the test fast; 20 m reeled in
    doc["stop"] = [s for s in doc["stop"] if s["status"] != "completed"]
    # 40 % turbulence (sigma_w = 4 m/s) ends the dive early: a failing level exists
    kwargs = dict(
        runs=4, max_failures=1, mu_max_pct=40, master_seed=5, client=client_two, progress=False
    )
    result = admissible_turbulence(doc, tmp_path, **kwargs)
    levels = {lv.mu_pct: lv for lv in result.levels}
    assert result.mu_dagger_pct is not None and not result.capped
    mu = result.mu_dagger_pct
    assert levels[mu].passed and levels[mu].runs == 4 and levels[mu].failures <= 1
    assert not levels[mu + 1].passed
    assert levels[mu + 1].runs < 4 or levels[mu + 1].failures >= 2
    assert result.wt_max_mps == levels[mu].turbulence_max_mps > 0
    for lv in result.levels:  # a failing level stops as soon as it is decided
        if not lv.passed:
            assert lv.failures == 2
    before = stored_runs(tmp_path)
    again = admissible_turbulence(doc, tmp_path, **kwargs)
    after = stored_runs(tmp_path)
    assert (again.mu_dagger_pct, again.wt_max_mps) == (mu, result.wt_max_mps)
    assert after == before  # nothing was run again


# ---------------------------------------------------------------- a store knows its job

OTHER_ROW = {**OMEGA, "gamma_theta_degps": -5.0}  # another row's reference (σ_ref differs)
SEARCH = dict(runs=2, max_failures=1, mu_max_pct=2, master_seed=5, progress=False)


def short_dive(omega: dict[str, float]) -> dict:
    doc = dive_scenario_dict(Reference.from_paper_units(omega), -2 * DEG)
    doc["run"]["stop_time"] = 12.0  # a shortened dive keeps the test fast
    return doc


@pytest.fixture(scope="module")
def searched(
    fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory, client_two: object
) -> Path:
    """The folder of a finished small search (tests work on copies of it)."""
    folder = tmp_path_factory.mktemp("searched") / "row"
    admissible_turbulence(short_dive(OMEGA), folder, client=client_two, **SEARCH)
    return folder


@pytest.fixture
def row_folder(searched: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(searched, tmp_path / "row"))


def test_the_same_search_resumes_and_says_so(
    row_folder: Path, capsys: pytest.CaptureFixture
) -> None:
    before = stored_runs(row_folder)
    assert before > 0
    # a client that cannot run anything: every level is in the store
    admissible_turbulence(short_dive(OMEGA), row_folder, client=object(), **SEARCH)
    said = capsys.readouterr().err
    assert f"resuming: {before} runs done in {row_folder / 'runs.sqlite'}" in said
    assert stored_runs(row_folder) == before


@pytest.mark.parametrize(
    ("omega", "change", "named"),
    [
        (OTHER_ROW, {}, "scenario.python_units.reference.options.gamma_theta_degps: -5.8 -> -5.0"),
        (OMEGA, {"runs": 3}, "runs: 2 -> 3"),
        (OMEGA, {"max_failures": 0}, "max_failures: 1 -> 0"),
        (OMEGA, {"master_seed": 6}, "seed: 5 -> 6"),
    ],
    ids=["other-row", "other-runs", "other-max-failures", "other-seed"],
)
def test_a_search_of_another_job_is_refused_before_anything_is_written(
    row_folder: Path, omega: dict[str, float], change: dict, named: str
) -> None:
    scenario_before = (row_folder / "scenario.toml").read_bytes()
    runs_before = stored_runs(row_folder)
    with pytest.raises(CampaignError) as caught:
        # a client that cannot run anything: the refusal comes first
        admissible_turbulence(
            short_dive(omega), row_folder, client=object(), **{**SEARCH, **change}
        )
    message = str(caught.value)
    assert message.startswith(f"{row_folder / 'runs.sqlite'}: holds the runs of another job (")
    assert named in message and "--force-new" in message
    assert (row_folder / "scenario.toml").read_bytes() == scenario_before  # not overwritten
    assert stored_runs(row_folder) == runs_before


def test_force_new_discards_the_search_of_another_row(row_folder: Path, client_two: object) -> None:
    doc = short_dive(OTHER_ROW)
    result = admissible_turbulence(doc, row_folder, client=client_two, force_new=True, **SEARCH)
    # the folder's scenario is the new row's, as a bundle writes it (relative paths)
    bundled = describe_bundle(doc, None).document
    assert (row_folder / "scenario.toml").read_text() == dump_scenario(bundled)
    store = RunStore(row_folder / "runs.sqlite")
    job = store.job()
    count = len(store.records())
    store.close()
    assert job is not None and job["scenario"] == bundled
    assert count == sum(lv.runs for lv in result.levels)  # only the new search's runs


def test_cli_robustness_on_the_folder_of_another_row_is_one_line_exit_2(
    row_folder: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import json

    from orchestrator.cli import main

    refuse_clients(monkeypatch, "orchestrator.dive.robustness.start_client")
    reference = tmp_path / "other.json"
    reference.write_text(json.dumps(OTHER_ROW))
    scenario_before = (row_folder / "scenario.toml").read_bytes()
    code = main(["robustness", "--reference", str(reference), "--out", str(row_folder)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(
        f"kitecosim robustness: {row_folder / 'runs.sqlite'}: holds the runs of another job ("
    )
    assert lines[0].endswith("rerun with --force-new to discard them, or choose another --out")
    assert (row_folder / "scenario.toml").read_bytes() == scenario_before


def test_a_flagged_completion_passes_its_level_and_is_counted(
    fmu_paths: dict[str, Path], tmp_path: Path, client_two: object
) -> None:
    """μ† keeps the paper's criterion (eq. 13). A pitch input capped at 0.5 V (the law
    asks up to 1.2 V) sits on its limit for 60-75 % of every run: each run reels in its
    10 m and ends ``completed_limited``. Those runs pass their level; ``flagged`` counts
    them, and ‖W̄_t‖ is taken over them."""
    doc = dive_scenario_dict(
        Reference.from_paper_units(OMEGA), -2 * DEG, controller={"u_alpha_max": 0.5}
    )
    doc["python_units"]["monitor"]["options"]["tether_end"] = 490.0  # 10 m: a fast test
    result = admissible_turbulence(
        doc, tmp_path, runs=2, max_failures=0, mu_max_pct=2, master_seed=5,
        client=client_two, progress=False,
    )  # fmt: skip
    assert (result.mu_dagger_pct, result.capped) == (2, True)
    levels = {lv.mu_pct: lv for lv in result.levels}
    assert levels[0].flagged == levels[0].runs == 1
    assert levels[2].flagged == levels[2].runs == 2 and levels[2].failures == 0
    assert result.wt_max_mps == levels[2].turbulence_max_mps > 0.0
    frame = result.levels_frame()
    assert list(frame["flagged"]) == [1, 2]

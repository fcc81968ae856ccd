"""Campaign stores know their job: the same job resumes, another is refused in one line
naming the differences, ``--force-new`` starts afresh; the store holds what its runs read;
one-line errors of the campaign verb (bad ``--metrics``, ``--set`` typos, failing metrics).

Python-level logic on top of the campaign machinery: not part of the sanitizer run (which
runs ``test_campaign.py`` for the FMUs on Dask workers)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from support.dask_cluster import refuse_clients

from orchestrator.cosim.campaign import (
    BASE_COLUMNS,
    CampaignError,
    RunSpec,
    RunStore,
    draw_seeds,
    execute_run,
    run_campaign,
)
from orchestrator.paths import REPO_ROOT

TURBULENT = REPO_ROOT / "scenarios" / "open_loop_turbulence.toml"


# ---------------------------------------------------------------- a store knows its job

BASE_OPTIONS = ["--set", "run.stop_time=2.0", "--set", "units.wind.parameters.intensity_factor=0.1"]


def cli_campaign(
    out: Path,
    client: object,
    *options: str,
    scenario: Path = TURBULENT,
    seed: int = 5,
    runs: int = 6,
) -> int:
    """``kitecosim campaign`` in this process, on the scheduler of ``client``."""
    from orchestrator.cli import main

    address = client.scheduler.address  # type: ignore[attr-defined]
    return main(
        [
            "campaign",
            str(scenario),
            "--runs",
            str(runs),
            "--seed",
            str(seed),
            *options,
            "--scheduler",
            address,
            "--out",
            str(out),
        ]
    )


def read_records(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "records.csv")


@pytest.fixture(scope="module")
def base_campaign(
    fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory, client_two: object
) -> Path:
    """A finished 6-run campaign (seed 5, mu = 0.1, 2 s); tests work on copies of it."""
    out = tmp_path_factory.mktemp("base") / "camp"
    assert cli_campaign(out, client_two, *BASE_OPTIONS) == 0
    return out


@pytest.fixture
def camp(base_campaign: Path, tmp_path: Path) -> Path:
    import shutil

    return Path(shutil.copytree(base_campaign, tmp_path / "camp"))


@pytest.fixture
def no_dask(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any start of a Dask client fails the test (checks must come before dispatching)."""

    refuse_clients(monkeypatch, "orchestrator.cosim.campaign.driver.start_client")


def test_the_same_job_resumes_and_says_so_without_running_again(
    camp: Path, client_two: object, capsys: pytest.CaptureFixture
) -> None:
    before = read_records(camp)
    capsys.readouterr()
    assert cli_campaign(camp, client_two, *BASE_OPTIONS) == 0
    captured = capsys.readouterr()
    assert "resuming: 6 of 6 runs done" in captured.err
    assert captured.out.startswith("6 runs in ")
    # nothing ran again: the wall times (which no rerun repeats to the bit) are the stored ones
    pd.testing.assert_frame_equal(read_records(camp), before, check_exact=True)


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (
            {
                "options": [
                    "--set",
                    "run.stop_time=2.0",
                    "--set",
                    "units.wind.parameters.intensity_factor=0.2",
                ]
            },
            "overrides.units.wind.parameters.intensity_factor: 0.1 -> 0.2",
        ),
        ({"seed": 6}, "seed: 5 -> 6"),
        (
            {"scenario": REPO_ROOT / "scenarios" / "open_loop_reel_in.toml"},
            'scenario.name: "open_loop_turbulence" -> "open_loop_reel_in"',
        ),
        (
            {"options": ["--set", "run.stop_time=2.0"]},
            "overrides.units.wind.parameters.intensity_factor: 0.1 -> (none)",
        ),
    ],
    ids=["other-set-value", "other-seed", "other-scenario", "set-removed"],
)
def test_a_different_job_is_refused_in_one_line_naming_the_difference(
    camp: Path,
    client_two: object,
    capsys: pytest.CaptureFixture,
    no_dask: None,
    change: dict,
    named: str,
) -> None:
    before = read_records(camp)
    capsys.readouterr()
    options = change.get("options", BASE_OPTIONS)
    code = cli_campaign(
        camp,
        client_two,
        *options,
        scenario=change.get("scenario", TURBULENT),
        seed=change.get("seed", 5),
    )
    captured = capsys.readouterr()
    assert code == 2, captured.err
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert line.startswith(f"kitecosim campaign: {camp / 'runs.sqlite'}: holds the runs of another")
    assert named in line
    assert "--force-new" in line and "--out" in line
    assert captured.out == ""
    pd.testing.assert_frame_equal(read_records(camp), before, check_exact=True)  # untouched
    store = RunStore(camp / "runs.sqlite")
    assert len(store.records()) == 6 and store.job()["seed"] == 5  # type: ignore[index]
    store.close()


def test_force_new_discards_the_old_store_and_starts_afresh(
    camp: Path, client_two: object, capsys: pytest.CaptureFixture
) -> None:
    assert (camp / "runs.sqlite-wal").exists() or (camp / "runs.sqlite").exists()
    capsys.readouterr()
    assert cli_campaign(camp, client_two, *BASE_OPTIONS, "--force-new", seed=6, runs=3) == 0
    captured = capsys.readouterr()
    assert "resuming" not in captured.err
    assert captured.out.startswith("3 runs in ")
    records = read_records(camp)
    assert list(records["seed"]) == draw_seeds(6, 3)
    store = RunStore(camp / "runs.sqlite")
    assert len(store.records()) == 3  # the six runs of seed 5 are gone
    assert store.job()["seed"] == 6  # type: ignore[index]
    store.close()


def test_fewer_runs_report_only_the_requested_subset(
    camp: Path, client_two: object, capsys: pytest.CaptureFixture, no_dask: None
) -> None:
    """The seeds of 4 runs are the first 4 of 6 (draw_seeds is prefix-consistent, so the run
    count is not part of the job): the stored runs answer, and only those 4 are reported."""
    assert draw_seeds(5, 4) == draw_seeds(5, 6)[:4]
    before = read_records(camp)
    capsys.readouterr()
    assert cli_campaign(camp, client_two, *BASE_OPTIONS, runs=4) == 0  # no Dask: all stored
    captured = capsys.readouterr()
    assert "resuming: 4 of 4 runs done" in captured.err
    assert captured.out.startswith("4 runs in ") and "4 completed" in captured.out
    pd.testing.assert_frame_equal(read_records(camp), before.iloc[:4], check_exact=True)


def test_more_runs_extend_the_campaign(
    camp: Path, client_two: object, capsys: pytest.CaptureFixture
) -> None:
    before = read_records(camp)
    capsys.readouterr()
    assert cli_campaign(camp, client_two, *BASE_OPTIONS, runs=8) == 0
    assert "resuming: 6 of 8 runs done" in capsys.readouterr().err
    after = read_records(camp)
    assert list(after["seed"]) == draw_seeds(5, 8)
    pd.testing.assert_frame_equal(after.iloc[:6], before, check_exact=True)  # not run again


def test_a_store_of_an_earlier_kitecosim_is_refused(
    fmu_paths: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture, no_dask: None
) -> None:
    import sqlite3

    out = tmp_path / "old"
    out.mkdir()
    db = sqlite3.connect(out / "runs.sqlite")  # the schema of the earlier RunStore, no job
    db.execute(
        "CREATE TABLE runs (run_id TEXT PRIMARY KEY, seed INTEGER NOT NULL,"
        " status TEXT NOT NULL, record TEXT NOT NULL)"
    )
    db.execute("INSERT INTO runs VALUES ('run00000', 1, 'completed', '{}')")
    db.commit()
    db.close()
    from orchestrator.cli import main

    code = main(["campaign", str(TURBULENT), "--runs", "2", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().splitlines() == [
        f"kitecosim campaign: {out / 'runs.sqlite'}: made by an earlier kitecosim without a "
        "job record (1 runs); rerun with --force-new to discard them, or choose another --out"
    ]


def test_job_differences_flatten_and_count_the_rest() -> None:
    from orchestrator.cosim.campaign import job_differences

    old = {"seed": 1, "scenario": {"run": {"step": 0.01, "seed": 7}, "description": "a"}}
    new = {"seed": 2, "scenario": {"run": {"step": 0.02}, "description": "b"}, "files": {}}
    assert job_differences(old, new) == [
        "seed: 1 -> 2",
        "scenario.run.seed: 7 -> (none)",
        "scenario.run.step: 0.01 -> 0.02",
        "files: (none) -> {}",
        'scenario.description: "a" -> "b"',  # free text last
    ]


# ---------------------------------------------------------------- one-line errors (item 8)


@pytest.mark.parametrize(
    ("metrics", "problem"),
    [
        ("nomod:fn", "cannot import nomod"),
        (
            "orchestrator.cosim.campaign:missing",
            "orchestrator.cosim.campaign has no function 'missing'",
        ),
        ("orchestrator.cosim.campaign", "expected module:function"),
    ],
)
def test_bad_metrics_is_one_line_exit_2_before_any_cluster(
    fmu_paths: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    no_dask: None,
    metrics: str,
    problem: str,
) -> None:
    from orchestrator.cli import main

    out = tmp_path / "out"
    code = main(
        ["campaign", str(TURBULENT), "--runs", "2", "--metrics", metrics, "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"kitecosim campaign: --metrics {metrics!r}: ")
    assert problem in lines[0]
    assert not out.exists()


@pytest.mark.parametrize(
    ("assignment", "key", "problem"),
    [
        (
            "units.wind.parameters.intensity_factr=0.2",
            "units.wind.parameters.intensity_factr",
            "unit 'wind' has no variable 'intensity_factr'",
        ),
        ("units.wnd.parameters.x=1", "units.wnd", "no component 'wnd'"),
    ],
)
def test_a_set_typo_is_one_line_exit_2_found_before_dask(
    fmu_paths: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    no_dask: None,
    assignment: str,
    key: str,
    problem: str,
) -> None:
    from orchestrator.cli import main

    out = tmp_path / "out"
    code = main(["campaign", str(TURBULENT), "--runs", "2", "--set", assignment, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"kitecosim campaign: {TURBULENT}: {key}: ")
    assert problem in lines[0]
    assert not out.exists()


def test_metrics_that_raise_make_an_error_record_in_execute_run(fmu_paths: dict[str, Path]) -> None:
    # dive_metrics needs the controller's signals: on the open-loop plant it raises KeyError
    metrics = "orchestrator.dive.scenarios:dive_metrics"
    record = execute_run(str(TURBULENT), {"run.stop_time": 0.5}, 3, metrics)
    assert record["status"] == "error"
    assert str(record["reason"]).startswith(
        "metrics orchestrator.dive.scenarios:dive_metrics: KeyError: "
    )
    assert record["end_time_s"] == 0.5  # the run itself completed


def test_a_campaign_whose_metrics_raise_exits_1_naming_the_first_error(
    fmu_paths: dict[str, Path], tmp_path: Path, client_two: object, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "camp"
    code = cli_campaign(
        out,
        client_two,
        "--set",
        "run.stop_time=0.5",
        "--metrics",
        "orchestrator.dive.scenarios:dive_metrics",
        runs=3,
    )
    captured = capsys.readouterr()
    assert code == 1, captured.err
    assert captured.out.startswith("3 runs in ") and "3 error" in captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(
        "kitecosim campaign: 3 of 3 runs ended in error; first, run00000: "
        "metrics orchestrator.dive.scenarios:dive_metrics: KeyError: "
    )
    records = read_records(out)
    assert set(records["status"]) == {"error"}
    assert (
        records["reason"]
        .str.startswith("metrics orchestrator.dive.scenarios:dive_metrics: ")
        .all()
    )


def test_bad_input_on_a_worker_is_one_error_without_dask_logs(
    fmu_paths: dict[str, Path], tmp_path: Path, capfd: pytest.CaptureFixture
) -> None:
    """The ScenarioError of a run comes back as a value: Dask logs no "Compute Failed" (and
    its traceback) for it on the workers, which write to this process's stderr."""
    bad = RunSpec("r77", 7, {"run.stop_time": 1.0, "units.wind.parameters.intensity_factr": 0.1})
    with pytest.raises(CampaignError, match="run r77: .*has no variable 'intensity_factr'"):
        run_campaign(TURBULENT, [bad], tmp_path / "bad.sqlite", workers=1, progress=False)
    err = capfd.readouterr().err
    assert "distributed." not in err and "Traceback" not in err, err


def test_the_store_holds_what_its_runs_read_and_a_run_repeats_from_it(
    camp: Path, tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tomllib

    from orchestrator.cli import main
    from orchestrator.cosim.bundle import read_manifest
    from orchestrator.cosim.results import RunResult, read_results
    from orchestrator.kite.metrics import plant_metrics

    document = tomllib.loads((camp / "scenario.toml").read_text())
    assert document["system"] == "SystemStructure.ssd"
    assert document["run"]["stop_time"] == 2.0  # the overrides, applied: what every run ran
    assert document["units"]["wind"]["parameters"]["intensity_factor"] == 0.1
    store = RunStore(camp / "runs.sqlite")
    job = store.job()
    store.close()
    assert job is not None and job["files"] == read_manifest(camp)
    assert {"fmus/KitePlant.fmu", "fmus/WinchMotor.fmu", "fmus/DrydenWind.fmu"} <= set(job["files"])
    # one member of the campaign, run again from the store alone, elsewhere
    record = read_records(camp).iloc[3]
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "member"
    assert (
        main(
            [
                "run",
                str(camp / "scenario.toml"),
                "--seed",
                str(record["seed"]),
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    again = plant_metrics(RunResult(data=read_results(out)))
    for key, value in again.items():
        assert value == record[key], key  # bit for bit: same files, same seed


def test_an_empty_store_gives_a_table_with_the_record_columns(tmp_path: Path) -> None:
    # a driver killed before its first run leaves a store with a job and no runs: reading it
    # must give a table that can be filtered by its columns, not a frame without any
    store = RunStore(tmp_path / "runs.sqlite")
    try:
        frame = store.records()
    finally:
        store.close()
    assert list(frame.columns) == list(BASE_COLUMNS) and frame.empty
    assert frame.drop(columns=["wall_time_s"]).empty

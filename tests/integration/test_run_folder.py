"""Run folders: full-precision results, self-contained and movable, checked when reused;
Parquet; the labels of a dive; one-line errors of the run verbs; the shipped turbulent
scenario's first step."""

from __future__ import annotations

import json
import os
import shutil
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import orchestrator
from orchestrator.cli import main
from orchestrator.cosim.bundle import MANIFEST, read_manifest
from orchestrator.cosim.campaign import apply_overrides, draw_seeds
from orchestrator.cosim.master import Master
from orchestrator.cosim.results import read_results
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.paths import REPO_ROOT

TURBULENT = REPO_ROOT / "scenarios" / "open_loop_turbulence.toml"

# Ω of the row (α∘, σ_ref) = (−2°, 5°) as `kitecosim optimize --json` printed it; the dive
# flies whatever Ω it is given, so the optimiser need not run here
REFERENCE_5 = {
    "alpha_crit_deg": -2.0,
    "sigma_ref_deg": 5.0,
    "gamma_theta_degps": -3.2234418846222885,
    "mu_theta_per_s": 0.02213535785490885,
    "gamma_r_mps": -1.7492324635653658,
    "mu_r_mps_per_deg": -0.04224829899490151,
}


def _run(*args: str) -> int:
    return main(["run", *args, "--quiet"])


def _dive(tmp_path: Path, *options: str) -> tuple[int, Path]:
    """A dive of the σ_ref = 5° reference file, into tmp_path/dive."""
    reference = tmp_path / "ref5.json"
    reference.write_text(json.dumps(REFERENCE_5))
    out = tmp_path / "dive"
    return main(
        ["dive", "--reference", str(reference), *options, "--out", str(out), "--quiet"]
    ), out


def _all_paths(document: dict) -> list[str]:
    """Every string value of a scenario document that names a file."""
    found = []

    def walk(node: object, key: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, k)
        elif isinstance(node, list):
            for v in node:
                walk(v, key)
        elif isinstance(node, str) and (
            key in ("system", "fmu") or key.endswith("_file") or node.startswith("./")
        ):
            found.append(node)

    walk(document, "")
    return found


def test_csv_reads_back_to_the_same_doubles(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    assert _run(str(TURBULENT), "--out", str(tmp_path), "--stop-time", "3") == 0
    expected = orchestrator.run(
        parse_scenario(
            apply_overrides(tomllib.loads(TURBULENT.read_text()), {"run.stop_time": 3.0}, "t"),
            TURBULENT,
        ),
        progress=False,
    ).data
    back = read_results(tmp_path)
    # exact: the CSV holds each double as the shortest text that reads back to it
    pd.testing.assert_frame_equal(back, expected, check_exact=True, check_dtype=False)
    assert back.attrs["units"]["kite.tension"] == "N"
    assert back.attrs["units"]["kite.theta"] == "rad"
    # and the text is that shortest form (no 35.759999999999998)
    first = (tmp_path / "results.csv").read_text().splitlines()[1].split(",")
    assert first[0] == "0.0"
    assert all(len(v) <= 24 for v in first), first


def test_run_folder_travels_and_reproduces_bit_for_bit(
    fmu_paths: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = tmp_path / "first"
    assert _run(str(TURBULENT), "--out", str(first), "--stop-time", "2") == 0
    document = tomllib.loads((first / "scenario.toml").read_text())
    paths = _all_paths(document)
    assert "SystemStructure.ssd" in paths
    for text in paths:  # relative, inside the folder
        assert not Path(text).is_absolute(), text
        assert (first / text).resolve().is_relative_to(first.resolve()), text
    ssd = (first / "SystemStructure.ssd").read_text()
    assert 'source="fmus/KitePlant.fmu"' in ssd and "../" not in ssd
    manifest = read_manifest(first)
    summary = json.loads((first / "summary.json").read_text())
    assert summary["files"] == manifest
    assert set(manifest) == {
        "SystemStructure.ssd",
        "fmus/KitePlant.fmu",
        "fmus/WinchMotor.fmu",
        "fmus/DrydenWind.fmu",
    }
    # move it, then run it from another working directory
    moved = tmp_path / "elsewhere" / "copy"
    shutil.copytree(first, moved)
    shutil.rmtree(first)
    monkeypatch.chdir(tmp_path / "elsewhere")
    assert _run("copy/scenario.toml", "--out", str(tmp_path / "again")) == 0
    assert (tmp_path / "again" / "results.csv").read_bytes() == (moved / "results.csv").read_bytes()


def test_a_changed_file_in_a_run_folder_is_named(
    fmu_paths: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    first = tmp_path / "first"
    assert _run(str(TURBULENT), "--out", str(first), "--stop-time", "0.1") == 0
    capsys.readouterr()
    fmu = first / "fmus" / "WinchMotor.fmu"
    fmu.write_bytes(fmu.read_bytes() + b"\0")
    code = _run(str(first / "scenario.toml"), "--out", str(tmp_path / "second"))
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and str(fmu) in err[0] and "sha256" in err[0] and MANIFEST in err[0]
    assert not (tmp_path / "second").exists()


def test_parquet_keeps_every_double_and_the_units(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    assert _run(str(TURBULENT), "--out", str(tmp_path / "p"), "--stop-time", "1", "--parquet") == 0
    assert _run(str(TURBULENT), "--out", str(tmp_path / "c"), "--stop-time", "1") == 0
    parquet, csv = read_results(tmp_path / "p"), read_results(tmp_path / "c")
    pd.testing.assert_frame_equal(parquet, csv, check_exact=True, check_dtype=False)
    assert pd.read_parquet(tmp_path / "p" / "results.parquet").attrs["units"]["kite.z"] == "m"
    assert not (tmp_path / "p" / "results.csv").exists()


def test_parquet_without_an_engine_is_refused_before_the_run(
    fmu_paths: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow -> ImportError
    code = _run(str(TURBULENT), "--out", str(tmp_path / "p"), "--parquet")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--parquet" in err[0] and "pyarrow" in err[0]
    assert not (tmp_path / "p").exists()


def test_a_failing_parquet_writer_loses_nothing(
    fmu_paths: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def broken(self: pd.DataFrame, path: object, **kwargs: object) -> None:
        raise OSError("disk quota exceeded")

    monkeypatch.setattr(pd.DataFrame, "to_parquet", broken)
    code = _run(str(TURBULENT), "--out", str(tmp_path / "p"), "--stop-time", "0.5", "--parquet")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "disk quota exceeded" in err[0], err
    assert len(read_results(tmp_path / "p")) == 51  # the run, as CSV
    assert json.loads((tmp_path / "p" / "summary.json").read_text())["status"] == "completed"


def test_option_values_that_start_with_a_dash(tmp_path: Path) -> None:
    # the README's form: a value after a space (argparse alone takes "-2:6" for an option)
    assert main(["table1", "--optimizer-only", "--rows", "-2:6", "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / "table1.csv")
    assert table[["alpha_crit_deg", "sigma_ref_deg"]].values.tolist() == [[-2.0, 6.0]]


def test_out_naming_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    for out in (blocker, blocker / "below"):
        code = main(["run", str(TURBULENT), "--out", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and "--out" in err[0] and "not a folder" in err[0]


def test_an_fmu_error_is_told_once(
    fmu_paths: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    text = (
        TURBULENT.read_text()
        .replace("u_alpha = 0.0", "u_alpha = 3000.0")
        .replace('"../systems/kite_plant"', f'"{REPO_ROOT / "systems" / "kite_plant"}"')
    )
    scenario = tmp_path / "out_of_polar.toml"
    scenario.write_text(text)  # default step retries: the step is halved twice, then fails
    code = _run(str(scenario), "--out", str(tmp_path / "o"))
    captured = capsys.readouterr()
    assert code == 1
    assert captured.err.count("outside the polar range") == 1, captured.err
    assert "outside the polar range" not in captured.out
    assert "failed with status" not in captured.err  # fmpy's words repeat the status


def test_dive_from_a_reference_file_is_labelled_by_its_row(
    fmu_paths: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    code, out = _dive(tmp_path, "--mu-pct", "3", "--seed", "4")
    text = capsys.readouterr().out
    assert code == 0
    assert "(α∘, σ_ref) = (-2°, 5°), μ = 3 %, seed 4" in text.splitlines()[0]
    dive = json.loads((out / "summary.json").read_text())["dive"]
    assert (dive["alpha_crit_deg"], dive["sigma_ref_deg"], dive["mu_pct"], dive["seed"]) == (
        -2.0,
        5.0,
        3.0,
        4,
    )
    assert dive["omega"]["gamma_r_mps"] == REFERENCE_5["gamma_r_mps"]
    # a contradicting option is refused, naming both
    code, _ = _dive(tmp_path, "--sigma-ref-deg", "6")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "--sigma-ref-deg 6" in err[0] and "sigma_ref_deg = 5" in err[0]


def test_dive_folder_reruns_bit_for_bit(
    fmu_paths: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    code, out = _dive(tmp_path, "--mu-pct", "5", "--seed", "2", "--no-plot")
    assert code == 0
    files = json.loads((out / "summary.json").read_text())["files"]
    assert "files/naca4415.csv" in files  # the controller's polar travels with the run
    moved = tmp_path / "moved"
    shutil.copytree(out, moved)
    monkeypatch.chdir(os.path.dirname(tmp_path))
    assert _run(str(moved / "scenario.toml"), "--out", str(tmp_path / "rerun")) == 0
    assert (tmp_path / "rerun" / "results.csv").read_bytes() == (out / "results.csv").read_bytes()


def test_the_turbulent_example_starts_in_a_state_the_plant_holds(
    fmu_paths: dict[str, Path],
) -> None:
    # a stationary gust draw at t = 0 ended 3 of these 12 runs "slack" before any step
    data = tomllib.loads(TURBULENT.read_text())
    for seed in draw_seeds(0, 12):
        document = apply_overrides(data, {"run.seed": seed, "run.stop_time": 0.05}, "t")
        with Master(parse_scenario(document, TURBULENT)) as master:
            result = master.run(progress=False)
        assert result.status == "completed", (seed, result.reason)
        assert np.all(result.data["kite.tension"] > 0.0), seed


def test_a_file_named_twice_is_bundled_once(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    from orchestrator.cosim.bundle import bundle_scenario
    from orchestrator.kite.aero.polar import DEFAULT_POLAR

    data = tomllib.loads(TURBULENT.read_text())
    for block in ("first", "second"):  # two blocks reading one polar
        data["python_units"][block] = {
            "class": "constant",
            "options": {"polar_file": str(DEFAULT_POLAR)},
        }
    bundle = bundle_scenario(data, TURBULENT, tmp_path)
    assert {
        bundle.document["python_units"][b]["options"]["polar_file"] for b in ("first", "second")
    } == {"files/naca4415.csv"}
    assert sorted(bundle.files) == [
        "SystemStructure.ssd",
        "files/naca4415.csv",
        "fmus/DrydenWind.fmu",
        "fmus/KitePlant.fmu",
        "fmus/WinchMotor.fmu",
    ]

"""What a run takes from an FMU beyond its variables (issue 13): its DefaultExperiment, its
capability flags, fmpy's verdict on its modelDescription, and what the command line builds
and validates for a scenario of FMUs that are not ours.

The FMU is ``tests/support/typed_fmu.c`` (built at test time); variants differ only in
their modelDescription, rewritten in a copy of the archive.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import pytest
from support import typed_fmu
from support.fmpy_parity import run_scenario, write_scenario

import orchestrator.cli.run as cli_run
from orchestrator.cli import main
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import dump_scenario, load_scenario
from orchestrator.errors import ScenarioError

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return typed_fmu.build(tmp_path_factory.mktemp("typed_fmu"))


def variant(fmu: Path, dest: Path, old: str, new: str) -> Path:
    """A copy of ``fmu`` whose modelDescription has ``old`` replaced by ``new`` (once)."""
    with zipfile.ZipFile(fmu) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    text = members["modelDescription.xml"].decode()
    assert old in text, old  # the variant changes what it says it changes
    members["modelDescription.xml"] = text.replace(old, new, 1).encode()
    dest.parent.mkdir(parents=True, exist_ok=True)
    return typed_fmu.write_zip(dest, members)


def silent_scenario(folder: Path, fmus: dict[str, Path], run: dict | None = None) -> Path:
    """A scenario of ``fmus`` whose ``[run]`` is ``run`` (default: none at all)."""
    path = write_scenario(folder, fmus, 1.0)
    data = {"name": "silent", "system": "system", "record": {"signals": "all"}}
    if run:
        data["run"] = run
    path.write_text(dump_scenario(data))
    return path


def test_the_fmus_default_experiment_applies_when_the_scenario_is_silent(
    typed: Path, tmp_path: Path
) -> None:
    """No [run]: start 0, stop 1 s and step 0.125 s come from the FMU's DefaultExperiment
    (kitecosim's own defaults are 20 s and 0.01 s); the run has its 9 points."""
    path = silent_scenario(tmp_path, {"u": typed})
    scenario = load_scenario(path)
    assert (scenario.run.start_time, scenario.run.stop_time, scenario.run.step) == (
        0.0,
        1.0,
        0.125,
    )
    result = run_scenario(path)
    assert result.status == "completed", result.reason
    assert result.data["time"].tolist() == [k / 8 for k in range(9)]


def test_disagreeing_default_experiments_must_be_settled_by_the_scenario(
    typed: Path, tmp_path: Path
) -> None:
    """Two FMUs whose DefaultExperiment steps differ: an error naming run.step and both
    values; a scenario that sets the step runs (the stop times agree and apply)."""
    other = variant(
        typed, tmp_path / "other" / "TypedUnit.fmu", 'stepSize="0.125"', 'stepSize="0.25"'
    )
    path = silent_scenario(tmp_path / "a", {"u": typed, "v": other})
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert "run.step" in str(caught.value)
    assert "u: 0.125" in str(caught.value) and "v: 0.25" in str(caught.value)
    settled = silent_scenario(tmp_path / "b", {"u": typed, "v": other}, {"step": 0.5})
    assert (load_scenario(settled).run.stop_time, load_scenario(settled).run.step) == (1.0, 0.5)


def test_a_step_that_is_no_whole_number_of_nanoseconds_is_refused(
    typed: Path, tmp_path: Path
) -> None:
    """The clock counts integer nanoseconds: 1/3 s is refused naming run.step."""
    path = silent_scenario(tmp_path, {"u": typed}, {"step": 1 / 3})
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert "run.step" in str(caught.value) and "nanoseconds" in str(caught.value)


@pytest.fixture(scope="module")
def refused_by_fmpy(typed: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The typed FMU with its Enumeration output declared continuous, which fmpy's
    validation refuses (only Real variables may be continuous) and other tools run."""
    line = 'name="enum_out" valueReference="32" causality="output" variability="discrete"'
    return variant(
        typed,
        tmp_path_factory.mktemp("refused") / "TypedUnit.fmu",
        line,
        line.replace("discrete", "continuous"),
    )


def test_a_description_fmpy_refuses_runs_with_one_warning_or_is_refused_with_strict(
    refused_by_fmpy: Path, tmp_path: Path
) -> None:
    """By default one warning naming the file and fmpy's problem, and the run completes
    as the valid FMU's; ``run.strict = true`` refuses it before the run, naming the key."""
    path = silent_scenario(tmp_path / "lenient", {"u": refused_by_fmpy})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run_scenario(path)
    assert result.status == "completed", result.reason
    mine = [str(w.message) for w in caught if "validation refuses" in str(w.message)]
    assert len(mine) == 1, [str(w.message) for w in caught]
    # the system holds a copy of the FMU: the warning names that file
    assert "system/fmus/TypedUnit.fmu" in mine[0] and "enum_out" in mine[0]
    strict = silent_scenario(tmp_path / "strict", {"u": refused_by_fmpy}, {"strict": True})
    with pytest.raises(ScenarioError) as refused:
        Master(load_scenario(strict))
    assert "units.u.fmu" in str(refused.value)
    assert "fmpy's validation refuses it" in str(refused.value)


def test_kitecosim_run_strict_exits_2_in_one_line(refused_by_fmpy: Path, tmp_path: Path) -> None:
    """``kitecosim run --strict``: exit 2, one line naming the file, nothing run."""
    path = silent_scenario(tmp_path, {"u": refused_by_fmpy})
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "run", str(path), "--out", str(tmp_path / "o")]
        + ["--strict"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "fmpy's validation refuses it" in lines[0], proc.stderr
    assert not (tmp_path / "o" / "results.csv").exists()


def test_an_fmu_instantiable_once_per_process_is_refused_a_second_instance(
    typed: Path, tmp_path: Path
) -> None:
    """canBeInstantiatedOnlyOncePerProcess: two components of it are refused by name;
    one runs, and its instance is released when the master closes (a second run works)."""
    once = variant(
        typed,
        tmp_path / "once" / "TypedUnit.fmu",
        'canSerializeFMUstate="false"',
        'canSerializeFMUstate="false" canBeInstantiatedOnlyOncePerProcess="true"',
    )
    path = silent_scenario(tmp_path / "two", {"u": once, "v": once})
    with pytest.raises(ScenarioError) as caught:
        Master(load_scenario(path))
    assert "canBeInstantiatedOnlyOncePerProcess" in str(caught.value)
    assert "unit 'u'" in str(caught.value)
    single = silent_scenario(tmp_path / "one", {"u": once})
    for _ in range(2):
        assert run_scenario(single).status == "completed"


def test_a_run_of_foreign_fmus_builds_none_of_ours(
    typed: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``kitecosim run`` of a scenario whose FMUs are not ours never builds ours (no CMake
    needed): the build is replaced by a failure, and the run completes."""
    import orchestrator.dive.block_fmus as block_fmus

    def no_build(*args: object, **kwargs: object) -> None:
        raise AssertionError("kitecosim's FMUs were built for a run that uses none")

    monkeypatch.setattr(block_fmus, "ensure_fmus", no_build)
    path = silent_scenario(tmp_path, {"u": typed})
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert (tmp_path / "out" / "results.csv").exists()
    assert cli_run.used_fmus(load_scenario(path))[0].name == "TypedUnit.fmu"


def test_validate_scenario_validates_the_scenarios_fmus(
    typed: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``kitecosim validate --scenario S``: fmpy's validator on the scenario's FMU (not
    ours), then the scenario checked."""
    path = silent_scenario(tmp_path, {"u": typed})
    assert main(["validate", "--scenario", str(path)]) == 0
    out = capsys.readouterr().out
    assert "TypedUnit.fmu: ok" in out
    assert "KitePlant" not in out
    assert f"{path}: ok (1 units" in out

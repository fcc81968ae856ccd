"""``kitecosim describe`` (issue 13): every variable of an FMU, a system or a scenario.

What describe reads is compared with fmpy's own reading of the same modelDescription (and
the SSP reader's of the same system): the same variables in the same order, with the same
causality, variability, type, unit, start, min and max, parsed from the same text, so
equality is exact. The FMUs are ours: the plant's (built by the session fixture), a copy
of KitePlant.fmu whose XML fmpy's validation refuses, an FMI 3.0 FMU built here with
pythonfmu3, and an FMI 1.0 model description written here.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from support.cli_process import run_cli, run_cli_in_process

from orchestrator.cosim.assembly import derive_seed
from orchestrator.cosim.describe import describe_fmu, describe_scenario, describe_system
from orchestrator.cosim.fmi_description import read_description
from orchestrator.cosim.ssp import read_ssd
from orchestrator.errors import ScenarioError
from orchestrator.kite.fmus import UNITS
from orchestrator.paths import REPO_ROOT

_TYPES = {"Real": float, "Float64": float, "Float32": float, "String": str}


def declared(v: object, text: str | None) -> object:
    """A value fmpy keeps as text, read in its variable's type (the reference of the test)."""
    if text is None:
        return None
    kind = v.type  # type: ignore[attr-defined]
    if kind == "Boolean":
        return {"true": True, "false": False, "1": True, "0": False}[text]
    if kind in _TYPES:
        return _TYPES[kind](text)  # type: ignore[misc]
    return int(text)  # Integer, Enumeration, Int<b>, UInt<b>


def assert_parity(rows: list, fmu: Path, unit_name: str = "") -> None:
    """The rows describe gives are fmpy's modelVariables of ``fmu``, field by field."""
    md = read_model_description(str(fmu), validate=False)
    assert [r.name for r in rows] == [v.name for v in md.modelVariables]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    outputs = {u.variable.name: u for u in md.outputs}
    for row, v in zip(rows, md.modelVariables, strict=True):
        assert row.unit_name == unit_name
        assert (row.causality, row.variability, row.type) == (v.causality, v.variability, v.type)
        unit = v.unit or (v.declaredType.unit if v.declaredType else None) or ""
        assert row.unit == unit, v.name
        assert row.start == declared(v, v.start), v.name
        assert (row.min, row.max) == (declared(v, v.min), declared(v, v.max)), v.name
        assert row.description == (v.description or "")
        if v.causality == "output":
            # an output the ModelStructure does not list (FMI 1.0 has none) depends on all
            dependencies = outputs[v.name].dependencies if v.name in outputs else None
            expected = inputs if dependencies is None else [d.name for d in dependencies]
            assert row.depends_on == [d for d in expected if d in inputs], v.name
        else:
            assert row.depends_on is None


# -- an FMU -----------------------------------------------------------------------------------


@pytest.mark.parametrize("model", list(UNITS))
def test_an_fmu_is_described_as_fmpy_reads_it(fmu_paths: dict[str, Path], model: str) -> None:
    desc = describe_fmu(fmu_paths[model])
    (unit,) = desc.units
    assert_parity(unit.variables, fmu_paths[model])
    md = read_model_description(str(fmu_paths[model]))
    assert unit.info["fmi_version"] == "2.0" and unit.info["guid"] == md.guid
    assert unit.info["model_identifiers"] == {"co-simulation": model}
    assert unit.info["capabilities"]["canGetAndSetFMUstate"] is True
    experiment = md.defaultExperiment
    assert unit.info["default_experiment"] == {
        "start": float(experiment.startTime),
        "stop": float(experiment.stopTime),
        "step": float(experiment.stepSize),
        "tolerance": None,
    }
    assert unit.problems == [] and unit.notes == []


def test_the_table_and_the_json_of_an_fmu(fmu_paths: dict[str, Path]) -> None:
    path = fmu_paths["KitePlant"]
    table = run_cli_in_process("describe", str(path))
    assert table.returncode == 0 and table.stderr == ""
    lines = table.stdout.splitlines()
    header = next(
        i for i, line in enumerate(lines) if line.split()[:2] == ["variable", "causality"]
    )
    md = read_model_description(str(path))
    rows = [line.split() for line in lines[header + 1 :]]
    assert [row[0] for row in rows] == [v.name for v in md.modelVariables]
    assert [row[1] for row in rows] == [v.causality for v in md.modelVariables]
    capabilities = next(line for line in lines if line.split()[:1] == ["capabilities"])
    assert "canGetAndSetFMUstate" in capabilities.split(maxsplit=1)[1].split(", ")

    out = run_cli_in_process("describe", str(path), "--json")
    assert out.returncode == 0 and out.stderr == ""
    data = json.loads(out.stdout)
    assert json.dumps(data, indent=2) == out.stdout.rstrip("\n")  # text -> data -> same text
    expected = json.loads(json.dumps(describe_fmu(path).to_json()))
    assert data == expected
    by_name = {v["name"]: v for v in data["variables"]}
    assert set(by_name) == {v.name for v in md.modelVariables}
    for v in md.modelVariables:
        keys = ("causality", "variability", "type", "start", "min", "max")
        got = tuple(by_name[v.name][k] for k in keys)
        want = (
            v.causality,
            v.variability,
            v.type,
            *(declared(v, t) for t in (v.start, v.min, v.max)),
        )
        assert got == want, v.name
        assert by_name[v.name]["unit_name"] == ""


# -- validation: a warning by default, an error with --strict ----------------------------------


def slack_as_continuous_enumeration(xml: str) -> str:
    """KitePlant's modelDescription with its Boolean output tether_slack made an Enumeration
    (items taut = 0, slack = 1) of variability "continuous"."""
    slack = xml.index('name="tether_slack"')
    start, end = xml.rindex("<ScalarVariable", 0, slack), xml.index("</ScalarVariable>", slack)
    variable = xml[start:end].replace('variability="discrete"', 'variability="continuous"')
    variable = variable.replace("<Boolean/>", '<Enumeration declaredType="Slack"/>')
    types = (
        '<TypeDefinitions><SimpleType name="Slack"><Enumeration>'
        '<Item name="taut" value="0"/><Item name="slack" value="1"/>'
        "</Enumeration></SimpleType></TypeDefinitions>\n  <LogCategories>"
    )
    return (xml[:start] + variable + xml[end:]).replace("<LogCategories>", types, 1)


@pytest.fixture(scope="module")
def refused_fmu(fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of KitePlant.fmu whose XML fmpy's validation refuses (only Real/Float may be
    "continuous") and other tools run (:func:`slack_as_continuous_enumeration`)."""
    path = tmp_path_factory.mktemp("refused") / "Refused.fmu"
    with zipfile.ZipFile(fmu_paths["KitePlant"]) as source, zipfile.ZipFile(path, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "modelDescription.xml":
                data = slack_as_continuous_enumeration(data.decode()).encode()
            target.writestr(item, data)
    return path


def test_a_description_fmpy_refuses_is_read_with_its_problems(refused_fmu: Path) -> None:
    md, problems = read_description(refused_fmu, strict=False)
    assert len(problems) == 1 and '"tether_slack"' in problems[0] and "continuous" in problems[0]
    assert md.modelVariables[31].name == "tether_slack"
    with pytest.raises(ScenarioError, match="tether_slack"):
        read_description(refused_fmu, strict=True)
    unit = describe_fmu(refused_fmu).units[0]
    assert_parity(unit.variables, refused_fmu)
    slack = unit.variables[31]
    assert (slack.type, slack.variability) == ("Enumeration", "continuous")
    assert slack.items == [["taut", 0], ["slack", 1]]


def test_describe_warns_once_by_default_and_refuses_with_strict(refused_fmu: Path) -> None:
    lenient = run_cli("describe", str(refused_fmu), timeout=60)
    assert lenient.returncode == 0
    (warning,) = lenient.stderr.splitlines()
    assert warning.startswith("kitecosim describe: warning: ") and str(refused_fmu) in warning
    assert '"tether_slack"' in warning
    row = next(line for line in lenient.stdout.splitlines() if line.split()[:1] == ["tether_slack"])
    assert row.split()[1:5] == ["output", "continuous", "calculated", "Enumeration"]
    assert "[taut=0, slack=1]" in row

    strict = run_cli("describe", str(refused_fmu), "--strict", timeout=60)
    assert strict.returncode == 2 and strict.stdout == ""
    (error,) = strict.stderr.splitlines()
    assert error.startswith(f"kitecosim describe: {refused_fmu}: ") and "tether_slack" in error


# -- FMI 3.0 and FMI 1.0 ----------------------------------------------------------------------

SLAVE = '''
"""A counter of our own, for kitecosim's describe test (FMI 3.0, pythonfmu3)."""
import enum

import numpy as np
from pythonfmu3 import (Boolean, Dimension, Enumeration, EnumerationType, Float64,
                        Fmi3Causality, Fmi3Slave, Fmi3Variability, Int32, String, Unit)


class Phase(enum.Enum):
    idle = 1
    busy = 2


class Counter3(Fmi3Slave):
    description = "level rises by gain per second"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.register_units([Unit("m", m=1)])
        self.time, self.gain, self.label = 0.0, 2, "c"
        self.level, self.high, self.phase, self.trace = 0.0, False, 1, np.zeros(3)
        causality, variability = Fmi3Causality, Fmi3Variability
        self.register_variable(Float64("time", causality=causality.independent,
                                       variability=variability.continuous))
        self.register_variable(Int32("gain", causality=causality.parameter,
                                     variability=variability.fixed, description="per second"))
        self.register_variable(String("label", causality=causality.parameter,
                                      variability=variability.fixed))
        self.register_variable(Float64("level", causality=causality.output, unit="m"))
        self.register_variable(Boolean("high", causality=causality.output,
                                       variability=variability.discrete))
        self.register_variable(Enumeration("phase", causality=causality.output,
                                           variability=variability.discrete),
                               var_type=EnumerationType("Phase", values=Phase))
        self.register_variable(Float64("trace", causality=causality.output,
                                       dimensions=[Dimension(start="3")]))

    def do_step(self, current_time, step_size):
        self.level += self.gain * step_size
        self.high = self.level > 1.0
        return True
'''


@pytest.fixture(scope="module")
def fmi3_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The slave above, built with ``python -m pythonfmu3 build`` (about 0.3 s)."""
    folder = tmp_path_factory.mktemp("fmi3")
    script = folder / "counter3.py"
    script.write_text(textwrap.dedent(SLAVE))
    subprocess.run(
        [sys.executable, "-m", "pythonfmu3", "build", "-f", str(script), "-d", str(folder)],
        check=True,
        capture_output=True,
        cwd=folder,
        timeout=120,
    )
    return folder / "Counter3.fmu"


def test_an_fmi3_fmu_is_described_with_fmi3_types(fmi3_fmu: Path) -> None:
    md, problems = read_description(fmi3_fmu, strict=True)
    assert problems == []  # our slave is valid FMI 3.0, as fmpy reads it
    unit = describe_fmu(fmi3_fmu).units[0]
    assert_parity(unit.variables, fmi3_fmu)
    types = {row.name: row.type for row in unit.variables}
    assert types == {
        "time": "Float64",
        "gain": "Int32",
        "label": "String",
        "level": "Float64",
        "high": "Boolean",
        "phase": "Enumeration",
        "trace": "Float64",
    }
    rows = {row.name: row for row in unit.variables}
    assert (rows["gain"].start, rows["label"].start) == (2, "c")
    assert rows["phase"].items == [["idle", 1], ["busy", 2]]
    assert rows["trace"].dimensions == [3] and rows["level"].unit == "m"
    assert unit.info["fmi_version"] == "3.0"
    assert unit.info["instantiation_token"] == md.instantiationToken
    assert "guid" not in unit.info and unit.notes == []
    assert unit.info["capabilities"]["canGetAndSetFMUState"] is False

    out = run_cli_in_process("describe", str(fmi3_fmu))
    assert out.returncode == 0 and out.stderr == ""
    cells = {line.split()[0]: line.split() for line in out.stdout.splitlines() if line.strip()}
    assert cells["gain"][1:6] == ["parameter", "fixed", "exact", "Int32", "2"]
    assert cells["trace"][4] == "Float64[3]"
    assert "[idle=1, busy=2]" in out.stdout


FMI1 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="Decay1" modelIdentifier="Decay1"
  guid="{6f1c2a0e-0d1b-4c59-9a43-5b7e1d3c2f10}" numberOfContinuousStates="1"
  numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" variability="parameter" causality="internal">
      <Real start="2" unit="1/s"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output">
      <Real start="1"/>
    </ScalarVariable>
  </ModelVariables>
  <Implementation><CoSimulation_StandAlone><Capabilities/></CoSimulation_StandAlone></Implementation>
</fmiModelDescription>
"""


def test_an_fmi1_fmu_is_described_and_flagged(tmp_path: Path) -> None:
    path = tmp_path / "Decay1.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("modelDescription.xml", FMI1)
    unit = describe_fmu(path).units[0]
    assert unit.problems == []  # valid against fmpy's FMI 1.0 schema
    assert_parity(unit.variables, path)
    (note,) = unit.notes  # the master's refusal, in its words
    assert "FMI 1.0" in note and "kitecosim runs FMI 2.0 and 3.0" in note
    out = run_cli_in_process("describe", str(path))
    assert out.returncode == 0 and note in out.stdout


# -- systems and scenarios --------------------------------------------------------------------


@pytest.mark.parametrize("system", ["kite_plant", "kite_plant_3d", "dive"])
def test_a_system_lists_each_component_and_the_connections(
    fmu_paths: dict[str, Path], system: str
) -> None:
    folder = REPO_ROOT / "systems" / system
    ssd = read_ssd(folder)
    desc = describe_system(folder)
    assert [u.name for u in desc.units] == list(ssd.components)
    for unit in desc.units:
        assert_parity(unit.variables, ssd.components[unit.name], unit.name)
        assert unit.source == str(ssd.components[unit.name])
    assert [(c["from"], c["to"]) for c in desc.connections] == [
        (f"{c.source_unit}.{c.source_var}", f"{c.target_unit}.{c.target_var}")
        for c in ssd.connections
    ]
    assert not any(row.set_by for row in desc.variables())  # the systems bind no values

    out = run_cli_in_process("describe", str(folder))
    assert out.returncode == 0 and out.stderr == ""
    first_cells = {line.split()[0] for line in out.stdout.splitlines() if line.strip()}
    assert {row.signal for row in desc.variables()} <= first_cells
    for c in desc.connections:
        assert f"  {c['from']} -> {c['to']}  (system)" in out.stdout


def test_a_scenario_shows_the_values_it_sets(fmu_paths: dict[str, Path]) -> None:
    path = REPO_ROOT / "scenarios" / "open_loop_reel_in.toml"
    desc = describe_scenario(path)
    rows = {row.signal: row for row in desc.variables()}
    assert (rows["wind.intensity_factor"].value, rows["wind.intensity_factor"].set_by) == (
        0.0,
        "scenario",
    )
    assert rows["wind.intensity_factor"].start == 0.1  # the FMU's own, as declared
    assert rows["wind.seed"].set_by == "run.seed"
    assert rows["wind.seed"].value == derive_seed(1, "wind")  # the scenario's run.seed = 1
    assert not rows["kite.mass"].set_by and rows["kite.mass"].value == rows["kite.mass"].start
    inputs = [row for row in desc.variables() if row.unit_name == "inputs"]
    assert [(r.name, r.causality, r.depends_on) for r in inputs] == [
        ("u_alpha", "output", []),
        ("u_e", "output", []),
    ]
    origins = [(c["from"], c["to"], c["origin"]) for c in desc.connections]
    assert origins[-2:] == [
        ("inputs.u_alpha", "kite.u_alpha", "scenario"),
        ("inputs.u_e", "winch.u_e", "scenario"),
    ]
    assert desc.info["run"]["stop_time"] == {"value": 20.0, "origin": "scenario"}
    assert [s["status"] for s in desc.info["stop"]] == ["slack", "ground", "completed"]

    out = run_cli_in_process("describe", str(path))
    assert out.returncode == 0 and out.stderr == ""
    row = next(line for line in out.stdout.splitlines() if "wind.intensity_factor" in line)
    assert "scenario (FMU start 0.1)" in row and row.split()[6] == "0.0"
    assert "  wind.intensity_factor = 0.0  (scenario)" in out.stdout


def test_system_bindings_a_swapped_fmu_and_degrees(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    ssd = (REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd").read_text()
    fmus = (REPO_ROOT / "fmus").as_posix()
    binding = (
        "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
        '<ssv:ParameterSet version="1.0" name="kite">'
        '<ssv:Parameters><ssv:Parameter name="mass"><ssv:Real value="9.5"/></ssv:Parameter>'
        "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
        "</ssd:ParameterBindings></ssd:Component>"
    )
    kite = ssd.index('<ssd:Component name="kite"')
    end = ssd.index("</ssd:Component>", kite)
    ssd = ssd[:end] + binding + ssd[end + len("</ssd:Component>") :]
    ssd = ssd.replace("../../fmus", fmus).replace(
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"',
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"\n'
        '    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"',
    )
    (tmp_path / "SystemStructure.ssd").write_text(ssd)
    rows = {row.signal: row for row in describe_system(tmp_path).variables()}
    assert (rows["kite.mass"].value, rows["kite.mass"].set_by) == (9.5, "system")
    assert not rows["wind.seed"].set_by  # a bare system derives no seed of its own

    winch = tmp_path / "OtherWinch.fmu"
    shutil.copy(fmu_paths["WinchMotor"], winch)
    (tmp_path / "s.toml").write_text(
        'system = "SystemStructure.ssd"\n[units.kite.parameters]\ntheta_start_deg = 60.0\n'
        '[units.winch]\nfmu = "OtherWinch.fmu"\n'
    )
    desc = describe_scenario(tmp_path / "s.toml")
    rows = {row.signal: row for row in desc.variables()}
    theta = rows["kite.theta_start"]
    assert (theta.value, theta.set_by, theta.set_as) == (
        math.radians(60.0),
        "scenario",
        "theta_start_deg = 60.0",
    )
    assert (rows["kite.mass"].value, rows["kite.mass"].set_by) == (9.5, "system")
    (winch_unit,) = [u for u in desc.units if u.name == "winch"]
    assert winch_unit.source == str(winch) and "units.winch.fmu" in winch_unit.notes[0]


# -- bad paths --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, content, says",
    [
        ("missing.fmu", None, "no such file or folder"),
        ("notes.txt", "x", "not a kind of file describe takes"),
        ("system.ssp", "x", "not an SSP archive (not a zip file)"),
        ("broken.fmu", "not a zip", "not an FMU (not a zip archive)"),
        ("empty_folder", "", "a folder without SystemStructure.ssd"),
    ],
)
def test_a_bad_path_is_one_line_and_status_2(
    tmp_path: Path, name: str, content: str | None, says: str
) -> None:
    path = tmp_path / name
    if content == "":
        path.mkdir()
    elif content is not None:
        path.write_text(content)
    out = run_cli_in_process("describe", str(path))
    assert out.returncode == 2 and out.stdout == ""
    (line,) = out.stderr.splitlines()
    assert line.startswith(f"kitecosim describe: {path}") and says in line


def test_a_dive_scenario_is_described_as_it_runs(fmu_paths: dict[str, Path]) -> None:
    # the start state `kitecosim dive` derives is marked "derived", the file's own values
    # "scenario": theta_start from the reference's theta_start_deg = 70 of scenarios/dive.toml
    out = run_cli_in_process("describe", "scenarios/dive.toml", "--json")
    assert out.returncode == 0 and out.stderr == ""
    data = json.loads(out.stdout)
    rows = {(v["unit_name"], v["name"]): v for v in data["variables"]}
    theta = rows[("kite", "theta_start")]
    assert (theta["value"], theta["set_by"]) == (math.radians(70.0), "derived")
    assert (rows[("kite", "mass")]["value"], rows[("kite", "mass")]["set_by"]) == (7.0, "scenario")
    assert rows[("winch", "speed_start")]["set_by"] == "derived"
    units = {u["name"]: u for u in data["units"]}
    assert units["controller"]["kind"] == "python"
    assert "mass" in units["controller"]["info"]["derived_options"]
    assert "polar_file" not in units["controller"]["info"]["derived_options"]  # the file's
    assert rows[("controller", "u_alpha")]["causality"] == "output"


def test_an_ssp_archive_is_described_as_its_folder(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """A system zipped as an .ssp (the .ssd and its FMUs): every variable row and every
    connection as for the folder it was zipped from (only the FMU paths differ)."""
    from orchestrator.cosim.ssp import Connection
    from orchestrator.cosim.ssp_writer import Component, SystemSpec, write_system

    spec = SystemSpec(
        "pair",
        [
            Component("kite", fmu_paths["KitePlant"], []),
            Component("winch", fmu_paths["WinchMotor"], []),
        ],
        [Connection("kite", "tension", "winch", "tension")],
    )
    ssd = write_system(spec, tmp_path / "folder")
    archive = tmp_path / "pair.ssp"
    with zipfile.ZipFile(archive, "w") as zipped:
        for file in ssd.parent.rglob("*"):
            if file.is_file():
                zipped.write(file, file.relative_to(ssd.parent).as_posix())
    folder, zipped_desc = describe_system(ssd.parent), describe_system(archive)
    rows = [r for u in folder.units for r in u.variables]
    assert [r for u in zipped_desc.units for r in u.variables] == rows and len(rows) > 20
    assert zipped_desc.to_json()["connections"] == folder.to_json()["connections"]
    out = run_cli_in_process("describe", str(archive))
    assert out.returncode == 0 and "kite.tension" in out.stdout, out.stderr

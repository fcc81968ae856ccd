"""SSP systems of other tools run right or are refused, never silently wrong (issue 14, the
reader's first part): ``.ssp`` archives run as their unpacked folder does; every element a
run could not honour is refused in one line naming the element and the file; annotations
are skipped with one warning naming their types; layout is read past.

The systems are ours: written by :mod:`orchestrator.cosim.ssp_writer` around the typed test
FMU (``tests/support/typed_fmu.c``), then edited element by element.
"""

from __future__ import annotations

import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support import typed_fmu
from support.fmpy_parity import run_scenario

from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import dump_scenario, load_scenario
from orchestrator.cosim.ssp import Connection, read_ssd
from orchestrator.cosim.ssp_writer import Component, Connector, SystemSpec, write_system
from orchestrator.errors import ScenarioError

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return typed_fmu.build(tmp_path_factory.mktemp("typed_fmu"))


def two_units(folder: Path, fmu: Path, real_unit: str = "") -> Path:
    """a.real_out -> b.real_in, each connector typed (and, if given, of ``real_unit``)."""
    unit = f' unit="{real_unit}"' if real_unit else ""
    spec = SystemSpec(
        "pair",
        [
            Component("a", fmu, [Connector("real_out", "output")], {"gain": 2.0}),
            Component("b", fmu, [Connector("real_in", "input")]),
        ],
        [Connection("a", "real_out", "b", "real_in")],
        start_time=0.0,
        stop_time=1.0,
    )
    path = write_system(spec, folder)
    if unit:
        path.write_text(path.read_text().replace("<ssc:Real/>", f"<ssc:Real{unit}/>"))
    return path


def scenario_on(folder: Path, system: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "scenario.toml"
    data = {"name": "ssp", "system": str(system), "run": {"step": 0.125}}
    data["record"] = {"signals": ["a.real_out", "b.real_out"]}
    path.write_text(dump_scenario(data))
    return path


def test_an_ssp_archive_runs_as_its_folder(typed: Path, tmp_path: Path) -> None:
    """The system zipped as an .ssp (the .ssd, the FMUs, relative sources): the same
    components, connections and bound values, and the same run to the last bit."""
    ssd = two_units(tmp_path / "folder", typed)
    archive = tmp_path / "pair.ssp"
    with zipfile.ZipFile(archive, "w") as zipped:
        for file in ssd.parent.rglob("*"):
            if file.is_file():
                zipped.write(file, file.relative_to(ssd.parent).as_posix())
    from_folder, from_archive = read_ssd(ssd.parent), read_ssd(archive)
    assert from_archive.connections == from_folder.connections
    assert from_archive.parameters == from_folder.parameters == {"a": {"gain": 2.0}}
    assert all(p.is_file() for p in from_archive.components.values())
    runs = [run_scenario(scenario_on(tmp_path / n, s)) for n, s in (("f", ssd), ("z", archive))]
    assert runs[0].status == runs[1].status == "completed"
    for column in ("a.real_out", "b.real_out"):
        np.testing.assert_array_equal(runs[0].data[column], runs[1].data[column])


@pytest.mark.parametrize(
    ("old", "new", "element", "problem"),
    [
        (
            'type="application/x-fmu-sharedlibrary"',
            'type="application/x-modelica"',
            "Component a",
            "only FMU, SSD and SSP components",
        ),
        (
            'type="application/x-fmu-sharedlibrary"',
            'type="application/x-fmu-sharedlibrary" implementation="ModelExchange"',
            "Component a",
            "ModelExchange",
        ),
        (
            'source="fmus/TypedUnit.fmu"',
            'source="proxyfmu://localhost?file=x.fmu"',
            "a",
            "proxyfmu",
        ),
        (
            "<ssd:Elements>",
            "<ssd:SignalDictionaries/><ssd:Elements>",
            "SignalDictionaries",
            "signal",
        ),
        ("<ssd:Connections>", "<ssd:Shortcuts/><ssd:Connections>", "Shortcuts", "not an element"),
        (
            'startElement="a" ',
            "",
            "Connection (system).real_out -> b.real_in",
            "the system has no connector 'real_out'",
        ),
        (
            'endConnector="real_in"/>',
            'endConnector="real_in"><ssc:LinearTransformation factor="x"/></ssd:Connection>',
            "LinearTransformation factor",
            "not a finite number",
        ),
        (
            'endConnector="real_in"/>',
            'endConnector="real_in"><ssc:IntegerMappingTransformation/></ssd:Connection>',
            "IntegerMappingTransformation",
            "needs at least one MapEntry",
        ),
        (
            "</ssd:Elements>",
            '<ssd:Component name="s" source="sub.ssd" type="application/x-ssp-definition"/>'
            "</ssd:Elements>",
            "Component s",
            "no such system file",
        ),
        (
            "<ssd:ParameterBindings>",
            '<ssd:ParameterBindings><ssd:ParameterBinding source="https://example.org/p.ssv"/>',
            "ParameterBinding[0]",
            "https:// source is not a file",
        ),
        (
            "<ssd:ParameterBindings>",
            '<ssd:ParameterBindings><ssd:ParameterBinding source="p.ssv" sourceBase="fmu"/>',
            "ParameterBinding[0]",
            "sourceBase 'fmu'",
        ),
    ],
    ids=[
        "not-an-fmu",
        "model-exchange",
        "proxyfmu",
        "signal-dictionary",
        "unknown",
        "no-such-system-connector",
        "bad-linear-factor",
        "empty-mapping",
        "missing-referenced-ssd",
        "http-parameter-source",
        "bad-source-base",
    ],
)
def test_what_a_run_cannot_honour_is_refused_naming_element_and_file(
    typed: Path, tmp_path: Path, old: str, new: str, element: str, problem: str
) -> None:
    path = two_units(tmp_path, typed)
    text = path.read_text()
    assert old in text, old  # the edit changes what it says it changes
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ScenarioError) as caught:
        read_ssd(path)
    message = str(caught.value)
    assert str(path) in message and element in message and problem in message, message
    assert "\n" not in message


def test_connector_units_that_cannot_convert_are_refused_unless_suppressed(
    typed: Path, tmp_path: Path
) -> None:
    """a.real_out [m] -> b.real_in [km]: with no ssd:Units defining them, refused naming
    the unit; defined, of different dimensions (m -> s), refused naming both; with
    suppressUnitConversion="true" the values pass as they are."""
    path = two_units(tmp_path, typed, real_unit="m")
    text = path.read_text().replace('<ssc:Real unit="m"/>', '<ssc:Real unit="km"/>', 2)
    path.write_text(text.replace('<ssc:Real unit="km"/>', '<ssc:Real unit="m"/>', 1))
    with pytest.raises(ScenarioError, match=r"unit 'm' is not defined.*from m to km"):
        read_ssd(path)
    units = (
        '<ssd:Units><ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit>'
        '<ssc:Unit name="km"><ssc:BaseUnit s="1" factor="1000"/></ssc:Unit></ssd:Units>'
    )
    path.write_text(
        path.read_text().replace("<ssd:DefaultExperiment", units + "<ssd:DefaultExperiment")
    )
    with pytest.raises(ScenarioError, match=r"m \(m \(factor.*and km \(s .*not of the same"):
        read_ssd(path)
    path.write_text(
        path.read_text().replace(
            "<ssd:Connection ", '<ssd:Connection suppressUnitConversion="true" '
        )
    )
    assert read_ssd(path).connections == [Connection("a", "real_out", "b", "real_in")]


def test_what_the_system_asks_of_a_connection_that_its_ends_cannot_take_is_refused(
    typed: Path, tmp_path: Path
) -> None:
    """A transformation is checked against the two FMU variables when the units are built:
    a BooleanMapping between Reals, an Enumeration item that does not exist; and a
    connector unit that contradicts the FMU variable's."""
    path = two_units(tmp_path, typed)
    text = path.read_text()
    real = 'startConnector="real_out" endElement="b" endConnector="real_in"/>'
    enum = 'startConnector="enum_out" endElement="b" endConnector="enum_in">'
    cases = [
        (
            real.replace("/>", ">"),
            '<ssc:BooleanMappingTransformation><ssc:MapEntry source="true" target="false"/>'
            "</ssc:BooleanMappingTransformation>",
            "real_out -> b.real_in: BooleanMappingTransformation does not apply to Real -> Real",
        ),
        (
            enum,
            '<ssc:EnumerationMappingTransformation><ssc:MapEntry source="off" target="on"/>'
            "</ssc:EnumerationMappingTransformation>",
            "enum_out -> b.enum_in: 'on' is no item of enum_in's Enumeration",
        ),
    ]
    for connection, transformation, problem in cases:
        path.write_text(text.replace(real, f"{connection}{transformation}</ssd:Connection>"))
        scenario = scenario_on(tmp_path / "run", path)
        with pytest.raises(ScenarioError) as caught:
            Master(load_scenario(scenario))
        assert problem in str(caught.value), str(caught.value)


def test_annotations_are_skipped_with_one_warning_and_layout_is_read_past(
    typed: Path, tmp_path: Path
) -> None:
    path = two_units(tmp_path, typed)
    text = path.read_text().replace(
        "<ssd:Elements>",
        '<ssd:Annotations><ssc:Annotation type="com.example.solver"><x/></ssc:Annotation>'
        '<ssc:Annotation type="org.example.step"/></ssd:Annotations>'
        '<ssd:SystemGeometry x1="0" y1="0" x2="1" y2="1"/><ssd:Elements>',
    )
    path.write_text(text)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        desc = read_ssd(path)
    mine = [str(w.message) for w in caught if "annotations not understood" in str(w.message)]
    assert mine == [
        f"{path}: annotations not understood, skipped: com.example.solver, org.example.step"
    ]
    assert list(desc.components) == ["a", "b"]


def test_a_connection_between_fmu_variables_of_different_units_is_refused(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """kite.theta [rad] -> winch.u_e [V] (the FMUs' own units, no connector units in the
    .ssd): refused at load, naming the connection and both units."""
    spec = SystemSpec(
        "mixed",
        [
            Component("kite", fmu_paths["KitePlant"], []),
            Component("winch", fmu_paths["WinchMotor"], []),
        ],
        [Connection("kite", "theta", "winch", "u_e")],
    )
    system = write_system(spec, tmp_path / "mixed")
    path = tmp_path / "mixed.toml"
    path.write_text(dump_scenario({"system": str(system), "run": {"stop_time": 0.1}}))
    with pytest.raises(ScenarioError) as caught:
        Master(load_scenario(path))
    assert "kite.theta -> winch.u_e" in str(caught.value)
    assert "units differ (rad -> V)" in str(caught.value)

"""Every SSP file we write or commit is valid SSP 1.0, and what the writer declares is the
FMUs' own (issue 14: other tools read our systems).

1. The XSDs are fmpy's (:func:`orchestrator.cosim.ssp_schema.schema_folder`).
2. Valid: ``systems/kite_plant`` (hand-written), ``systems/dive`` (generated), the writer's
   output for a scenario on our plant FMUs and for the dive with its values bound, and
   every ``.ssd``, ``.ssv`` and ``.ssm`` under ``tests/`` -- except test material that says
   it is deliberately invalid: a file whose name starts with ``bad_`` or ``invalid``, or
   that lies in a folder whose name does (:func:`deliberately_invalid`).
3. The validator fails where it should, naming the line: a schema error, an error inside
   an inline parameter set (which the ``.ssd``'s XSD leaves unchecked), a unit named and
   not defined, XML that is not well-formed.
4. Units: each real connector carries its FMU variable's unit, and ``ssd:Units`` defines
   each unit used, and no other, exactly as the FMU's ``UnitDefinitions`` do (exponents,
   factor, offset); a unit an FMU uses without defining it is defined from SI when its
   name says it exactly and left out otherwise; two FMUs defining one unit differently
   are refused naming both.
5. Values: our reader reads the written files back with components, connections and
   bound values bit for bit; an Enumeration value is bound by its item's name and reaches
   the FMU as the same item.
"""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from lxml import etree
from support import typed_fmu

from orchestrator.constants import DEG
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.cosim.ssp import SSC_NS, SSD_NS, Connection, read_ssd
from orchestrator.cosim.ssp_schema import schema_folder, validate_file, validate_ssd
from orchestrator.cosim.ssp_writer import (
    Component,
    Connector,
    EnumerationItem,
    SystemSpec,
    UnitDefinition,
    fmu_system,
    ssd_text,
    write_system,
)
from orchestrator.cosim.units import Variable
from orchestrator.dive.control import Reference
from orchestrator.dive.export import dive_system
from orchestrator.dive.scenarios import dive_scenario_dict
from orchestrator.errors import ScenarioError
from orchestrator.paths import REPO_ROOT

TESTS = REPO_ROOT / "tests"
KITE_PLANT = REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"
KITE_PLANT_3D = REPO_ROOT / "systems" / "kite_plant_3d" / "SystemStructure.ssd"
DIVE = REPO_ROOT / "systems" / "dive" / "SystemStructure.ssd"
NS = {"ssd": SSD_NS, "ssc": SSC_NS}
BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
#: units our FMUs declare without a BaseUnit, and the SI they are: "1" is dimensionless
SI_WITHOUT_BASE_UNIT = {"1": dict.fromkeys(BASE, 0)}
HAVE_CC = shutil.which("cc") is not None or shutil.which("gcc") is not None


def deliberately_invalid(path: Path) -> bool:
    """Test material that says it is invalid on purpose: its name, or a folder's it lies in
    (below ``tests/``), starts with ``bad_`` or ``invalid``."""
    parts = path.relative_to(TESTS).parts
    return any(part.startswith(("bad_", "invalid")) for part in parts)


def ssp_test_material() -> list[Path]:
    """Every ``.ssd``, ``.ssv`` and ``.ssm`` under ``tests/`` meant to be valid."""
    found = (p for suffix in ("ssd", "ssv", "ssm") for p in TESTS.rglob(f"*.{suffix}"))
    return sorted(p for p in found if not deliberately_invalid(p))


def no_blocks(block: object) -> Path:
    raise AssertionError(f"the scenario has no Python blocks, yet {block} was asked for")


def test_the_schemas_are_fmpys() -> None:
    import fmpy

    folder = schema_folder()
    assert folder.is_relative_to(Path(fmpy.__file__).resolve().parent)
    for name in (
        "SystemStructureDescription.xsd",
        "SystemStructureCommon.xsd",
        "SystemStructureParameterValues.xsd",
        "SystemStructureParameterMapping.xsd",
        "SystemStructureSignalDictionary.xsd",
    ):
        assert (folder / name).is_file(), name


def test_the_rule_for_deliberately_invalid_material() -> None:
    assert deliberately_invalid(TESTS / "data" / "ssp" / "invalid" / "x.ssd")
    assert deliberately_invalid(TESTS / "data" / "ssp" / "bad_connection.ssd")
    assert not deliberately_invalid(TESTS / "data" / "ssp" / "nested" / "SystemStructure.ssd")


@pytest.mark.parametrize(
    "path",
    [KITE_PLANT, KITE_PLANT_3D, DIVE, *ssp_test_material()],
    ids=lambda p: str(p.relative_to(REPO_ROOT)),
)
def test_committed_ssp_files_are_valid(path: Path) -> None:
    assert validate_file(path) == []


# -- the writer's output on our plant FMUs -------------------------------------------------

PLANT_DOC = {
    "name": "plant",
    "system": str(KITE_PLANT),
    "run": {"stop_time": 2.0, "step": 0.01, "seed": 3},
    "units": {
        "kite": {"parameters": {"mass": 7.5, "k_alpha": 0.005235987755982988}},
        "winch": {"parameters": {"length_start": 400.0}},
        "wind": {"parameters": {"intensity_factor": 0.11, "initial_state": 1}},
    },
}


@pytest.fixture(scope="module")
def plant(fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The plant scenario as a system (``spec``) and written (``path``), once."""
    spec = fmu_system(parse_scenario(PLANT_DOC), no_blocks)
    path = write_system(spec, tmp_path_factory.mktemp("plant_system"))
    return {"spec": spec, "path": path}


@pytest.fixture(scope="module")
def bound_dive(fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The dive with its values bound, as ``kitecosim dive --export`` writes it (not run)."""
    reference = Reference(gamma_theta=-3.3 * DEG, mu_theta=0.026, gamma_r=-0.74, mu_r=-2.6)
    spec = dive_system(dive_scenario_dict(reference, -2.0 * DEG), values="Bound.")
    assert any(c.parameters for c in spec.components)
    return write_system(spec, tmp_path_factory.mktemp("bound_dive"))


def test_the_written_plant_and_dive_are_valid(plant: dict, bound_dive: Path) -> None:
    assert validate_ssd(plant["path"]) == []
    assert validate_ssd(bound_dive) == []


def fmu_variables(fmu: Path) -> tuple[dict[str, object], dict[str, object]]:
    """(variable name -> fmpy variable, unit name -> fmpy Unit) of an FMU."""
    md = read_model_description(str(fmu))
    return {v.name: v for v in md.modelVariables}, {u.name: u for u in md.unitDefinitions}


def check_units_are_the_fmus(path: Path) -> int:
    """Every real connector of the ``.ssd`` carries its FMU variable's unit, and each unit
    is defined, exactly as the FMUs define it; returns how many connectors carry one."""
    root = ET.parse(path).getroot()
    written = {
        unit.get("name"): {
            **{k: int(unit.find("ssc:BaseUnit", NS).get(k, "0")) for k in BASE},
            "factor": float(unit.find("ssc:BaseUnit", NS).get("factor", "1")),
            "offset": float(unit.find("ssc:BaseUnit", NS).get("offset", "0")),
        }
        for unit in root.iterfind("ssd:Units/ssc:Unit", NS)
    }
    used: set[str] = set()
    for component in root.iterfind("ssd:System/ssd:Elements/ssd:Component", NS):
        variables, units = fmu_variables((path.parent / component.get("source")).resolve())
        for connector in component.iterfind("ssd:Connectors/ssd:Connector", NS):
            real = connector.find("ssc:Real", NS)
            if real is None:
                continue
            var = variables[connector.get("name")]
            assert real.get("unit") == var.unit, connector.get("name")  # ours define them all
            if var.unit is None:
                continue
            used.add(var.unit)
            declared = units[var.unit]
            if declared.baseUnit is None:
                expected = {**SI_WITHOUT_BASE_UNIT[var.unit], "factor": 1.0, "offset": 0.0}
            else:
                expected = {k: getattr(declared.baseUnit, k) for k in (*BASE, "factor", "offset")}
            assert written[var.unit] == expected, var.unit
    assert set(written) == used  # no unit defined that no connector uses
    return len(used)


def test_units_written_are_the_fmus_unit_definitions(plant: dict, bound_dive: Path) -> None:
    assert check_units_are_the_fmus(plant["path"]) >= 5  # V, m/s, m, m/s2, N at least
    assert check_units_are_the_fmus(bound_dive) >= 5


def test_the_committed_systems_declare_the_fmus_units(fmu_paths: dict[str, Path]) -> None:
    """``systems/kite_plant`` and ``kite_plant_3d`` are hand-written: their units must still
    be the FMUs'."""
    assert check_units_are_the_fmus(KITE_PLANT) == 5
    assert check_units_are_the_fmus(KITE_PLANT_3D) == 6  # and rad, of roll_angle
    assert check_units_are_the_fmus(DIVE) >= 5


def test_the_reader_reads_the_written_plant_back_bit_for_bit(plant: dict) -> None:
    spec: SystemSpec = plant["spec"]
    system = read_ssd(plant["path"])
    folder = plant["path"].parent
    assert system.components == {
        c.name: (folder / "fmus" / Path(c.fmu).name).resolve() for c in spec.components
    }
    assert system.connections == spec.connections
    bound = {c.name: c.parameters for c in spec.components if c.parameters}
    assert system.parameters == bound
    for name, values in bound.items():
        for key, value in values.items():
            assert type(system.parameters[name][key]) is type(value), (name, key)
    assert bound["kite"]["mass"] == 7.5
    assert bound["wind"]["initial_state"] == 1 and isinstance(bound["wind"]["seed"], int)
    assert (system.start_time, system.stop_time) == (0.0, 2.0)


# -- units the FMUs do not define, or define differently -------------------------------------


def edited_fmu(source: Path, target: Path, edit: dict[str, str]) -> Path:
    """A copy of ``source`` whose modelDescription.xml has each key replaced by its value."""
    target.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for item in old.infolist():
            data = old.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                for before, after in edit.items():
                    assert before in text, before
                    text = text.replace(before, after)
                data = text.encode()
            new.writestr(item, data)
    return target


def scenario_of(folder: Path, fmus: dict[str, Path]) -> object:
    """A scenario on a system of ``fmus`` (component -> FMU), unconnected."""
    spec = SystemSpec("units", [Component(n, f) for n, f in fmus.items()], stop_time=1.0)
    return parse_scenario({"system": str(write_system(spec, folder)), "run": {"step": 0.01}})


def test_a_unit_the_fmu_does_not_define(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    """``m/s`` undefined: SI says exactly what it is. ``ft/s2`` undefined: no definition is
    certain, so its connector gets no unit (the FMU variable's applies, as SSP says)."""
    winch = edited_fmu(
        fmu_paths["WinchMotor"],
        tmp_path / "edited" / "WinchMotor.fmu",
        {
            '<Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>': "",
            '<Real unit="m/s2"/>': '<Real unit="ft/s2"/>',  # reel_acceleration, an output
        },
    )
    with pytest.warns(RuntimeWarning, match="fmpy's validation refuses"):  # units undefined
        spec = fmu_system(scenario_of(tmp_path / "system", {"winch": winch}), no_blocks)
    connectors = {c.name: c for c in spec.components[0].connectors}
    assert connectors["reel_speed"].unit == "m/s"
    assert spec.units["m/s"] == UnitDefinition(m=1, s=-1)
    assert connectors["reel_acceleration"] == Connector("reel_acceleration", "output", "Real")
    assert "ft/s2" not in spec.units
    path = write_system(spec, tmp_path / "written")
    assert validate_ssd(path) == []
    assert 'name="reel_acceleration" kind="output"><ssc:Real/>' in path.read_text()


def test_two_fmus_defining_one_unit_differently_are_refused(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    winch = edited_fmu(
        fmu_paths["WinchMotor"],
        tmp_path / "edited" / "WinchMotor.fmu",
        {
            '<Unit name="m"><BaseUnit m="1"/></Unit>': (
                '<Unit name="m"><BaseUnit m="1" factor="0.001"/></Unit>'
            )
        },
    )
    scenario = scenario_of(tmp_path / "system", {"kite": fmu_paths["KitePlant"], "winch": winch})
    with pytest.raises(ScenarioError, match="unit m") as info:
        fmu_system(scenario, no_blocks)
    message = str(info.value)
    fmus = (tmp_path / "system" / "fmus").resolve()
    assert str(fmus / "KitePlant.fmu") in message and str(fmus / "WinchMotor.fmu") in message
    assert "factor 0.001" in message


# -- values of every type ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    if not HAVE_CC:
        pytest.skip("no C compiler for the typed test FMU")
    return typed_fmu.build(tmp_path_factory.mktemp("typed_fmu"))


def round_trip(folder: Path, fmu: Path, parameters: dict[str, object]) -> tuple[dict, dict, Path]:
    """The values of the typed FMU ``u`` bound by a scenario stating ``parameters``
    (``first``), the system written of it (``path``), and the values bound by the written
    system alone (``second``), each read from its FMU in initialisation mode."""
    base = write_system(SystemSpec("typed", [Component("u", fmu)]), folder / "base")
    scenario = parse_scenario({"system": str(base), "units": {"u": {"parameters": parameters}}})
    first = fmu_system(scenario, no_blocks)
    path = write_system(first, folder / "written")
    assert validate_ssd(path) == []
    second = fmu_system(parse_scenario({"system": str(path)}), no_blocks)
    return first.components[0].parameters, second.components[0].parameters, path


def test_values_of_every_type_reach_the_fmu_of_the_written_system(
    typed: Path, tmp_path: Path
) -> None:
    """Real, Integer, Boolean and String parameters: what the FMU of the written system
    gets is what the FMU of the scenario got."""
    stated = {"gain": 0.1, "int_offset": -7, "invert": False, "label": "w"}
    first, second, _ = round_trip(tmp_path, typed, stated)
    assert first == stated
    assert second == first
    for name, value in second.items():
        assert type(value) is type(stated[name]), name


def test_an_enumeration_is_bound_by_its_items_name(typed: Path, tmp_path: Path) -> None:
    """Stated by name or by value, an Enumeration is written as ssv:Enumeration with its
    item's name, and the FMU of the written system gets that item. (Reading it back needs
    a reader that takes ssv:Enumeration values.)"""
    first, second, path = round_trip(tmp_path, typed, {"enum_param": "high"})
    assert first == {"enum_param": EnumerationItem("high", 3)}
    assert '<ssv:Parameter name="enum_param"><ssv:Enumeration value="high"/>' in path.read_text()
    assert second == first
    by_value, _, _ = round_trip(tmp_path / "by_value", typed, {"enum_param": 1})
    assert by_value == {"enum_param": EnumerationItem("off", 1)}


def test_an_enumeration_value_that_is_no_item_is_refused() -> None:
    from orchestrator.cosim.ssp_writer import _bound_value

    level = Variable("level", "parameter", "Enumeration", items=(("off", 1), ("on", 2)))
    assert _bound_value("f.toml", "units.u.parameters.level", level, 2) == EnumerationItem("on", 2)
    with pytest.raises(
        ScenarioError, match=r"units.u.parameters.level: 3 is none of the items.*off = 1, on = 2"
    ):
        _bound_value("f.toml", "units.u.parameters.level", level, 3)


def test_what_ssp_cannot_carry_is_refused_by_the_writer(tmp_path: Path) -> None:
    big = SystemSpec("big", [Component("a", tmp_path / "A.fmu", [], {"n": 2**31})])
    with pytest.raises(ValueError, match="32 bits"):
        ssd_text(big, tmp_path)
    undefined = SystemSpec(
        "u", [Component("a", tmp_path / "A.fmu", [Connector("y", "output", unit="m")])]
    )
    with pytest.raises(ValueError, match="unit 'm' is not among the system's units"):
        ssd_text(undefined, tmp_path)


def test_a_system_without_connectors_or_connections_is_valid(tmp_path: Path) -> None:
    spec = SystemSpec("alone", [Component("a", tmp_path / "A.fmu")], stop_time=1.0)
    path = tmp_path / "SystemStructure.ssd"
    path.write_text(ssd_text(spec, tmp_path), encoding="utf-8")
    assert validate_ssd(path) == []
    assert read_ssd(path).components == {"a": (tmp_path / "A.fmu").resolve()}


# -- the validator fails where it should, naming the line --------------------------------------


def small_system(folder: Path) -> Path:
    """Two components, a unit, an inline parameter set: a valid file to break."""
    spec = SystemSpec(
        "two",
        [
            Component("a", folder / "A.fmu", [Connector("y", "output", unit="m")], {"gain": 1.0}),
            Component("b", folder / "B.fmu", [Connector("u", "input", unit="m")]),
        ],
        [Connection("a", "y", "b", "u")],
        stop_time=1.0,
        units={"m": UnitDefinition(m=1)},
    )
    path = folder / "SystemStructure.ssd"
    path.write_text(ssd_text(spec, folder), encoding="utf-8")
    return path


SECONDS = '<ssc:Unit name="s"><ssc:BaseUnit s="1"/></ssc:Unit>'


@pytest.mark.parametrize(
    ("before", "after", "problem"),
    [
        (' endConnector="u"/>', "/>", "attribute 'endConnector' is required"),
        (
            "<ssd:Connections>",
            "<ssd:Connections>\n      <ssd:Junk/>",
            "ssd:Junk': This element is not expected",
        ),
        (
            '<ssv:Real value="1.0"/>',
            '<ssv:Real value="fast"/>',
            "'fast' is not a valid value of the atomic type 'xs:double'",
        ),
        ("<ssv:Parameters>", '<ssv:Parameters version="2">', "attribute 'version' is not allowed"),
        (
            "<ssv:ParameterSet ",
            "<ssv:ParameterSet><other/></ssv:ParameterSet><ssv:ParameterSet ",
            "ParameterSet': The attribute 'version' is required",
        ),
        (
            "<ssd:Units>",
            f"<ssd:Units>{SECONDS}\n    {SECONDS}",
            "ssc:Unit 's' is defined twice",
        ),
        (
            '<ssc:Real unit="m"/>',
            '<ssc:Real unit="km"/>',
            "ssc:Real unit 'km' is not defined in Units",
        ),
        ("<ssd:Elements>", "<ssd:Elements><", "not well-formed XML"),
    ],
)
def test_the_validator_names_the_problem_and_its_line(
    tmp_path: Path, before: str, after: str, problem: str
) -> None:
    path = small_system(tmp_path)
    assert validate_ssd(path) == []
    text = path.read_text()
    assert before in text
    broken = text.replace(before, after, 1)
    path.write_text(broken)
    line = text[: text.index(before)].count("\n") + 1 + after.count("\n")
    problems = validate_ssd(path)
    assert any(p.startswith(f"{path}:{line}: ") and problem in p for p in problems), problems


def test_an_inline_parameter_set_is_validated_though_the_ssd_xsd_admits_any(tmp_path: Path) -> None:
    """The ``.ssd`` XSD takes ParameterValues' content as ``xs:any`` lax: alone it accepts
    a broken ParameterSet, which is why :func:`validate_ssd` validates it against the SSV
    XSD too."""
    path = small_system(tmp_path)
    path.write_text(path.read_text().replace('<ssv:Real value="1.0"/>', '<ssv:Real value="fast"/>'))
    ssd_only = etree.XMLSchema(etree.parse(str(schema_folder() / "SystemStructureDescription.xsd")))
    assert ssd_only.validate(etree.parse(str(path)))
    assert len(validate_ssd(path)) == 1


def test_a_parameter_values_file_is_validated_as_such(tmp_path: Path) -> None:
    good = (
        '<ssv:ParameterSet version="1.0" name="p" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues">\n'
        '<ssv:Parameters><ssv:Parameter name="x"><ssv:Integer value="3"/></ssv:Parameter>'
        "</ssv:Parameters>\n</ssv:ParameterSet>\n"
    )
    path = tmp_path / "values.ssv"
    path.write_text(good)
    assert validate_file(path) == []
    path.write_text(good.replace('value="3"', 'value="3.5"'))
    (problem,) = validate_file(path)
    assert problem.startswith(f"{path}:2: ") and "'3.5' is not a valid value" in problem
    path.write_text(re.sub("ParameterSet", "ParameterList", good))
    (problem,) = validate_file(path)
    assert "is none of" in problem

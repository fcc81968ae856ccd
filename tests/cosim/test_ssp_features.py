"""SSP 1.0 features the reader honours (issue 14), each on test material of our own
(``tests/data/ssp/<feature>/``) around the typed test FMU (``tests/support/typed_fmu.c``):

- nested systems, inline or referenced (``.ssd``, ``.ssp``), flattened: units
  ``inner.b``, signals ``inner.b.real_out``, connections through system connectors; the
  same run, to the last bit, as the flat chain;
- ParameterBindings in every form (inline, ``.ssv``, system level, ``prefix``, ``.ssm``
  mappings with transformations, a system parameter connector, a set inside the FMU) with
  the standard's precedence; names that match nothing ignored with one warning;
- connection transformations (linear, Boolean, Integer, Enumeration mappings) and unit
  conversion (connector units: a factor, an offset, ``suppressUnitConversion``; FMU units
  from their UnitDefinitions), each value checked against the typed FMU's exact arithmetic
  (``typed_fmu.c``'s header comment);
- run folders of many-file systems, ``validate --scenario``'s origins, Jacobi's String
  passing, bound values of the wrong type or unit.

The material is copied with the typed FMU beside it (:func:`support.ssp_parity.material`).
"""

from __future__ import annotations

import math
import shutil
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from support import typed_fmu
from support.fmpy_parity import run_scenario
from support.ssp_parity import material

from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import dump_scenario, load_scenario
from orchestrator.cosim.ssp import read_ssd
from orchestrator.errors import ScenarioError

STEP = 0.125  # a power of two: t_k = k * STEP exactly, as the FMU's t_seen is

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return typed_fmu.build(tmp_path_factory.mktemp("typed_fmu"))


def edited(name: str, typed: Path, folder: Path, old: str, new: str) -> Path:
    """:func:`material` ``name`` with ``old`` (which its .ssd must hold) replaced by ``new``."""
    system = material(name, typed, folder)
    ssd = system / "SystemStructure.ssd"
    text = ssd.read_text()
    assert old in text, old  # the edit changes what it says it changes
    ssd.write_text(text.replace(old, new))
    return system


def run_system(system: Path, folder: Path, record: str | list[str] = "all", **units: dict):
    """A scenario on ``system`` (record ``record``, ``units`` as ``[units.<name>]``), run."""
    folder.mkdir(parents=True, exist_ok=True)
    data: dict = {"name": "ssp", "system": str(system), "run": {"step": STEP}}
    data["record"] = {"signals": record}
    if units:
        data["units"] = units
    path = folder / "scenario.toml"
    path.write_text(dump_scenario(data))
    result = run_scenario(path)
    assert result.status == "completed", result.message
    return result


# ---------------------------------------------------------------- nested systems


def pack(folder: Path, archive: Path, ssd: str) -> Path:
    """``folder/ssd`` as the ``SystemStructure.ssd`` of an .ssp, with the typed FMU."""
    with zipfile.ZipFile(archive, "w") as zipped:
        zipped.write(folder / ssd, "SystemStructure.ssd")
        zipped.write(folder / "TypedUnit.fmu", "TypedUnit.fmu")
    return archive


@pytest.mark.parametrize("form", ["nested", "referenced", "packaged"])
def test_a_nested_system_runs_as_the_flat_chain_to_the_last_bit(
    typed: Path, tmp_path: Path, form: str
) -> None:
    """a -> b -> c with b inside ``inner`` (an inline System, a component referencing an
    .ssd, or one referencing an .ssp): the units a, inner.b, c; b's value bound inside;
    every column the flat chain's, bit for bit."""
    flat = material("flat", typed, tmp_path)
    if form == "packaged":
        system = material("referenced", typed, tmp_path)
        pack(system, tmp_path / "inner.ssp", "inner.ssd")
        ssd = system / "SystemStructure.ssd"
        text = ssd.read_text().replace('source="inner.ssd"', 'source="../inner.ssp"')
        ssd.write_text(text.replace("application/x-ssp-definition", "application/x-ssp-package"))
    else:
        system = material(form, typed, tmp_path)
    description = read_ssd(system)
    assert list(description.components) == ["a", "inner.b", "c"]
    assert {str(c) for c in description.connections} == {
        "a.real_out -> inner.b.real_in",
        "inner.b.real_out -> c.real_in",
    }
    assert description.parameters == {"inner.b": {"gain": 0.5}}
    reference = run_system(flat, tmp_path / "run-flat")
    nested = run_system(system, tmp_path / "run-nested")
    assert len(reference.data) == 9  # t = 0, 0.125, ..., 1
    for column in reference.data.columns:
        name = column.replace("b.", "inner.b.", 1) if column.startswith("b.") else column
        np.testing.assert_array_equal(nested.data[name], reference.data[column], err_msg=name)
    # the chain's values: b.real_in = a.real_out = 1.5 * 2 + t; c.real_in = b.real_out
    t = reference.data["time"].to_numpy()
    np.testing.assert_array_equal(nested.data["inner.b.real_out"], (1.5 * 2 + t) * 0.5 + t)


def test_a_nested_unit_takes_the_scenarios_values_by_its_flat_name(
    typed: Path, tmp_path: Path
) -> None:
    system = material("nested", typed, tmp_path)
    result = run_system(
        system,
        tmp_path / "run",
        ["inner.b.real_out"],
        **{"inner.b": {"parameters": {"gain": 0.25}}},
    )
    t = result.data["time"].to_numpy()
    np.testing.assert_array_equal(result.data["inner.b.real_out"], (1.5 * 2 + t) * 0.25 + t)


# ---------------------------------------------------------------- bindings


def test_bindings_in_every_form_take_the_standards_precedence(typed: Path, tmp_path: Path) -> None:
    """``bindings/``: each value and why it wins.

    - a.gain: the component's 6, the top system's ``component.ssv`` with prefix "a." 7:
      the system level wins;
    - inner.b.gain: the component's 9, inner's 8, the top's inline 3, the top's later
      ``later.ssv`` 5: the higher level wins, and at one level the later binding;
    - inner.d.gain: the top binds inner's parameter connector k = 4, which feeds d.gain;
    - c: ``mapped.ssv`` through ``rename.ssm``: g2 = 0.5 -> 4 * 0.5 + 0.25, n = 1 -> 42,
      invert true -> false; an inline mapping: level "off" -> enum_param "high";
    - ``nothing.here`` matches no variable: ignored, with one warning naming it.
    """
    system = material("bindings", typed, tmp_path)
    with pytest.warns(RuntimeWarning, match=r"match no variable.*nothing\.here.*mapped\.ssv"):
        description = read_ssd(system)
    assert description.parameters == {
        "a": {"gain": 7.0, "int_offset": 7, "label": "from the top"},
        "inner.b": {"gain": 5.0, "int_offset": 9, "invert": False},
        "inner.d": {"gain": 4.0},
        "c": {"gain": 2.25, "int_offset": 42, "invert": False, "enum_param": "high"},
    }
    origins = description.parameter_origins
    assert "ParameterBinding[1] (later.ssv)" in origins["inner.b"]["gain"]
    assert "ParameterBinding[2] (component.ssv)" in origins["a"]["gain"]
    assert "System bound/System inner/Component b" in origins["inner.b"]["int_offset"]
    signals = ["a.real_out", "inner.b.real_out", "inner.d.gain2", "c.gain2", "c.int_out"]
    signals += ["c.bool_out", "c.enum_out", "a.str_out"]
    result = run_system(system, tmp_path / "run", signals)
    data, t = result.data, result.data["time"].to_numpy()
    np.testing.assert_array_equal(data["a.real_out"], 1.5 * 7.0 + t)
    np.testing.assert_array_equal(data["inner.b.real_out"], (1.5 * 7.0 + t) * 5.0 + t)
    assert set(data["inner.d.gain2"]) == {8.0} and set(data["c.gain2"]) == {4.5}
    counter = np.arange(len(t))
    np.testing.assert_array_equal(data["c.int_out"], 5 + 42 + counter)
    # bool_out = bool_in (false) xor invert (false) xor counter odd
    np.testing.assert_array_equal(data["c.bool_out"], counter % 2 == 1)
    # enum_out = 1 + (enum_param - 1 + enum_in - 1 + counter) mod 3, enum_param high = 3
    np.testing.assert_array_equal(data["c.enum_out"], 1 + (3 - 1 + 0 + counter) % 3)
    assert data["a.str_out"].iloc[0] == "from the top:in:0"


def test_a_scenario_overrides_a_bound_value_and_says_over_what(typed: Path, tmp_path: Path) -> None:
    system = material("bindings", typed, tmp_path)
    path = tmp_path / "scenario.toml"
    data = {"system": str(system), "units": {"inner.b": {"parameters": {"gain": 1.0}}}}
    path.write_text(dump_scenario(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # nothing.here, told above
        scenario = load_scenario(path)
    override = scenario.units["inner.b"]
    assert override.parameters["gain"] == 1.0
    assert "(later.ssv)" in override.overridden["gain"]
    assert "gain" not in override.origins and "int_offset" in override.origins


def test_a_parameter_set_inside_the_fmu_binds_with_source_base_component(
    typed: Path, tmp_path: Path
) -> None:
    system = material("inside", typed, tmp_path)
    with_set = system / "TypedUnitWithSet.fmu"
    shutil.copyfile(typed, with_set)
    with zipfile.ZipFile(with_set, "a") as zipped:
        zipped.write(system / "inside.ssv", "resources/inside.ssv")
    description = read_ssd(system)
    assert description.parameters == {"a": {"gain": -3.0}}
    assert with_set in description.files  # a new FMU version is read again
    result = run_system(system, tmp_path / "run", ["a.real_out"])
    t = result.data["time"].to_numpy()
    np.testing.assert_array_equal(result.data["a.real_out"], 1.5 * -3.0 + t)


def test_a_component_value_that_is_no_variable_is_ignored_with_one_warning(
    typed: Path, tmp_path: Path
) -> None:
    system = edited(
        "flat",
        typed,
        tmp_path,
        '<ssv:Parameter name="gain">',
        '<ssv:Parameter name="no_such"><ssv:Real value="1.0"/></ssv:Parameter>'
        '<ssv:Parameter name="gain">',
    )
    with pytest.warns(RuntimeWarning, match=r"unit 'b' that are no variable.*no_such"):
        result = run_system(system, tmp_path / "run", ["b.real_out"])
    t = result.data["time"].to_numpy()
    np.testing.assert_array_equal(result.data["b.real_out"], (1.5 * 2 + t) * 0.5 + t)


# ---------------------------------------------------------------- transformations and units


def test_each_connection_transformation_changes_the_value_on_its_way(
    typed: Path, tmp_path: Path
) -> None:
    """``transforms/``: b's inputs are a's outputs transformed; b's outputs show them
    (typed_fmu.c: real_out = real_in * gain + t, int_out = int_in + 100 + counter,
    bool_out = bool_in xor true xor odd(counter), enum_out = 1 + (1 + enum_in - 1 +
    counter) mod 3)."""
    system = material("transforms", typed, tmp_path)
    outputs = ["real_out", "int_out", "bool_out", "enum_out"]
    result = run_system(system, tmp_path / "run", [f"{u}.{o}" for u in "ab" for o in outputs])
    data, t = result.data, result.data["time"].to_numpy()
    counter = np.arange(len(t))
    real_in = data["a.real_out"].to_numpy() * -2.5 + 0.125  # the LinearTransformation
    np.testing.assert_array_equal(data["b.real_out"], real_in * 2.0 + t)
    a_int = data["a.int_out"].to_numpy()
    int_in = np.where(a_int == 106, -1, np.where(a_int == 108, 0, a_int))
    assert {106, 108} <= set(a_int)  # both entries of the map were used
    np.testing.assert_array_equal(data["b.int_out"], int_in + 100 + counter)
    bool_in = ~data["a.bool_out"].to_numpy()
    np.testing.assert_array_equal(data["b.bool_out"], bool_in ^ True ^ (counter % 2 == 1))
    a_enum = data["a.enum_out"].to_numpy()  # off 1, low 2, high 3: off <-> high
    enum_in = np.choose(a_enum - 1, [3, 2, 1])
    assert set(a_enum) == {1, 2, 3}
    np.testing.assert_array_equal(data["b.enum_out"], 1 + (1 + enum_in - 1 + counter) % 3)


def test_a_transformed_system_runs_on_the_python_path_with_either_algorithm(
    typed: Path, tmp_path: Path
) -> None:
    """The Jacobi kernel applies no transformation (the Gauss-Seidel kernel applies the
    affine ones, not mappings): a Jacobi run with them stays on the Python path; its results
    show the same transformation, one step later (its inputs are the previous point's
    outputs)."""
    system = material("transforms", typed, tmp_path)
    path = tmp_path / "scenario.toml"
    data = {"system": str(system), "run": {"step": STEP, "algorithm": "jacobi"}}
    data["record"] = {"signals": ["a.real_out", "b.real_out"]}
    path.write_text(dump_scenario(data))
    with Master(load_scenario(path)) as master:
        assert master.state.input_steps == {"b": master.state.input_steps["b"]}
        assert len(master.state.input_steps["b"]) == 4
        result = master.run(progress=False)
        assert master.algorithm.kernel_name is None
    t, a_out = result.data["time"].to_numpy(), result.data["a.real_out"].to_numpy()
    held = np.concatenate([[1.5], a_out[:-1] * -2.5 + 0.125])  # b.real_in, from the start
    np.testing.assert_array_equal(result.data["b.real_out"].to_numpy()[1:], (held * 2.0 + t)[1:])


def test_units_are_converted_on_connections_unless_suppressed(typed: Path, tmp_path: Path) -> None:
    """``units/``: deg -> rad multiplies by the factor; degC -> K adds the offset;
    suppressUnitConversion passes the value as it is."""
    system = material("units", typed, tmp_path)
    signals = ["a.real_out", "a.t_seen", "a.h_seen", "b.real_out", "c.real_out", "d.real_out"]
    result = run_system(system, tmp_path / "run", signals)
    data, t = result.data, result.data["time"].to_numpy()
    degree = 0.017453292519943295  # the file's factor: pi / 180 as a double
    assert degree == math.pi / 180
    b_in = (degree * data["a.real_out"].to_numpy() + 0.0 - 0.0) / 1.0
    np.testing.assert_array_equal(data["b.real_out"], b_in * 2.0 + t)
    c_in = (1.0 * data["a.t_seen"].to_numpy() + 273.15 - 0.0) / 1.0
    np.testing.assert_array_equal(data["c.real_out"], c_in * 2.0 + t)
    np.testing.assert_array_equal(data["d.real_out"], data["a.h_seen"].to_numpy() * 2.0 + t)


_TOP_BINDING = (
    "<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>"
    '<ssv:ParameterSet version="1.0" name="top"><ssv:Parameters>'
    '<ssv:Parameter name="{name}"><ssv:Real value="1.0"/></ssv:Parameter>'
    "</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding>"
    "</ssd:ParameterBindings>"
)


@pytest.mark.parametrize(
    ("form", "old", "new", "problem"),
    [
        (
            "nested",
            '<ssd:System name="nested">',
            '<ssd:System name="nested">' + _TOP_BINDING.format(name="inner.y"),
            "'y' is a connector of kind 'output'",
        ),
        (
            "referenced",
            'source="inner.ssd"',
            'source="SystemStructure.ssd"',
            "includes itself",
        ),
        (
            "nested",
            '<ssd:Connection startElement="b" startConnector="real_out" endConnector="y2"/>',
            '<ssd:Connection startConnector="y2" endConnector="y"/>'
            '<ssd:Connection startConnector="y" endConnector="y2"/>'
            '<ssd:Connection startElement="b" startConnector="real_out" endConnector="y2"/>',
            "form a cycle",
        ),
        (
            "nested",
            'endElement="inner" endConnector="u"',
            'endElement="inner" endConnector="v"',
            "system 'inner' has no connector 'v'",
        ),
    ],
    ids=["bound-output-connector", "self-reference", "connector-cycle", "unknown-connector"],
)
def test_a_nested_system_that_cannot_be_flattened_is_refused(
    typed: Path, tmp_path: Path, form: str, old: str, new: str, problem: str
) -> None:
    system = edited(form, typed, tmp_path, old, new)
    with pytest.raises(ScenarioError) as caught:
        read_ssd(system)
    assert problem in str(caught.value) and "SystemStructure.ssd" in str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("form", ["bindings", "referenced", "archive", "inside"])
def test_a_run_folder_of_a_many_file_system_reruns_to_the_same_bits(
    typed: Path, tmp_path: Path, form: str
) -> None:
    """The run folder holds every file the system was read from (.ssv, .ssm, referenced
    .ssd, the .ssp itself), each component's FMU in fmus/: rerun from it (moved), the
    results are the same to the last bit."""
    from orchestrator.cosim.bundle import bundle_scenario

    if form == "archive":
        folder = material("flat", typed, tmp_path)
        system = pack(folder, tmp_path / "flat.ssp", "SystemStructure.ssd")
    else:
        system = material(form, typed, tmp_path)
    if form == "inside":
        with zipfile.ZipFile(shutil.copyfile(typed, system / "TypedUnitWithSet.fmu"), "a") as z:
            z.write(system / "inside.ssv", "resources/inside.ssv")
    data = {"system": str(system), "run": {"step": STEP}, "record": {"signals": "all"}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # bindings/: nothing.here, told above
        reference = run_system(system, tmp_path / "reference")
        bundle_scenario(data, None, tmp_path / "folder")
        moved = Path(shutil.move(tmp_path / "folder", tmp_path / "moved"))
        for original in (system, tmp_path / form, tmp_path / "flat"):  # nothing left to read
            if original.is_dir():
                shutil.rmtree(original)
            elif original.exists():
                original.unlink()
        again = run_scenario(moved / "scenario.toml")
    assert again.status == "completed"
    for column in reference.data.columns:
        np.testing.assert_array_equal(again.data[column], reference.data[column], err_msg=column)
    listed = (moved / "SHA256SUMS").read_text()
    assert ".." not in listed and str(tmp_path) not in (moved / "scenario.toml").read_text()


def test_validate_tells_what_comes_from_where(
    typed: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """``validate --scenario`` on the bindings material with a scenario value over one of
    them: each value with its origin (the system's binding and file, or the scenario over
    which binding), each connection with its steps, the run settings' origins."""
    from orchestrator.cli.main import main

    system = edited(
        "bindings",
        typed,
        tmp_path,
        'endElement="inner" endConnector="u"/>',
        'endElement="inner" endConnector="u"><ssc:LinearTransformation factor="2.0"/>'
        "</ssd:Connection>",
    )
    path = tmp_path / "scenario.toml"
    units = {"inner": {"b": {"parameters": {"gain": 1.0}}}}  # [units.inner.b.parameters]
    path.write_text(dump_scenario({"system": str(system), "run": {"step": STEP}, "units": units}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # nothing.here, told above
        assert main(["validate", "--scenario", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    expected = [
        "    a.real_out -> inner.b.real_in  (system)  [LinearTransformation factor=2.0 offset=0.0]",
        "    a.gain = 7.0  (system: SystemStructure.ssd System bound/ParameterBinding[2]"
        " (component.ssv))",
        "    inner.b.gain = 1.0  (scenario: over the system's, SystemStructure.ssd System"
        " bound/ParameterBinding[1] (later.ssv))",
        "    inner.d.gain = 4.0  (system: SystemStructure.ssd System bound/ParameterBinding[0])",
        "    c.enum_param = 3  (system: SystemStructure.ssd System bound/ParameterBinding[4])",
        "    stop_time = 1.0  (system)",
        "    step = 0.125  (scenario)",
    ]
    for line in expected:
        assert line in lines, "\n".join(lines)


def with_units(typed: Path, target: Path, definitions: str, out_unit: str, in_unit: str) -> Path:
    """A copy of the typed FMU whose real_out is in ``out_unit``, real_in in ``in_unit``,
    and whose UnitDefinitions are ``definitions`` (XML)."""
    with zipfile.ZipFile(typed) as source:
        members = {name: source.read(name) for name in source.namelist()}
    text = members["modelDescription.xml"].decode()
    text = text.replace("<TypeDefinitions>", f"{definitions}<TypeDefinitions>", 1)
    text = text.replace(
        '<ScalarVariable name="real_in" valueReference="0" causality="input"'
        ' variability="continuous"><Real start="1.5"/>',
        '<ScalarVariable name="real_in" valueReference="0" causality="input"'
        f' variability="continuous"><Real unit="{in_unit}" start="1.5"/>',
    )
    text = text.replace(
        'description="real_in * gain + t_seen"><Real/>',
        f'description="real_in * gain + t_seen"><Real unit="{out_unit}"/>',
    )
    assert text.count(f'unit="{in_unit}"') >= 1 and text.count(f'unit="{out_unit}"') >= 1
    members["modelDescription.xml"] = text.encode()
    return typed_fmu.write_zip(target, members)


_DEGREE_AND_RADIAN = (
    '<UnitDefinitions><Unit name="deg"><BaseUnit rad="1" factor="0.017453292519943295"/>'
    '</Unit><Unit name="rad"><BaseUnit rad="1"/></Unit><Unit name="m"><BaseUnit m="1"/></Unit>'
    "</UnitDefinitions>"
)


def test_fmu_units_are_converted_from_their_unit_definitions(typed: Path, tmp_path: Path) -> None:
    """flat/ with FMUs whose real_out is in deg and real_in in rad (their UnitDefinitions
    say so) and no connector units in the .ssd: b.real_in is a.real_out times pi / 180."""
    system = material("flat", typed, tmp_path)
    with_units(typed, system / "TypedUnit.fmu", _DEGREE_AND_RADIAN, "deg", "rad")
    result = run_system(system, tmp_path / "run", ["a.real_out", "b.real_out"])
    data, t = result.data, result.data["time"].to_numpy()
    b_in = (0.017453292519943295 * data["a.real_out"].to_numpy() + 0.0 - 0.0) / 1.0
    np.testing.assert_array_equal(data["b.real_out"], b_in * 0.5 + t)


@pytest.mark.parametrize(
    ("definitions", "in_unit", "problem"),
    [
        (_DEGREE_AND_RADIAN, "m", "not of the same dimension"),
        ("", "rad", "unit 'a' does not define deg"),
    ],
    ids=["different-dimension", "undefined"],
)
def test_fmu_units_that_do_not_convert_are_refused(
    typed: Path, tmp_path: Path, definitions: str, in_unit: str, problem: str
) -> None:
    system = material("flat", typed, tmp_path)
    with_units(typed, system / "TypedUnit.fmu", definitions, "deg", in_unit)
    path = tmp_path / "scenario.toml"
    path.write_text(dump_scenario({"system": str(system), "run": {"step": STEP}}))
    with pytest.raises(ScenarioError) as caught, warnings.catch_warnings():
        # "undefined": fmpy's validation refuses the FMU's units, one warning (told elsewhere)
        warnings.simplefilter("ignore", RuntimeWarning)
        Master(load_scenario(path))
    assert "system a.real_out -> b.real_in" in str(caught.value)
    assert f"the units differ (deg -> {in_unit})" in str(caught.value) and problem in str(
        caught.value
    )


def test_jacobi_passes_strings_with_the_points_values_as_libcosim_does(
    typed: Path, tmp_path: Path
) -> None:
    """flat/'s chain on the String connectors, with Jacobi: every input at the top of a step
    is the value of the point (typed_fmu.c: str_out = label:str_in:counter). The expected
    rows at t_1 are libcosim's on the same file (tests/integration/test_ssp_parity.py's
    helper, run by hand: its recorder keeps Reals only)."""
    system = material("flat", typed, tmp_path)
    ssd = system / "SystemStructure.ssd"
    ssd.write_text(
        ssd.read_text()
        .replace('Connector="real_out"', 'Connector="str_out"')
        .replace('Connector="real_in"', 'Connector="str_in"')
    )
    path = tmp_path / "scenario.toml"
    data = {"system": str(system), "run": {"step": STEP, "algorithm": "jacobi"}}
    data["record"] = {"signals": ["a.str_out", "b.str_out", "c.str_out"]}
    path.write_text(dump_scenario(data))
    result = run_scenario(path)
    rows = result.data
    assert list(rows["a.str_out"][:2]) == ["label:in:0", "label:in:1"]
    assert rows["b.str_out"][1] == "label:label:in:0:1"
    assert rows["c.str_out"][1] == "label:label:label:in:0:0:1"
    k = len(rows) - 1  # b at t_k took a's value of t_{k-1}
    assert rows["b.str_out"][k] == f"label:{rows['a.str_out'][k - 1]}:{k}"


@pytest.mark.parametrize(
    ("value", "problem"),
    [
        ('<ssv:Binary value="4142"/>', "label is String, got b'AB'"),
        ('<ssv:Real value="3.0"/>', "label is String, got 3.0"),
    ],
)
def test_a_bound_value_of_another_type_than_its_variable_is_refused(
    typed: Path, tmp_path: Path, value: str, problem: str
) -> None:
    system = edited(
        "flat",
        typed,
        tmp_path,
        '<ssv:Parameter name="gain"><ssv:Real value="0.5"/>',
        f'<ssv:Parameter name="label">{value}',
    )
    path = tmp_path / "scenario.toml"
    path.write_text(dump_scenario({"system": str(system), "run": {"step": STEP}}))
    with pytest.raises(ScenarioError, match="units.b.parameters.label") as caught:
        Master(load_scenario(path))
    assert problem in str(caught.value)


def test_a_value_bound_in_a_unit_to_a_variable_without_one_is_taken_with_a_warning(
    typed: Path, tmp_path: Path
) -> None:
    system = edited(
        "flat", typed, tmp_path, '<ssv:Real value="0.5"/>', '<ssv:Real value="0.5" unit="deg"/>'
    )
    with pytest.warns(RuntimeWarning, match=r"units.b.parameters.gain: the system binds it in deg"):
        result = run_system(system, tmp_path / "run", ["b.real_out"])
    t = result.data["time"].to_numpy()
    np.testing.assert_array_equal(result.data["b.real_out"], (1.5 * 2 + t) * 0.5 + t)

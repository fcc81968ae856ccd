"""The FMI 3.0 builds of the plant units (fmus/fmi3/<Id>.fmu): the same C model and
version-neutral core as the FMI 2.0 FMUs behind the FMI 3.0 layer (models/common/fmi3).

Parity with the FMI 2.0 FMU is bit for bit: the same arithmetic runs on the same data,
only the entry points differ. (fmpy validate and fmutool -check run over both versions
in test_fmu_conformance.py.)
"""

from __future__ import annotations

import ctypes
import importlib.util
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from support.fmu3_harness import LoadedFmu3
from support.fmu_harness import LoadedFmu
from support.tools import fmpy_compiled_copy

from orchestrator.kite.fmus import MODELS_DIR, UNITS
from orchestrator.kite.fmus import fmu_paths as unit_fmu_paths

UNIT_NAMES = list(UNITS)
FMI3_ERROR = 3  # fmi3Error
COMMON_DIR = MODELS_DIR / "common"


def _fmi3_header() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code" / "fmi3Functions.h"


@pytest.fixture(scope="module")
def fmu3_paths(fmu_paths: dict[str, Path]) -> dict[str, Path]:
    """The FMI 3.0 FMUs beside the session's FMI 2.0 ones (the same build)."""
    return unit_fmu_paths(fmu_paths["KitePlant"].parent, version=3)


def _signal(times: list[float], **columns: list[float]) -> np.ndarray:
    """An fmpy input signal: a structured array of time and the named inputs."""
    dtype = [("time", np.float64)] + [(name, np.float64) for name in columns]
    return np.array(list(zip(times, *columns.values(), strict=True)), dtype=dtype)


# Open-loop runs: start values away from rest and input signals of the units' own
# tests (a tension/voltage step for the winch, a reel-speed ramp for the kite, an
# altitude ramp for the wind), with a step change inside the run.
KITE_STARTS = {"theta_start": 1.2, "alpha0_start": -1.1}
KITE_TIMES = [0.0, 1.0, 1.5]
KITE_INPUTS = {
    "reel_speed": [0.0, -2.0, -2.0],
    "tether_length": [500.0, 499.0, 498.0],
    "u_alpha": [0.0, 0.5, 0.0],
    "reel_acceleration": [-2.0, -2.0, 0.0],
    "wind_x": [10.0, 10.0, 10.0],
    "wind_z": [0.0, 0.0, 0.0],
}
OPEN_LOOP: dict[str, tuple[dict[str, float | int], np.ndarray]] = {
    "WinchMotor": (
        {"speed_start": -2.0},
        _signal([0.0, 0.5, 0.5, 1.5], tension=[900.0, 900.0, 600.0, 600.0], u_e=[120, 120, 90, 90]),
    ),
    "KitePlant": (KITE_STARTS, _signal(KITE_TIMES, **KITE_INPUTS, wind_y=[0.0, 0.0, 0.0])),
    # the same off the plane, with a lateral wind and a roll
    "KitePlant3D": (
        {**KITE_STARTS, "phi_start": 0.1, "dphi_start": 0.01},
        _signal(KITE_TIMES, **KITE_INPUTS, wind_y=[0.0, 1.0, 1.0], roll_angle=[0.0, 0.1, -0.1]),
    ),
    "DrydenWind": (
        {"seed": 7, "intensity_factor": 0.2},
        _signal([0.0, 1.5], altitude=[100.0, 250.0], airspeed=[10.0, 10.0]),
    ),
}


# 0.01 s: the step of the open-loop scenarios; 2**-7 s: a step exact in binary
@pytest.mark.parametrize("interval", [0.01, 2.0**-7])
@pytest.mark.parametrize("name", UNIT_NAMES)
def test_simulation_equals_the_fmi2_unit_bit_for_bit(
    fmu_paths: dict[str, Path], fmu3_paths: dict[str, Path], name: str, interval: float
) -> None:
    start_values, signal = OPEN_LOOP[name]
    runs = [
        simulate_fmu(
            str(paths[name]),
            stop_time=1.5,
            output_interval=interval,
            start_values=start_values,
            input=signal,
        )
        for paths in (fmu_paths, fmu3_paths)
    ]
    fmi2, fmi3 = runs
    assert fmi2.dtype.names == fmi3.dtype.names
    assert len(fmi2) == round(1.5 / interval) + 1
    for column in fmi2.dtype.names:
        assert np.array_equal(fmi2[column], fmi3[column]), column
    # the inputs moved the outputs (the comparison is not one of constants)
    moving = [c for c in fmi2.dtype.names if c != "time" and np.any(fmi2[c] != fmi2[c][0])]
    assert moving, fmi2.dtype.names


@pytest.mark.parametrize(
    ("name", "parameter", "value", "message"),
    [
        ("WinchMotor", "drum_radius", -1.0, "drum_radius = -1 is outside its admissible range"),
        ("KitePlant", "solver_step", 0.0, "solver_step = 0 is outside its admissible range"),
        ("DrydenWind", "airspeed_source", 2, "airspeed_source = 2 is outside its admissible range"),
    ],
)
def test_parameter_out_of_range_is_an_error_on_both(
    fmu_paths: dict[str, Path],
    fmu3_paths: dict[str, Path],
    name: str,
    parameter: str,
    value: float,
    message: str,
) -> None:
    for paths in (fmu_paths, fmu3_paths):
        with pytest.raises(FMICallException):
            simulate_fmu(str(paths[name]), stop_time=0.1, start_values={parameter: value})
    with LoadedFmu(fmu_paths[name]) as fmu2, LoadedFmu3(fmu3_paths[name]) as fmu3:
        for fmu in (fmu2, fmu3):
            with pytest.raises(FMICallException):
                fmu.set(**{parameter: value})
        setter = "fmi3SetInt32" if isinstance(value, int) else "fmi3SetFloat64"
        assert f"{setter}: {message}" in fmu3.errors(), fmu3.errors()
        # the same text after the function's name
        assert fmu2.errors().split(": ", 1)[1] == fmu3.errors().split(": ", 1)[1]


def test_non_finite_output_is_the_same_error_on_both(
    fmu_paths: dict[str, Path], fmu3_paths: dict[str, Path]
) -> None:
    """The NaN/inf output check: T r_d overflows (as in test_fmu_regressions.py)."""
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu2, LoadedFmu3(fmu3_paths["WinchMotor"]) as fmu3:
        for fmu in (fmu2, fmu3):
            fmu.initialize(drum_radius=100.0)
            fmu.set(tension=1e308)
            with pytest.raises(FMICallException):
                fmu.get("reel_acceleration")
        assert "fmi3GetFloat64: output reel_acceleration = inf is not finite" in fmu3.errors()
        assert fmu2.errors().split(": ", 1)[1] == fmu3.errors().split(": ", 1)[1]
        # the error mode: stepping is refused on both
        for fmu in (fmu2, fmu3):
            with pytest.raises(FMICallException):
                fmu.step(0.01)
        assert "fmi3DoStep: not allowed in state error" in fmu3.errors()


def test_a_failed_step_is_the_same_error_and_keeps_the_last_time(
    fmu_paths: dict[str, Path], fmu3_paths: dict[str, Path]
) -> None:
    """An empty drum within a step (test_winch_motor.py): fmi3Error, and the
    time stays at the start of the refused step."""
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu2, LoadedFmu3(fmu3_paths["WinchMotor"]) as fmu3:
        for fmu in (fmu2, fmu3):
            fmu.initialize(length_start=1.0, speed_start=-6.0)
            fmu.set(tension=600.0, u_e=90.0)
            with pytest.raises(FMICallException):
                for _ in range(100):
                    fmu.step(0.01)
        assert fmu2.errors().split(": ", 1)[1] == fmu3.errors().split(": ", 1)[1]
        assert fmu2.time == fmu3.time  # the harnesses advance only after a step succeeded
        (last_time,) = fmu3.slave.getFloat64([_time_vr(fmu3)])
        assert fmu3.time > 0.0
        assert last_time == pytest.approx(fmu3.time, abs=1e-9)  # the glue's 1 ns clock


def _time_vr(fmu: LoadedFmu3) -> int:
    (time,) = [v for v in fmu.model_description.modelVariables if v.causality == "independent"]
    return time.valueReference


def _outputs(fmu: LoadedFmu3) -> list[str]:
    return [v.name for v in fmu.model_description.modelVariables if v.causality == "output"]


def _run(fmu: LoadedFmu3, steps: int) -> np.ndarray:
    rows = []
    for _ in range(steps):
        fmu.step(0.01)
        rows.append([float(x) for x in fmu.get(*_outputs(fmu))])
    return np.array(rows)


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_fmu_state_round_trip_reproduces_the_run_bit_for_bit(
    fmu3_paths: dict[str, Path], name: str
) -> None:
    start_values, _ = OPEN_LOOP[name]
    with LoadedFmu3(fmu3_paths[name]) as fmu:
        fmu.initialize(**start_values)
        _run(fmu, 30)
        t1 = fmu.time
        state = fmu.slave.getFMUState()
        serialized = fmu.slave.serializeFMUState(state)
        first = _run(fmu, 30)
        fmu.slave.setFMUState(state)
        fmu.time = t1
        second = _run(fmu, 30)
        fmu.slave.freeFMUState(state)
        assert np.array_equal(first, second)
    with LoadedFmu3(fmu3_paths[name], instance_name="restored") as other:
        other.initialize()  # default parameters: the state carries the run's
        restored = other.slave.deserializeFMUState(serialized)
        other.slave.setFMUState(restored)
        other.time = t1
        third = _run(other, 30)
        other.slave.freeFMUState(restored)
        assert np.array_equal(first, third)


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_time_is_the_independent_variable_and_do_step_reports_it(
    fmu3_paths: dict[str, Path], name: str
) -> None:
    with LoadedFmu3(fmu3_paths[name]) as fmu:
        vr = _time_vr(fmu)
        # the first value reference the unit's variables leave free
        assert vr == len(fmu.model_description.modelVariables) - 1
        fmu.initialize(start_time=2.0)
        assert fmu.slave.getFloat64([vr]) == [2.0]
        for h in (0.01, 0.0037, 0.25):
            fmu.step(h)
        assert fmu.last is not None
        event, terminate, early, last_time = fmu.last
        assert (event, terminate, early) == (False, False, False)
        assert last_time == pytest.approx(fmu.time, abs=1e-9)  # the glue's 1 ns clock
        assert fmu.slave.getFloat64([vr]) == [last_time]
        with pytest.raises(FMICallException):
            fmu.slave.setFloat64([vr], [0.0])
        assert f"value reference {vr} (time) is the independent variable" in fmu.errors()


def test_typed_access_and_wrong_types(fmu3_paths: dict[str, Path]) -> None:
    """Int32, Boolean and String variables where the units have them; a value
    reference of another type, and the types no unit has, are errors naming it."""
    with LoadedFmu3(fmu3_paths["DrydenWind"]) as wind:
        seed = wind.variables["seed"].valueReference
        assert wind.slave.getInt32([seed]) == [1]
        wind.slave.setInt32([seed], [9])
        assert wind.get("seed") == [9]
        with pytest.raises(FMICallException):
            wind.slave.getFloat64([seed])
        assert f"fmi3GetFloat64: value reference {seed} (seed) is a Int32, not a Float64" in (
            wind.errors()
        )
    with LoadedFmu3(fmu3_paths["KitePlant"]) as kite:
        kite.initialize()
        assert kite.get("polar_file") == ["naca4415.csv"]
        assert kite.get("tether_slack") == [False]
        vr = kite.variables["mass"].valueReference
        with pytest.raises(FMICallException):
            kite.slave.getUInt8([vr])
        assert f"fmi3GetUInt8: value reference {vr} (mass) is a Float64, not a UInt8" in (
            kite.errors()
        )
    with LoadedFmu3(fmu3_paths["WinchMotor"]) as winch:
        vr = winch.variables["tension"].valueReference
        values = (ctypes.c_double * 2)()
        refs = (ctypes.c_uint32 * 1)(vr)
        with pytest.raises(FMICallException) as refused:
            winch.slave.fmi3GetFloat64(winch.slave.component, refs, 1, values, 2)
        assert refused.value.status == FMI3_ERROR
        assert "fmi3GetFloat64: nValues = 2 differs from nValueReferences = 1" in winch.errors()


def test_event_mode_is_refused_at_instantiation(
    fmu3_paths: dict[str, Path], tmp_path: Path
) -> None:
    folder = extract(str(fmu3_paths["WinchMotor"]), unzipdir=str(tmp_path / "unit"))
    md = read_model_description(folder)
    lines: list[str] = []
    slave = FMU3Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier="WinchMotor")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(
            eventModeUsed=True, logMessage=lambda env, status, cat, text: lines.append(text)
        )
    assert lines == [
        b"fmi3InstantiateCoSimulation: eventModeUsed = true, but WinchMotor has no event mode "
        b'(hasEventMode="false")'
    ]
    # without event mode the same call succeeds
    slave.instantiate(eventModeUsed=False, logMessage=lambda *args: None)
    slave.freeInstance()


def _declared_functions() -> list[str]:
    """Every function fmi3Functions.h declares (its ``#define fmi3X fmi3FullName(fmi3X)``)."""
    text = _fmi3_header().read_text()
    return re.findall(r"#define\s+(fmi3\w+)\s+fmi3FullName\(", text)


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_every_declared_function_is_exported(
    fmu3_paths: dict[str, Path], name: str, tmp_path: Path
) -> None:
    with zipfile.ZipFile(fmu3_paths[name]) as archive:
        (binary,) = [n for n in archive.namelist() if n.endswith(f"{name}.so")]
        assert binary.startswith("binaries/") and "linux64" not in binary  # FMI 3.0 tuple
        library = tmp_path / f"{name}.so"
        library.write_bytes(archive.read(binary))
    lib = ctypes.CDLL(str(library))
    declared = _declared_functions()
    assert len(declared) > 70, declared  # the header's full set (FMI 3.0: 75)
    missing = [f for f in declared if not hasattr(lib, f)]
    assert missing == []


def test_unsupported_functions_are_errors_naming_them(fmu3_paths: dict[str, Path]) -> None:
    with LoadedFmu3(fmu3_paths["KitePlant"]) as fmu:
        fmu.initialize()
        with pytest.raises(FMICallException) as refused:
            fmu.slave.enterConfigurationMode()
        assert refused.value.status == FMI3_ERROR
        assert "fmi3EnterConfigurationMode: not supported by KitePlant" in fmu.errors()
    with LoadedFmu3(fmu3_paths["KitePlant"]) as fmu:
        fmu.initialize()
        with pytest.raises(FMICallException) as refused:
            fmu.slave.enterStepMode()
        assert refused.value.status == FMI3_ERROR
        assert 'fmi3EnterStepMode: KitePlant has no event mode (hasEventMode="false")' in (
            fmu.errors()
        )


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_generated_description_carries_the_fmi2_facts(
    fmu_paths: dict[str, Path], fmu3_paths: dict[str, Path], name: str
) -> None:
    """Every FMI 2.0 variable with its value reference, causality, variability,
    start, range, unit and description; the dependencies; the guid as token."""
    md2 = read_model_description(str(fmu_paths[name]))
    md3 = read_model_description(str(fmu3_paths[name]))
    assert md3.fmiVersion == "3.0"
    assert md3.instantiationToken == md2.guid
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    by_vr = {v.valueReference: v for v in md3.modelVariables}
    for v2 in md2.modelVariables:
        v3 = by_vr[v2.valueReference]
        assert v3.type == types[v2.type]
        for key in ("name", "causality", "variability", "initial", "description", "min", "max"):
            assert getattr(v3, key) == getattr(v2, key), (v2.name, key)
        assert (v3.start, v3.unit) == (v2.start, v2.unit), v2.name
    for unknowns in ("outputs", "initialUnknowns"):
        pairs2 = [
            (u.variable.name, sorted(d.name for d in u.dependencies or []))
            for u in getattr(md2, unknowns)
        ]
        pairs3 = [
            (u.variable.name, sorted(d.name for d in u.dependencies or []))
            for u in getattr(md3, unknowns)
        ]
        assert pairs2 == pairs3
    assert md3.coSimulation.modelIdentifier == md2.coSimulation.modelIdentifier
    assert md3.defaultExperiment.stepSize == md2.defaultExperiment.stepSize


def _package_module():  # noqa: ANN202 - the build's packaging script, as CMake runs it
    spec = importlib.util.spec_from_file_location("package_fmu", COMMON_DIR / "package_fmu.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


ENUMERATION_FMI2 = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Modes" guid="{0}" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Modes" canHandleVariableCommunicationStepSize="true"/>
  <TypeDefinitions>
    <SimpleType name="Mode" description="operating mode">
      <Enumeration>
        <Item name="idle" value="1" description="at rest"/>
        <Item name="run" value="2"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="mode" valueReference="0" causality="parameter" variability="fixed"
      initial="exact"><Enumeration declaredType="Mode" start="2"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="discrete"
      initial="calculated"><Enumeration declaredType="Mode"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="2" dependencies="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def test_enumerations_convert_with_their_type(tmp_path: Path) -> None:
    source = tmp_path / "modelDescription.xml"
    source.write_text(ENUMERATION_FMI2)
    target = tmp_path / "fmi3.xml"
    target.write_bytes(_package_module().fmi3_model_description(source))
    md = read_model_description(str(target), validate=True, validate_model_structure=True)
    (mode_type,) = md.typeDefinitions
    assert (mode_type.name, mode_type.type) == ("Mode", "Enumeration")
    assert [(i.name, i.value) for i in mode_type.items] == [("idle", "1"), ("run", "2")]
    mode = next(v for v in md.modelVariables if v.name == "mode")
    assert (mode.type, mode.declaredType.name, mode.start) == ("Enumeration", "Mode", "2")
    (initial,) = md.initialUnknowns
    assert [d.name for d in initial.dependencies] == ["mode"]
    root = ET.parse(target).getroot()
    (time,) = [v for v in root.find("ModelVariables") if v.get("causality") == "independent"]
    assert (time.tag, time.get("name"), time.get("valueReference")) == ("Float64", "time", "2")


def test_fmi3_archive_is_reproducible(fmu3_paths: dict[str, Path], tmp_path: Path) -> None:
    """Packing the same files twice gives the same bytes (fixed dates and order)."""
    package = _package_module()
    binary = tmp_path / "WinchMotor.so"
    with zipfile.ZipFile(fmu3_paths["WinchMotor"]) as archive:
        names = archive.namelist()
        (so,) = [n for n in names if n.endswith(".so")]
        binary.write_bytes(archive.read(so))
        packed_sources = sorted(n.split("/", 1)[1] for n in names if n.startswith("sources/"))
    folder = MODELS_DIR / "winch_motor"
    sources = [
        p
        for p in [
            *COMMON_DIR.glob("*.[ch]"),
            *(COMMON_DIR / "fmi3").glob("*.c"),
            *folder.glob("*.[ch]"),
        ]
        if p.name != "kc_api.c"  # the FMI 2.0 layer
    ]
    outs = [tmp_path / "a.fmu", tmp_path / "b.fmu"]
    for out in outs:
        package.package_fmi3("WinchMotor", binary, folder, out, sources)
    assert outs[0].read_bytes() == outs[1].read_bytes()
    # the build packed the same set: the core, the FMI 3.0 layer, the unit, no kc_api.c
    assert packed_sources == sorted([*(p.name for p in sources), "buildDescription.xml"])


def test_fmpy_compile_rebuilds_the_unit_from_its_sources(
    fmu3_paths: dict[str, Path], tmp_path: Path
) -> None:
    """sources/ and its buildDescription.xml alone rebuild a working FMI 3.0 binary."""
    copy = fmpy_compiled_copy(fmu3_paths["WinchMotor"], tmp_path)
    start_values, signal = OPEN_LOOP["WinchMotor"]
    runs = [
        simulate_fmu(str(path), stop_time=1.0, start_values=start_values, input=signal)
        for path in (fmu3_paths["WinchMotor"], copy)
    ]
    # another compiler invocation (flags differ) may reorder floating point: 1e-12 relative
    for column in runs[0].dtype.names:
        np.testing.assert_allclose(runs[0][column], runs[1][column], rtol=1e-12)

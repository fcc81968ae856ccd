"""Standard conformance of the plant FMUs: validators (also of their FMI 3.0
builds), value-reference tables, sources, state save/restore, declared dependencies,
time handling, rebuild."""

from __future__ import annotations

import re
import subprocess
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from support.fmu_harness import LoadedFmu
from support.tools import fmpy_compiled_copy, interpreter_tool

from orchestrator.dive.block_fmus import BLOCKS
from orchestrator.kite.fmus import MODELS_DIR, SHARED_SOURCES, UNITS, unit_sources
from orchestrator.kite.fmus import fmu_paths as unit_fmu_paths

UNIT_NAMES = list(UNITS)
#: the plant's FMUs, the dive's block FMUs and the plant's FMI 3.0 builds ("fmi3/<Id>"):
#: the standard checks apply to all of them
FMI3_FMUS = [f"fmi3/{name}" for name in UNIT_NAMES]
ALL_FMUS = [*UNIT_NAMES, *BLOCKS, *FMI3_FMUS]

# Operating points away from zero so that every declared dependency shows up
# numerically (e.g. T*reel_speed does not move with T while reel_speed = 0).
KITE_POINT = {
    "reel_speed": -2.0,
    "reel_acceleration": 0.3,
    "u_alpha": 0.5,
    "wind_x": 10.0,
    "wind_y": 1.0,
    "wind_z": 0.5,
}
OPERATING_POINT: dict[str, dict[str, float | int]] = {
    "WinchMotor": {"speed_start": -2.0, "tension": 900.0, "u_e": 120.0},
    "KitePlant": KITE_POINT,
    "DrydenWind": {"intensity_factor": 0.1, "seed": 7},
    # off the plane (phi, dphi != 0) and rolled, so that every term of the 3-D balance counts
    "KitePlant3D": {**KITE_POINT, "phi_start": 0.2, "dphi_start": 0.01, "roll_angle": 0.1},
}


def _xml_path(name: str) -> Path:
    return MODELS_DIR / UNITS[name] / "modelDescription.xml"


@pytest.fixture(scope="module")
def all_fmu_paths(fmu_paths: dict[str, Path], block_fmu_paths: dict[str, Path]) -> dict[str, Path]:
    fmi3 = unit_fmu_paths(fmu_paths["KitePlant"].parent, version=3)
    return {**fmu_paths, **block_fmu_paths, **{f"fmi3/{n}": p for n, p in fmi3.items()}}


@pytest.mark.parametrize("name", ALL_FMUS)
def test_fmpy_validate_finds_no_problem(all_fmu_paths: dict[str, Path], name: str) -> None:
    problems = validate_fmu(str(all_fmu_paths[name]))
    assert problems == [], problems


@pytest.mark.parametrize("name", ALL_FMUS)
def test_fmutool_check_passes(all_fmu_paths: dict[str, Path], name: str) -> None:
    fmutool = interpreter_tool("fmutool", "fmu-manipulation-toolbox")
    result = subprocess.run(
        [str(fmutool), "-input", str(all_fmu_paths[name]), "-check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    version = "3.0" if name in FMI3_FMUS else "2.0"
    assert f"compliant with FMI-{version}" in output, output
    assert "No semantic error" in output, output
    assert "ERROR" not in output.replace("logStatusError", ""), output


def _value_reference_header(name: str) -> str:
    """A unit's ``<folder>_vr.h`` with the value-reference headers it includes (its own
    folder's or a shared one's, e.g. KitePlant3D's includes KitePlant's)."""
    text = (MODELS_DIR / UNITS[name] / f"{UNITS[name]}_vr.h").read_text()
    shared = {Path(f).name: MODELS_DIR / f for f in SHARED_SOURCES.get(name, ())}
    for included in re.findall(r'#include "(\w+_vr\.h)"', text):
        text += shared[included].read_text()
    return text


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_value_reference_enum_matches_model_description(name: str) -> None:
    header = _value_reference_header(name)
    enum = {m.group(1): int(m.group(2)) for m in re.finditer(r"\bVR_(\w+)\s*=\s*(\d+)", header)}
    md = read_model_description(str(_xml_path(name)), validate=False)
    xml = {v.name: v.valueReference for v in md.modelVariables}
    assert enum == xml
    # value references are 0..n-1 in ModelVariables order (the glue relies on it)
    assert [v.valueReference for v in md.modelVariables] == list(range(len(xml)))


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_source_files_list_every_c_file(fmu_paths: dict[str, Path], name: str) -> None:
    md = read_model_description(str(_xml_path(name)), validate=False)
    listed = sorted(md.buildConfigurations[0].sourceFileSets[0].sourceFiles)
    on_disk = sorted(
        p.name
        for p in [*(MODELS_DIR / "common").glob("*.c"), *unit_sources(name)]
        if p.suffix == ".c"
    )
    assert listed == on_disk
    with zipfile.ZipFile(fmu_paths[name]) as archive:
        packed = {n.split("/", 1)[1] for n in archive.namelist() if n.startswith("sources/")}
    assert set(listed) <= packed


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_sources_hold_the_glue_the_unit_and_its_shared_files(
    fmu_paths: dict[str, Path], name: str
) -> None:
    """sources/ is exactly models/common's .c and .h, the unit's folder's and its
    SHARED_SOURCES: what models/CMakeLists.txt builds a unit from is what
    orchestrator.kite.fmus says it is."""
    glue = [p for p in (MODELS_DIR / "common").iterdir() if p.suffix in {".c", ".h"}]
    expected = {p.name for p in [*glue, *unit_sources(name)]}
    with zipfile.ZipFile(fmu_paths[name]) as archive:
        packed = {n.split("/", 1)[1] for n in archive.namelist() if n.startswith("sources/")}
    assert packed == expected


def _outputs(md) -> list:  # noqa: ANN001
    return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


def _read_outputs(fmu: LoadedFmu) -> np.ndarray:
    return np.array([float(x) for x in fmu.get(*[v.name for v in _outputs(fmu.model_description)])])


def _outputs_after_each_step(fmu: LoadedFmu, steps: int = 50) -> list[np.ndarray]:
    """The outputs after each of ``steps`` further steps of 10 ms."""
    rows = []
    for _ in range(steps):
        fmu.step(0.01)
        rows.append(_read_outputs(fmu))
    return rows


@contextmanager
def _started(fmu_paths: dict[str, Path], name: str) -> Iterator[LoadedFmu]:
    """The unit ``name`` loaded and initialised at its operating point, freed on exit."""
    with LoadedFmu(fmu_paths[name]) as fmu:
        point = OPERATING_POINT[name]
        parameters = {k: v for k, v in point.items() if fmu.variables[k].causality == "parameter"}
        fmu.initialize(**parameters)
        fmu.set(**{k: v for k, v in point.items() if fmu.variables[k].causality == "input"})
        yield fmu


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_state_save_restore_and_serialisation_reproduce_outputs(
    fmu_paths: dict[str, Path], name: str
) -> None:
    with _started(fmu_paths, name) as fmu:
        for _ in range(50):
            fmu.step(0.01)
        t1 = fmu.time
        state = fmu.slave.getFMUstate()
        serialized = fmu.slave.serializeFMUstate(state)
        first = _outputs_after_each_step(fmu)
        fmu.slave.setFMUstate(state)
        fmu.time = t1
        second = _outputs_after_each_step(fmu)
        fmu.slave.freeFMUstate(state)
        # bit-identical: the same arithmetic on the same restored bytes
        assert np.array_equal(np.array(first), np.array(second))

    with LoadedFmu(fmu_paths[name], instance_name="restored") as other:
        other.initialize()  # default parameters: the state carries the operating point's
        restored = other.slave.deSerializeFMUstate(serialized)
        other.slave.setFMUstate(restored)
        other.time = t1
        third = _outputs_after_each_step(other)
        other.slave.freeFMUstate(restored)
        assert np.array_equal(np.array(first), np.array(third))


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_declared_output_dependencies_are_exact(fmu_paths: dict[str, Path], name: str) -> None:
    with _started(fmu_paths, name) as fmu:
        md = fmu.model_description
        fmu.step(0.01)
        inputs = [v for v in md.modelVariables if v.causality == "input"]
        outputs = _outputs(md)
        # Boolean outputs (KitePlant.tether_slack = tension <= 0) do not flip under a small
        # nudge; the unit's own tests check them against the Real output they derive from
        declared = {
            unknown.variable.name: {dep.name for dep in (unknown.dependencies or [])}
            for unknown in md.outputs
            if unknown.variable.type == "Real"
        }
        base = _read_outputs(fmu)
        observed: dict[str, set[str]] = {v.name: set() for v in outputs}
        for var in inputs:
            (value,) = fmu.get(var.name)
            fmu.set(**{var.name: value + 0.05 + 0.01 * abs(value)})
            moved = _read_outputs(fmu)
            fmu.set(**{var.name: value})
            for out, a, b in zip(outputs, base, moved, strict=True):
                if a != b:
                    observed[out.name].add(var.name)
            # no doStep happened: outputs without feedthrough must not move
        assert observed == declared


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_wrong_communication_point_is_rejected_with_both_times(
    fmu_paths: dict[str, Path], name: str
) -> None:
    with LoadedFmu(fmu_paths[name]) as fmu:
        fmu.initialize()
        fmu.step(0.01)
        with pytest.raises(FMICallException):
            fmu.slave.doStep(currentCommunicationPoint=0.5, communicationStepSize=0.01)
        assert "expected currentCommunicationPoint = 0.01" in fmu.errors()
        assert "but was 0.5" in fmu.errors()


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_unbounded_work_per_call_is_rejected(fmu_paths: dict[str, Path], name: str) -> None:
    with LoadedFmu(fmu_paths[name]) as fmu:
        fmu.initialize()
        with pytest.raises(FMICallException):
            fmu.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e6)
        assert "sub-steps" in fmu.errors()


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_calls_out_of_order_are_rejected_and_named(fmu_paths: dict[str, Path], name: str) -> None:
    with LoadedFmu(fmu_paths[name]) as fmu:
        with pytest.raises(FMICallException):
            fmu.slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
        assert "fmi2DoStep: not allowed in state instantiated" in fmu.errors()
        fmu.slave.reset()
        fmu.initialize()
        first_parameter = next(
            v
            for v in fmu.model_description.modelVariables
            if v.causality == "parameter" and v.type == "Real"
        )
        with pytest.raises(FMICallException):
            fmu.set(**{first_parameter.name: 1.0})
        assert f"parameter {first_parameter.name} can only be set before" in fmu.errors()


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_nan_input_is_rejected_and_named(fmu_paths: dict[str, Path], name: str) -> None:
    with LoadedFmu(fmu_paths[name]) as fmu:
        fmu.initialize()
        real_input = next(v for v in fmu.model_description.modelVariables if v.causality == "input")
        with pytest.raises(FMICallException):
            fmu.set(**{real_input.name: float("nan")})
        assert f"{real_input.name} = nan is not a finite number" in fmu.errors()


@pytest.mark.parametrize("name", UNIT_NAMES)
def test_variable_communication_steps_land_on_the_master_time(
    fmu_paths: dict[str, Path], name: str
) -> None:
    """Steps that are not multiples of the solver step end exactly where asked."""
    with _started(fmu_paths, name) as fmu:
        for h in (0.0037, 0.01, 1.0 / 3.0, 0.0005, 0.25):
            fmu.step(h)
        last = fmu.slave.getRealStatus(2)  # fmi2LastSuccessfulTime
        assert last == pytest.approx(fmu.time, abs=1e-9)  # the glue's 1 ns resolution


def test_fmpy_compile_rebuilds_an_identical_unit(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """The sources/ folder alone rebuilds a working binary (fmpy compile)."""
    copy = fmpy_compiled_copy(fmu_paths["WinchMotor"], tmp_path)
    runs = []
    for path in (fmu_paths["WinchMotor"], copy):
        with LoadedFmu(path) as fmu:
            fmu.initialize(speed_start=-1.0)
            fmu.set(tension=800.0, u_e=150.0)
            for _ in range(100):
                fmu.step(0.01)
            runs.append(_read_outputs(fmu))
    # another compiler invocation (flags differ) may reorder floating point: 1e-12 relative
    np.testing.assert_allclose(runs[0], runs[1], rtol=1e-12)

"""Regression tests for the FMU bugs found by fuzzing (tests/fmus/test_fuzz_fmus.py,
bench/fuzz_fmus.py) and by reading the glue while writing it.

Calls that used to hang run in the fuzz worker, under a per-call timeout, so
that a regression fails the test instead of blocking the CI run.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
from fmpy.fmi1 import FMICallException
from support.fmu_fuzz import FuzzWorker, ModelInfo, check_case
from support.fmu_harness import LoadedFmu

from orchestrator.kite.fmus import UNITS

INSTANTIATE = [
    "instantiate",
    {"guid": "ok", "name": "ok", "type": 1, "resource": "ok", "callbacks": "ok", "logging": False},
]
SETUP = [
    "setup_experiment",
    {"tol_defined": False, "tol": 0.0, "start": 0.0, "stop_defined": False, "stop": 0.0},
]
STEP = ["do_step", {"ccp": ["now", 0.0], "h": 0.01, "no_set": False}]


def _run(path: Path, ops: list[list[Any]]) -> list[dict[str, Any]]:
    """Run a call program in the worker; fail on crash, hang or a broken property."""
    case = {"ops": ops}
    with FuzzWorker(path, call_timeout=10.0) as worker:
        result = worker.run(case)
    problems = check_case(ModelInfo.from_fmu(path), case, result)
    assert not problems, "\n".join(problems)
    return result.records


def _status(records: list[dict[str, Any]], op_index: int, function: str) -> tuple[int, str]:
    record = next(r for r in records if r["k"] == op_index and r["f"] == function)
    return record["s"], "\n".join(text for _, text in record["m"])


@pytest.mark.parametrize("name", list(UNITS))
def test_state_saved_after_an_early_error_does_not_resume_as_initialised(
    fmu_paths: dict[str, Path], name: str
) -> None:
    """Before: a state saved in the error mode always resumed as 'stepComplete', even when
    the error struck before initialisation ended; DrydenWind then stepped an unseeded
    (all-zero) random generator and its Marsaglia loop never returned."""
    ops = [
        INSTANTIATE,
        SETUP,
        ["enter_init", {}],
        # unknown value reference: rejected, the instance is in the error mode
        ["set", {"type": "Real", "vrs": [2**31], "values": [1.0], "null": False}],
        ["get_state", {"slot": 0, "null": False}],
        ["reset", {}],
        SETUP,
        ["enter_init", {}],
        ["exit_init", {}],
        ["set_state", {"slot": 0}],  # 9
        ["exit_init", {}],  # 10: the restored instance is initialising ...
        STEP,  # 11: ... and steps once initialised
        ["set_state", {"slot": 0}],  # 12
        STEP,  # 13: rejected (it hung in DrydenWind), not stepped from unprepared data
        ["free_state", {"slot": 0}],
        ["free", {}],
    ]
    records = _run(fmu_paths[name], ops)
    assert _status(records, 9, "fmi2SetFMUstate")[0] == 0
    assert _status(records, 10, "fmi2ExitInitializationMode")[0] == 0
    assert _status(records, 11, "fmi2DoStep")[0] == 0
    assert _status(records, 12, "fmi2SetFMUstate")[0] == 0
    status, message = _status(records, 13, "fmi2DoStep")
    assert status == 3 and "not allowed in state initializationMode" in message


@pytest.mark.parametrize("name", list(UNITS))
@pytest.mark.parametrize(
    "corruption",
    [
        [["flip", 1.0, 0]],  # last byte of the model data
        [["flip", 0.5, 3]],  # middle of the model data
        [["abs_byte", 84, 7]],  # in the clock (outputs_stale; the header is 80 bytes)
        [["abs_byte", 70, 1]],  # in the header, after the GUID's terminating NUL
        [["zero", 0.9, 100]],  # a zeroed run of bytes
    ],
)
def test_corrupted_serialised_state_is_rejected(
    fmu_paths: dict[str, Path], name: str, corruption: list[list[Any]]
) -> None:
    """Before: only the header's magic, size and GUID string were checked, so corrupted
    model data became the state (found by fuzzing; the all-zero random generator of a
    DrydenWind state then hung fmi2DoStep)."""
    ops = [
        INSTANTIATE,
        SETUP,
        ["enter_init", {}],
        ["exit_init", {}],
        STEP,
        ["get_state", {"slot": 0, "null": False}],
        ["serialize", {"slot": 0, "size_delta": 0}],
        ["deserialize", {"source": 0, "slot": 1, "corrupt": corruption}],  # 7
        ["deserialize", {"source": 0, "slot": 1, "corrupt": []}],  # 8: the intact bytes
        ["set_state", {"slot": 1}],
        STEP,  # 10
        ["free_state", {"slot": 0}],
        ["free_state", {"slot": 1}],
        ["free", {}],
    ]
    records = _run(fmu_paths[name], ops)
    corrupted = next(r for r in records if r["k"] == 7)
    assert corrupted["changed"]  # the corruption did change the bytes
    status, message = _status(records, 7, "fmi2DeSerializeFMUstate")
    assert status == 3
    assert "corrupted (checksum mismatch)" in message or "does not belong" in message, message
    assert _status(records, 8, "fmi2DeSerializeFMUstate")[0] == 0
    assert _status(records, 10, "fmi2DoStep")[0] == 0


@pytest.mark.parametrize("special", ["/dev/zero", "@fifo", "@dir", "/dev/null"])
def test_polar_file_that_is_not_a_regular_file_is_rejected(
    fmu_paths: dict[str, Path], special: str
) -> None:
    """Before: /dev/zero was read for ever and a FIFO blocked fopen (both hung
    fmi2ExitInitializationMode)."""
    path = fmu_paths["KitePlant"]
    polar_vr = next(v.vr for v in ModelInfo.from_fmu(path).variables if v.name == "polar_file")
    ops = [
        INSTANTIATE,
        SETUP,
        ["set", {"type": "String", "vrs": [polar_vr], "values": [special], "null": False}],
        ["enter_init", {}],
        ["exit_init", {}],  # 4
        ["free", {}],
    ]
    records = _run(path, ops)
    status, message = _status(records, 4, "fmi2ExitInitializationMode")
    assert status == 3
    assert "polar_file" in message and "not a regular file" in message, message


def _expect_output_error(fmu: LoadedFmu, output: str, *fragments: str) -> None:
    """Reading ``output`` fails with a message naming a non-finite output (the
    first one in value-reference order) and the given input values."""
    with pytest.raises(FMICallException):
        fmu.get(output)
    errors = fmu.errors()
    named = re.search(r"output (\w+) = (-?inf|-?nan) is not finite", errors)
    assert named is not None, errors
    assert fmu.variables[named.group(1)].causality == "output"
    for fragment in fragments:
        assert fragment in errors, errors


def test_overflowing_winch_output_is_an_error_naming_it(fmu_paths: dict[str, Path]) -> None:
    """Before: fmi2GetReal answered fmi2OK with reel_acceleration = inf."""
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize(drum_radius=100.0)
        fmu.set(tension=1e308)  # T r_d overflows
        _expect_output_error(fmu, "reel_acceleration", "tension = 1e+308")


def test_overflowing_kite_output_is_an_error_naming_it(fmu_paths: dict[str, Path]) -> None:
    """Before: airspeed, lift, drag = inf and tension = NaN after fmi2OK."""
    with LoadedFmu(fmu_paths["KitePlant"]) as fmu:
        fmu.initialize()
        fmu.set(wind_x=1e154)  # 0.5 rho A C_l |W_e|^2 overflows
        _expect_output_error(fmu, "lift", "wind_x = 1e+154")


def test_overflowing_wind_output_is_an_error_naming_it(fmu_paths: dict[str, Path]) -> None:
    """Before: turbulence_norm = inf after fmi2OK (u^2 + v^2 + w^2 overflows)."""
    with LoadedFmu(fmu_paths["DrydenWind"]) as fmu:
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.set(wind_nominal=1e200, intensity_factor=1.0)
        fmu.slave.enterInitializationMode()
        with pytest.raises(FMICallException):
            fmu.slave.exitInitializationMode()
        assert "output turbulence_norm = inf is not finite" in fmu.errors(), fmu.errors()


@pytest.mark.parametrize("order", ["value_then_derivative", "derivative_then_value"])
def test_input_set_after_its_derivative_is_not_lost(fmu_paths: dict[str, Path], order: str) -> None:
    """Before: the ramp started from the value the input had when its derivative was set,
    so a fmi2SetReal after fmi2SetRealInputDerivatives was silently dropped."""
    tension, slope, h = 1000.0, 200.0, 0.1  # [N], [N/s], [s]
    with LoadedFmu(fmu_paths["WinchMotor"]) as fmu:
        fmu.initialize()
        vr = fmu.vr("tension")
        if order == "value_then_derivative":
            fmu.set(tension=tension)
            fmu.slave.setRealInputDerivatives([vr], [1], [slope])
        else:
            fmu.slave.setRealInputDerivatives([vr], [1], [slope])
            fmu.set(tension=tension)
        fmu.step(h)
        omega, kept = fmu.get("omega", "tension")
    # J domega/dt = r_d (T + slope t) - k_m u_e with the defaults r_d = 0.3, J = 2.25, u_e = 0;
    # omega is quadratic in t, which RK4 integrates exactly (up to rounding)
    expected = 0.3 * (tension * h + 0.5 * slope * h * h) / 2.25
    assert math.isclose(omega, expected, rel_tol=1e-12), (omega, expected)
    assert kept == tension  # the value set stays the input after the step

"""FMUs with variables of every FMI type, the FMI calling sequence, capability flags, FMI 3.0
(issue 13), each compared with ``fmpy.simulate_fmu`` to the last bit.

The FMUs are ours, built at test time: ``tests/support/typed_fmu.c`` (FMI 2.0: inputs,
a parameter and outputs of each of Real, Integer, Boolean, String, Enumeration; exact
formulas in its header comment), its variants that take values only from
``fmi2SetupExperiment`` on and that cannot handle variable steps, and the pythonfmu3
FMUs of ``tests/support/fmi3_test_fmus.py`` (FMI 3.0). The numbers in the tests' names
are the cases of the issue. Sampling: fmpy samples right after each doStep, kitecosim
after each point solve; with the inputs held (unconnected), the same values, feedthrough
outputs included (``tests/support/fmpy_parity.py``). Parity runs use the power-of-two
step 0.125 s, at which fmpy's t_0 + k*h and kitecosim's integer-nanosecond times are the
same doubles; the time test uses 0.1 s, at which they are not.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import fmi3_test_fmus, typed_fmu
from support.fmpy_parity import (
    STEP,
    assert_parity,
    column_kinds,
    fmpy_run,
    kitecosim_run,
    run_scenario,
    write_scenario,
)

from orchestrator.cosim.master import Master
from orchestrator.cosim.results import read_results
from orchestrator.cosim.scenario import load_scenario
from orchestrator.errors import KitecosimError, ScenarioError, UnitError

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

STOP = 1.0  # [s]: 8 steps of STEP
K = np.arange(int(STOP / STEP) + 1)  # the communication points' counter
TIMES = K * STEP  # exact (power-of-two step)
#: values of the parameters and inputs of each type but Enumeration (case 4 has those), none
#: the FMU's start value
VALUES: dict[str, object] = {
    "gain": 3.0,
    "int_offset": 7,
    "invert": False,
    "label": "lab",
    "real_in": -0.5,
    "int_in": 11,
    "bool_in": True,
    "str_in": "x",
}
#: VALUES and Enumeration ones
ALL_VALUES: dict[str, object] = {**VALUES, "enum_param": 3, "enum_in": 2}
#: ALL_VALUES and the FMI 3 typed FMU's UInt64 parameter
FMI3_VALUES: dict[str, object] = {**ALL_VALUES, "uint_param": 2**41}
#: the kind kitecosim gives each FMI 2 type's column
KINDS = {"Real": "f", "Integer": "i", "Enumeration": "i", "Boolean": "b", "String": "str"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Every FMU of these tests, built once (C: ~0.2 s each, pythonfmu3: ~0.03 s each)."""
    dest = tmp_path_factory.mktemp("typed_fmus")
    return {
        "typed": typed_fmu.build(dest, "TypedUnit"),
        "init_only": typed_fmu.build(dest, "InitOnlyUnit", init_mode_only=True),
        "fixed_step": typed_fmu.build(dest, "FixedStepUnit", variable_step=False),
        "fmi1": typed_fmu.write_fmi1_fmu(dest),
        "me_only": fmi3_test_fmus.write_model_exchange_only(dest),
        **fmi3_test_fmus.build_all(dest),
    }


def expected_typed(values: dict[str, object], k: np.ndarray, t: np.ndarray) -> dict[str, list]:
    """The typed FMU's outputs at points ``k`` (times ``t`` [s]) with parameters and inputs
    ``values``, by hand (typed_fmu.c's header comment; no rounding but real_out's)."""
    v: dict = {name: var.start for name, var in typed_fmu.BY_NAME.items()} | values
    return {
        "real_out": list(v["real_in"] * v["gain"] + t),
        "int_out": [v["int_in"] + v["int_offset"] + i for i in k],
        "bool_out": [(bool(v["bool_in"]) != bool(v["invert"])) != bool(i % 2) for i in k],
        "enum_out": [1 + (v["enum_param"] - 1 + v["enum_in"] - 1 + i) % 3 for i in k],
        "str_out": [f"{v['label']}:{v['str_in']}:{i}" for i in k],
        "counter": list(k),
    }


def assert_typed_values(data: pd.DataFrame, values: dict[str, object], unit: str = "u") -> None:
    """The recorded outputs of the typed FMU ``unit`` are the hand-derived ones."""
    times = data["time"].to_numpy()
    for name, want in expected_typed(values, K[: len(times)], times).items():
        assert list(data[f"{unit}.{name}"]) == want, name


# ------------------------------------------------------------------ the test material


@pytest.mark.parametrize("fmu", ["typed", "init_only", "fixed_step", "TypedFmu3"])
def test_the_typed_fmus_give_the_hand_values_under_fmpy(fmus: dict[str, Path], fmu: str) -> None:
    """The reference itself: fmpy.simulate_fmu of each typed FMU (FMI 2 and its variants,
    FMI 3) gives the hand-derived outputs, with the values set and with the defaults."""
    values = ALL_VALUES if fmu != "TypedFmu3" else FMI3_VALUES
    for given in (values, {}):
        reference = fmpy_run(fmus[fmu], STOP, start_values=given)
        np.testing.assert_array_equal(reference["time"], TIMES)
        for name, want in expected_typed(given, K, TIMES).items():
            assert list(reference[name]) == want, (fmu, name, given)


def test_the_fmi3_request_fmu_terminates_and_gives_nan_under_fmpy(fmus: dict[str, Path]) -> None:
    """fmpy stops after the step that asks to terminate (its end, 0.5 s, sampled), and
    records y = NaN from the point after 3 steps on."""
    ended = fmpy_run(fmus["RequestsFmu3"], STOP, start_values={"terminate_after": 4})
    np.testing.assert_array_equal(ended["time"], TIMES[:5])
    np.testing.assert_array_equal(ended["counter"], K[:5])
    bad = fmpy_run(fmus["RequestsFmu3"], STOP, start_values={"nan_after": 3})
    np.testing.assert_array_equal(bad["y"], np.where(K < 3, K, np.nan))


# ------------------------------------------------------------------ (2) every type recorded


def test_2_record_all_keeps_every_type_with_its_dtype_as_fmpy(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """``record = "all"``: every output of every type, float64 / int64 / bool / Python str
    columns, equal to fmpy's run with the same start values and to the hand values."""
    result = kitecosim_run(tmp_path, fmus["typed"], STOP, parameters=VALUES)
    assert result.status == "completed", result.reason
    assert_parity(result.data, fmpy_run(fmus["typed"], STOP, start_values=VALUES))
    kinds = column_kinds(result.data)
    for name in typed_fmu.OUTPUTS:
        assert kinds[f"u.{name}"] == KINDS[typed_fmu.BY_NAME[name].type], name
    assert_typed_values(result.data, VALUES)


@pytest.mark.parametrize("parquet", [False, True], ids=["csv", "parquet"])
def test_2_every_type_is_written_and_read_back_with_its_dtype(
    fmus: dict[str, Path], tmp_path: Path, parquet: bool
) -> None:
    """``RunResult.write`` (CSV, or Parquet) and ``read_results``: the same columns, values
    (floats bit for bit) and kinds as the run's table."""
    result = kitecosim_run(tmp_path / "run", fmus["typed"], STOP, parameters=VALUES)
    assert result.status == "completed", result.reason
    written = result.write(tmp_path / "out", parquet=parquet)
    assert written[0].suffix == (".parquet" if parquet else ".csv")
    back = read_results(tmp_path / "out")
    assert list(back.columns) == list(result.data.columns)
    kinds = column_kinds(back)
    assert kinds == column_kinds(result.data)
    assert {name: kinds.get(f"u.{name}") for name in typed_fmu.OUTPUTS} == {
        name: KINDS[typed_fmu.BY_NAME[name].type] for name in typed_fmu.OUTPUTS
    }
    for name in result.data.columns:
        assert list(back[name]) == list(result.data[name]), name


# ------------------------------------------------------------------ (3) Enumeration outputs


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "python"])
def test_3_an_enumeration_output_asked_for_by_name_is_read_as_an_integer(
    fmus: dict[str, Path], tmp_path: Path, kernel: bool
) -> None:
    """``record.signals = ["u.enum_out"]``: read with fmi2GetInteger (not fmi2GetString),
    int64, fmpy's values."""
    path = write_scenario(tmp_path, {"u": fmus["typed"]}, STOP, record=["u.enum_out"])
    result = run_scenario(path, kernel)
    assert result.status == "completed", result.reason
    reference = fmpy_run(fmus["typed"], STOP)
    assert_parity(result.data, reference, columns=["enum_out"])
    assert list(result.data["u.enum_out"]) == expected_typed({}, K, TIMES)["enum_out"]


# ------------------------------------------------------------------ (4) Enumeration parameters


@pytest.mark.parametrize(
    "given", [{"enum_param": 3}, {"enum_param": "high", "enum_in": "low"}], ids=["int", "name"]
)
def test_4_an_enumeration_parameter_is_set_by_value_or_item_name(
    fmus: dict[str, Path], tmp_path: Path, given: dict[str, object]
) -> None:
    """enum_param = 3 or "high" (and the input enum_in = "low", its start value by name):
    set, and the run equals fmpy's with enum_param = 3, enum_in = 2."""
    result = kitecosim_run(tmp_path, fmus["typed"], STOP, parameters=given)
    assert result.status == "completed", result.reason
    by_value = {"enum_param": 3} | ({"enum_in": 2} if "enum_in" in given else {})
    assert_parity(result.data, fmpy_run(fmus["typed"], STOP, start_values=by_value))
    assert_typed_values(result.data, by_value)


@pytest.mark.parametrize("value", ["medium", 7], ids=["unknown-name", "no-item"])
def test_4_an_enumeration_value_that_is_no_item_is_refused_before_the_run(
    fmus: dict[str, Path], tmp_path: Path, value: object
) -> None:
    """enum_param = "medium" (no such item) or 7 (no item has it): a ScenarioError or
    UnitError naming the variable and the value, before the run starts."""
    path = write_scenario(
        tmp_path, {"u": fmus["typed"]}, STOP, parameters={"u": {"enum_param": value}}
    )
    with pytest.raises((ScenarioError, UnitError)) as caught:
        with Master(load_scenario(path)):
            pass
    message = str(caught.value)
    assert "enum_param" in message and str(value) in message, message
    assert "\n" not in message


# ------------------------------------------------------------------ (6) connections


def two_typed_units(tmp_path: Path, fmu: Path, connections: list[tuple[str, str]]) -> Path:
    """Units ``a`` and ``b`` of the typed FMU, ``b`` labelled "b", connected as given."""
    return write_scenario(
        tmp_path,
        {"a": fmu, "b": fmu},
        STOP,
        parameters={"b": {"label": "b"}},
        connections=connections,
    )


@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "python"])
def test_6_integer_boolean_enumeration_and_integer_to_real_connections(
    fmus: dict[str, Path], tmp_path: Path, kernel: bool
) -> None:
    """a -> b: Integer -> Integer, Boolean -> Boolean, Enumeration -> Enumeration and
    Integer -> Real. b's outputs depend on its inputs at once, so Gauss-Seidel evaluates
    b after a at every point and b sees a's outputs of the same point: b's values are
    the hand formulas with a's outputs as inputs (exact: small integers)."""
    connections = [
        ("a.int_out", "b.int_in"),
        ("a.bool_out", "b.bool_in"),
        ("a.enum_out", "b.enum_in"),
        ("a.counter", "b.real_in"),
    ]
    result = run_scenario(two_typed_units(tmp_path, fmus["typed"], connections), kernel)
    assert result.status == "completed", result.reason
    a = expected_typed({}, K, TIMES)
    for name, want in a.items():
        if name != "str_out":
            assert list(result.data[f"a.{name}"]) == want, name
    for i, k in enumerate(K):
        b = {
            "int_in": a["int_out"][i],
            "bool_in": a["bool_out"][i],
            "enum_in": a["enum_out"][i],
            "real_in": float(a["counter"][i]),
        }
        want = expected_typed(b, K[i : i + 1], TIMES[i : i + 1])
        for name in ("int_out", "bool_out", "enum_out", "real_out"):
            assert result.data[f"b.{name}"].iloc[i] == want[name][0], (name, k)
    kinds = column_kinds(result.data)
    assert [kinds[f"b.{n}"] for n in ("int_out", "bool_out", "enum_out", "real_out")] == [
        "i",
        "b",
        "i",
        "f",
    ]


def test_6_a_string_connection_carries_the_text(fmus: dict[str, Path], tmp_path: Path) -> None:
    """a.str_out -> b.str_in: b.str_out = "b:<a.str_out>:<k>" at every point."""
    path = two_typed_units(tmp_path, fmus["typed"], [("a.str_out", "b.str_in")])
    result = run_scenario(path)
    assert result.status == "completed", result.reason
    assert list(result.data["b.str_out"]) == [f"b:label:in:{k}:{k}" for k in K]


def test_6_a_real_to_boolean_connection_is_refused_at_load_naming_it(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """a.real_out -> b.bool_in: a ScenarioError naming the connection, before the run."""
    path = two_typed_units(tmp_path, fmus["typed"], [("a.real_out", "b.bool_in")])
    with pytest.raises(ScenarioError) as caught:
        with Master(load_scenario(path)):
            pass
    assert "a.real_out -> b.bool_in" in str(caught.value)


# ------------------------------------------------------------------ the calling sequence


def test_parameters_reach_an_fmu_that_forgets_values_set_before_setup_experiment(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """The init-mode-only variant forgets what was set before fmi2SetupExperiment: set in
    the right phase (after it, as fmpy and libcosim do), the values hold; the run equals
    fmpy's with the same start values, and not the defaults' run."""
    result = kitecosim_run(tmp_path, fmus["init_only"], STOP, parameters=VALUES)
    assert result.status == "completed", result.reason
    # real_out = real_in * gain + t: -0.5 * 3 + t with the values, 1.5 * 2 + t with defaults
    np.testing.assert_array_equal(result.data["u.real_out"].to_numpy(), -1.5 + TIMES)
    assert_parity(result.data, fmpy_run(fmus["init_only"], STOP, start_values=VALUES))
    assert_typed_values(result.data, VALUES)


def test_an_fmu_that_cannot_vary_its_step_is_never_given_a_halved_step(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """canHandleVariableCommunicationStepSize="false" and max_step_retries = 2: one
    RuntimeWarning naming the unit, no step retried in halves (the FMU would refuse a
    halved step with an error saying so); the step it refuses (reject_step = 4) ends the
    run with its own discard, after the rows of t = 0 .. 0.5 s."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = kitecosim_run(
            tmp_path, fmus["fixed_step"], STOP, parameters={"reject_step": 4}, retries=2
        )
    mine = [w for w in caught if issubclass(w.category, RuntimeWarning) and "'u'" in str(w.message)]
    assert len(mine) == 1, [str(w.message) for w in caught]
    assert result.status == "error"
    assert "differs from the first step" not in result.reason, result.reason
    assert "reject_step 4 reached" in result.reason, result.reason
    assert result.metadata["retried_steps"] == 0
    np.testing.assert_array_equal(result.data["time"].to_numpy(), TIMES[:5])
    np.testing.assert_array_equal(result.data["u.h_seen"].to_numpy(), [0.0] + [STEP] * 4)


@pytest.mark.parametrize("name", ["gain2", "answer"], ids=["calculated-parameter", "constant"])
def test_a_calculated_parameter_or_a_constant_is_refused_by_name_before_the_run(
    fmus: dict[str, Path], tmp_path: Path, name: str
) -> None:
    """gain2 (causality calculatedParameter) and answer (variability constant) cannot be
    set: a ScenarioError naming the key, before the run."""
    path = write_scenario(tmp_path, {"u": fmus["typed"]}, STOP, parameters={"u": {name: 1.0}})
    with pytest.raises(ScenarioError) as caught:
        with Master(load_scenario(path)):
            pass
    assert f"units.u.parameters.{name}" in str(caught.value)


@pytest.mark.parametrize("start", [0.0, 0.2])
def test_communication_times_come_from_integer_nanoseconds(
    fmus: dict[str, Path], tmp_path: Path, start: float
) -> None:
    """At step 0.1 s the FMU is given t_k = (t0_ns + k * h_ns) / 1e9 and h_k = t_{k+1} -
    t_k (libcosim's convention), bit for bit, as its outputs t_from and h_seen show; its
    time t_seen = t_k + h_k is t_{k+1} exactly (Sterbenz: t_{k+1} <= 2 t_k, the
    difference is exact). These times differ from t0 + k * h at some k."""
    step, stop = 0.1, start + 1.0
    result = kitecosim_run(tmp_path, fmus["typed"], stop, step=step, start_time=start)
    assert result.status == "completed", result.reason
    k = np.arange(11)
    t = (round(start * 1e9) + k * round(step * 1e9)) / 1e9
    assert np.any(t != start + k * step)  # the test has teeth: e.g. 3 * 0.1 != 0.3
    data = result.data
    np.testing.assert_array_equal(data["time"].to_numpy(), t)
    np.testing.assert_array_equal(data["u.t_seen"].to_numpy(), t)
    np.testing.assert_array_equal(data["u.t_from"].to_numpy(), np.concatenate([[start], t[:-1]]))
    np.testing.assert_array_equal(data["u.h_seen"].to_numpy(), np.concatenate([[0.0], np.diff(t)]))


# ------------------------------------------------------------------ (5) FMI 3.0


def test_5_an_fmi3_unit_records_every_type_as_fmpy(fmus: dict[str, Path], tmp_path: Path) -> None:
    """The pythonfmu3 typed FMU (Float64, Int32, Int64, UInt64, Boolean, String,
    Enumeration): every output recorded with its kind (the integers int64), equal to
    fmpy's FMI 3 run with the same start values."""
    result = kitecosim_run(tmp_path, fmus["TypedFmu3"], STOP, parameters=FMI3_VALUES)
    assert result.status == "completed", result.reason
    assert_parity(result.data, fmpy_run(fmus["TypedFmu3"], STOP, start_values=FMI3_VALUES))
    assert_typed_values(result.data, ALL_VALUES)
    big = [k * fmi3_test_fmus.TypedFmu3.BIG + VALUES["int_in"] for k in K]
    assert list(result.data["u.big_out"]) == big
    assert list(result.data["u.u_out"]) == [2**41 + k for k in K]


def test_5_an_fmi3_termination_request_ends_terminated_with_every_row(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """fmi3DoStep returns fmi3OK with terminateSimulation = true after 4 steps: the step is
    done, the run ends ``terminated`` at t = 0.5 s with fmpy's rows, 0.5 s included."""
    fmu, values = fmus["RequestsFmu3"], {"terminate_after": 4}
    result = kitecosim_run(tmp_path, fmu, STOP, parameters=values)
    assert result.status == "terminated", result.reason
    assert "'u'" in result.reason
    reference = fmpy_run(fmu, STOP, start_values=values)
    np.testing.assert_array_equal(reference["time"], TIMES[:5])
    assert_parity(result.data, reference)


def test_5_an_fmi3_nan_output_with_ok_is_an_error_naming_unit_and_variable(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """y reads NaN with fmi3OK from the point after 3 steps (t = 0.375 s): the run ends
    ``error`` naming unit and variable; the rows before it are fmpy's."""
    fmu, values = fmus["RequestsFmu3"], {"nan_after": 3}
    result = kitecosim_run(tmp_path, fmu, STOP, parameters=values)
    assert result.status == "error"
    assert "unit 'u'" in result.reason and "'y'" in result.reason, result.reason
    assert "nan" in result.reason, result.reason
    assert_parity(result.data, fmpy_run(fmu, STOP, start_values=values), rows=3)


ARRAY_VALUES = {"gain": [1.0, 2.0, 3.0], "u": [1.0, 1.0, 2.0]}


def test_5_fmi3_arrays_are_signals_element_by_element_as_fmpy(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """Array outputs (Float64[3], Int32[2], Boolean[2]) are recorded element by element
    (``y[1]`` ... 1-based, in the order of FMI 3's value array), each column of its kind
    and equal to fmpy's array column bit for bit; array parameters and inputs are set from
    TOML lists: y = gain * u + counter."""
    fmu = fmus["ArrayFmu3"]
    result = kitecosim_run(tmp_path, fmu, STOP, parameters=ARRAY_VALUES)
    assert result.status == "completed", result.reason
    reference = fmpy_run(fmu, STOP, start_values=ARRAY_VALUES)
    data = result.data
    for name, size, kind in (("y", 3, "f"), ("counts", 2, "i"), ("flags", 2, "b")):
        for i in range(size):
            column = data[f"u.{name}[{i + 1}]"]
            assert column.dtype.kind == kind, (name, column.dtype)
            np.testing.assert_array_equal(column.to_numpy(), reference[name][:, i])
    gain, u = ARRAY_VALUES["gain"], ARRAY_VALUES["u"]
    for i in range(3):
        assert list(data[f"u.y[{i + 1}]"]) == [gain[i] * u[i] + k for k in K]


def test_5_an_array_element_feeds_an_array_element(fmus: dict[str, Path], tmp_path: Path) -> None:
    """a.y[2] -> b.u[1]: b's first input element follows a's output (the same point, a
    feedthrough-free source read after its step), b's other elements keep the scenario's
    values (the whole array is set at every point)."""
    fmu = fmus["ArrayFmu3"]
    path = write_scenario(
        tmp_path,
        {"a": fmu, "b": fmu},
        STOP,
        parameters={"a": ARRAY_VALUES, "b": {"u": [0.0, 4.0, 5.0]}},
        connections=[("a.y[2]", "b.u[1]")],
    )
    result = run_scenario(path)
    assert result.status == "completed", result.reason
    data = result.data
    # b.y[1] = gain[1] * a.y[2] + k with b's default gain [0.5, 1, 2]
    np.testing.assert_array_equal(data["b.y[1]"].to_numpy(), 0.5 * data["a.y[2]"].to_numpy() + K)
    assert list(data["b.y[2]"]) == [1.0 * 4.0 + k for k in K]
    assert list(data["b.y[3]"]) == [2.0 * 5.0 + k for k in K]


def test_5_an_array_value_of_the_wrong_size_is_refused_before_the_run(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """gain = [1.0, 2.0] for a Float64[3]: a ScenarioError naming the key and both sizes."""
    path = write_scenario(
        tmp_path, {"u": fmus["ArrayFmu3"]}, STOP, parameters={"u": {"gain": [1.0, 2.0]}}
    )
    with pytest.raises(ScenarioError) as caught:
        Master(load_scenario(path))
    assert "units.u.parameters.gain" in str(caught.value)
    assert "3 values, got 2" in str(caught.value)


# ------------------------------------------------------------------ versions refused


@pytest.mark.parametrize(
    ("fmu", "version"), [("fmi1", "FMI 1.0"), ("me_only", "FMI 3.0")], ids=["fmi1", "fmi3-me"]
)
def test_an_fmu_kitecosim_cannot_run_is_refused_in_one_line_naming_file_and_version(
    fmus: dict[str, Path], tmp_path: Path, fmu: str, version: str
) -> None:
    """An FMI 1.0 FMU, and an FMI 3.0 FMU with only ModelExchange: one KitecosimError line
    naming the FMU file and its version, when the scenario is loaded."""
    path = write_scenario(tmp_path, {"u": fmus[fmu]}, STOP)
    with pytest.raises(KitecosimError) as caught:
        with Master(load_scenario(path)):
            pass
    message = str(caught.value)
    assert version in message and fmus[fmu].name in message, message
    assert "\n" not in message


def test_kitecosim_run_refuses_an_fmi1_fmu_in_one_line(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """The command line: exit 2 and one line on stderr naming the file and FMI 1.0."""
    path = write_scenario(tmp_path, {"u": fmus["fmi1"]}, STOP)
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "run", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "FMI 1.0" in lines[0] and "LegacyUnit.fmu" in lines[0], lines

"""Property-based fuzzing of the three plant FMUs and the three block FMUs through fmpy
(CI-sized run).

Each plant FMU gets at least ``KITECOSIM_FUZZ_CALLS`` (default 10 000) FMI calls, each
block FMU a tenth of that (the glue is the plants'; what is the blocks' own -- the
evaluation, its fmi2Discard, the algebraic step -- is hit within a few hundred calls), from
random call programs (``fmu_fuzz.cases``: random, extreme, NaN and infinite
parameters and inputs, call orders the FMI 2.0 state machine forbids, random
communication points and steps, FMU state get/set/free and (de)serialisation
of corrupted bytes, random polar files), run in a worker process so that a
crash or a hang is caught and reported with the case (hypothesis then shrinks
it).  The properties are those of ``fmu_fuzz.check_case``: no crash, no hang
(per-call timeout), valid statuses, every rejection logged naming the function
and variable, no NaN/Inf Real value after fmi2OK, and forbidden calls never
answered fmi2OK.  The seeds are fixed, so CI runs are reproducible; the long
run with fresh seeds is ``bench/fuzz_fmus.py``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import seed as hypothesis_seed
from support.fmu_fuzz import FuzzStats, FuzzWorker, ModelInfo, cases, check_case

from orchestrator.dive.block_fmus import BLOCKS
from orchestrator.kite.fmus import UNITS

MIN_CALLS = int(os.environ.get("KITECOSIM_FUZZ_CALLS", "10000"))
#: calls per FMU: the plants' full count, the blocks' a tenth (module docstring)
CALLS = {**dict.fromkeys(UNITS, MIN_CALLS), **dict.fromkeys(BLOCKS, MIN_CALLS // 10)}
# The slowest legal call is a doStep of up to 1e6 RK4 sub-steps (the glue's
# bound): about 0.6 s natively for KitePlant, a few seconds under the
# sanitizers. 30 s per call is far above that and far below "hangs for ever".
CALL_TIMEOUT = float(os.environ.get("KITECOSIM_FUZZ_CALL_TIMEOUT", "30"))
BATCH = 100  # examples per hypothesis run, each batch with its own fixed seed


def _fuzz(path: Path, min_calls: int) -> FuzzStats:
    info = ModelInfo.from_fmu(path)
    stats = FuzzStats()
    with FuzzWorker(path, call_timeout=CALL_TIMEOUT) as worker:
        batch = 0
        while stats.calls < min_calls:

            @hypothesis_seed(20240 + batch)
            @settings(
                max_examples=BATCH,
                deadline=None,
                database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
            )
            @given(case=cases(info))
            def run(case: dict[str, Any]) -> None:
                result = worker.run(case)
                problems = check_case(info, case, result)
                stats.add(result, problems, case)
                assert not problems, "\n".join(problems)

            run()
            batch += 1
    return stats


@pytest.mark.parametrize("name", list(CALLS))
def test_fuzzed_calls_never_crash_hang_or_answer_wrongly(
    fmu_paths: dict[str, Path], block_fmu_paths: dict[str, Path], name: str
) -> None:
    calls = CALLS[name]
    stats = _fuzz({**fmu_paths, **block_fmu_paths}[name], calls)
    statuses = stats.by_status()
    # the run was not vacuous: it went deep (stepping), was hostile (errors),
    # fed corrupted states and never needed a restart of the worker
    assert stats.calls >= calls
    assert stats.ok_steps >= calls // 20, stats.ok_steps
    assert statuses.get("Error", 0) >= calls // 50, statuses
    assert stats.statuses["fmi2DeSerializeFMUstate:3"] >= calls // 1000, stats.statuses
    assert stats.statuses["fmi2SetFMUstate:0"] >= calls // 1000, stats.statuses
    assert stats.crashes == 0 and stats.hangs == 0


# ---- the harness itself: a crash and a hang are caught, not suffered --------


START = [
    [
        "instantiate",
        {
            "guid": "ok",
            "name": "ok",
            "type": 1,
            "resource": "ok",
            "callbacks": "ok",
            "logging": False,
        },
    ],
    [
        "setup_experiment",
        {"tol_defined": False, "tol": 0.0, "start": 0.0, "stop_defined": False, "stop": 0.0},
    ],
    ["enter_init", {}],
    ["exit_init", {}],
]
STEP = ["do_step", {"ccp": ["now", 0.0], "h": 0.01, "no_set": False}]


def test_harness_reports_a_crash_and_restarts_the_worker(fmu_paths: dict[str, Path]) -> None:
    path = fmu_paths["WinchMotor"]
    info = ModelInfo.from_fmu(path)
    with FuzzWorker(path, call_timeout=10) as worker:
        case = {"ops": [*START, STEP, ["selftest_abort", {}], STEP, ["free", {}]]}
        result = worker.run(case)
        assert result.crashed and result.failed_op == 5
        assert result.returncode is not None and result.returncode < 0  # killed by SIGABRT
        problems = check_case(info, case, result)
        assert problems[0].startswith("CRASH") and "selftest_abort" in problems[0]
        # the next case runs in a fresh worker
        again = worker.run({"ops": [*START, STEP, ["free", {}]]})
        assert not again.crashed and worker.restarts == 2
        assert check_case(info, {"ops": [*START, STEP, ["free", {}]]}, again) == []


def test_harness_reports_a_hang_within_the_call_timeout(fmu_paths: dict[str, Path]) -> None:
    path = fmu_paths["WinchMotor"]
    info = ModelInfo.from_fmu(path)
    with FuzzWorker(path, call_timeout=1.0) as worker:
        case = {"ops": [*START, ["selftest_sleep", {"seconds": 60}], ["free", {}]]}
        result = worker.run(case)
        assert result.hung and result.failed_op == 4
        assert check_case(info, case, result)[0].startswith("HANG")


def test_properties_flag_what_they_promise(fmu_paths: dict[str, Path]) -> None:
    """The checker is not vacuous: doctored records violate each property."""
    info = ModelInfo.from_fmu(fmu_paths["WinchMotor"])
    case = {"ops": [*START, STEP, ["free", {}]]}
    with FuzzWorker(fmu_paths["WinchMotor"]) as worker:
        good = worker.run(case)
    assert check_case(info, case, good) == []
    step = next(i for i, r in enumerate(good.records) if r["f"] == "fmi2DoStep")
    get = step + 1  # the automatic fmi2GetReal of every Real after the step

    def doctored(index: int, **changes: Any) -> list[str]:
        records = [dict(r) for r in good.records]
        records[index].update(changes)
        return check_case(info, case, type(good)(records))

    assert any(
        "NON-FINITE" in p for p in doctored(get, v=[float("nan")] * len(good.records[get]["v"]))
    )
    assert any("UNLOGGED" in p for p in doctored(step, s=3, m=[]))
    assert any("UNLOGGED" in p for p in doctored(step, s=3, m=[[3, "something failed"]]))
    assert any("invalid status" in p for p in doctored(step, s=7))
    assert any("forbidden" in p for p in doctored(step, h=-1.0))
    assert any("forbidden" in p for p in doctored(step, ccp=5.0))

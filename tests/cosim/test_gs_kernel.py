"""The native fast path of the default mode (orchestrator/cosim/native/gs_kernel.c).

In the default Gauss-Seidel mode without step retries, a system of FMUs and function
units (stateless Python units whose outputs a casadi Function computes) runs whole steps
in C: extrapolation, steps, the point's schedule with the kite-winch loop solved by
Newton, records and stop tests. It must be invisible but for the speed: the kernel makes
the same calls on the same buffers as the Python path (a function unit's compiled
function is the one its Python ``evaluate`` calls), so every record, stop, error text
and loop statistic is the same; and where it cannot apply, the Python path runs.

These tests run the plant FMUs alone or with a made-up block (tests/support/
made_up_block.py); tests/cosim/test_function_unit_kernel.py tests the function units on
the kernel, tests/dive/test_dive_kernel.py the dive's blocks and whole dives.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import pytest
from support.gs_runs import FEEDBACK_CLASS, assert_same_run, plant_scenario, run_both
from support.master_paths import snapshot_and_restore

import orchestrator.cosim.native as native
from orchestrator.cosim.loops import invert_small, newton_step
from orchestrator.cosim.master import Master

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")

#: options of the made-up feedback (tests/support/made_up_block.py): pitch held near 3°
FEEDBACK = {"gain": 5.0, "alpha_set": 0.05}


# ------------------------------------------------------------------ whole runs


@needs_compiler
@pytest.mark.parametrize(
    ("u_alpha", "intensity", "function"),
    [(-3000.0, 0.1, "fmi2GetReal"), (0.5, 1.0, "fmi2DoStep")],
    ids=["in-a-loop-evaluation", "in-a-step"],
)
def test_fmu_error_inside_the_kernel_is_the_python_error(
    fmu_paths: dict[str, Path], tmp_path: Path, u_alpha: float, intensity: float, function: str
) -> None:
    """α leaves the kite's polar, under a strong pitch-down at a Newton iterate of the
    kite-winch loop (fmi2GetReal), or in a gust during a step (fmi2DoStep, at 2.01 s):
    the run ends with the Python path's error text, time and records."""
    fast, slow = run_both(plant_scenario(tmp_path, u_alpha, intensity))
    assert_same_run(fast, slow)
    assert fast.error.startswith(f"unit 'kite': {function} returned error at t = ")
    assert "outside the polar range" in fast.error and "<kite>" in fast.error
    assert len(fast.data) > 2


@needs_compiler
def test_loop_failure_inside_the_kernel_is_the_python_loop_error(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """At 7e-16 the loop converges at the start but not in a gust at 1.58 s, where two
    Jacobian refreshes leave 7 evaluations at a test of the limit 6 (measured, with the
    integer-nanosecond clock): the kernel fails there with the Python path's LoopError."""
    scenario = plant_scenario(tmp_path, 5.0, loop_max_iterations=6, loop_tolerance=7e-16)
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.status == "error" and fast.end_time > 0.5
    assert "algebraic loop through kite, winch did not converge" in fast.reason
    assert "after 7 iterations" in fast.reason


@needs_compiler
@pytest.mark.parametrize(
    "variant",
    ["inputs held", "loop torn", "every 7th point recorded"],
)
def test_other_run_settings_on_the_kernel_are_the_python_run(
    fmu_paths: dict[str, Path], tmp_path: Path, variant: str
) -> None:
    """The settings the kernel reproduces besides the dive's: no input extrapolation, a
    loop evaluated once in order (one-step delay), a sparser record (with the final point
    recorded although it is not a 7th)."""
    run: dict[str, object] = {"stop_time": 3.02}
    if variant == "inputs held":
        run["input_extrapolation"] = False
    elif variant == "loop torn":
        run["solve_loops"] = False
    scenario = plant_scenario(tmp_path, 0.5, 0.3, **run)
    if variant == "every 7th point recorded":
        scenario.record_every = 7
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.status == "completed"
    rows = len(fast.data)
    assert rows == (302 // 7 + 2 if variant == "every 7th point recorded" else 303)
    if variant == "loop torn":
        assert fast.metadata["loops"][0]["mean_evaluations"] == 0.0  # never solved


@needs_compiler
def test_stepping_api_and_snapshots_on_the_kernel(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """step() one point at a time, snapshot mid-run, go on, restore, go on again: the
    same records as run() on either path (the plant closed by a function unit)."""
    scenario = plant_scenario(tmp_path, intensity=0.3, feedback=FEEDBACK, stop_time=4.0)
    straight, python_path = run_both(scenario)
    first, second = snapshot_and_restore(scenario, 150)
    assert second.metadata["gs_kernel"] is True
    for other in (second, straight, python_path):
        assert first.data.equals(other.data)
    assert len(first.data) == 401


@needs_compiler
def test_advance_by_many_steps_is_the_same_run(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    """advance(n) does up to n steps (one kernel call): chunks of 7, then of 50, give the
    records of run(), and it says when the run is over."""
    scenario = plant_scenario(tmp_path, intensity=0.3, feedback=FEEDBACK, stop_time=4.0)
    straight, _ = run_both(scenario)
    with Master(scenario) as master:
        master.start()
        assert master.advance(7)
        assert master.result().metadata["steps_done"] == 7
        while master.advance(50):
            pass
        assert not master.advance(1)
        chunked = master.result()
    assert chunked.metadata["gs_kernel"] is True
    assert straight.data.equals(chunked.data)


@pytest.mark.parametrize(
    ("change", "why"),
    [
        (
            "retries, stateful python unit",
            "unit 'feedback' has state (state_attributes) the kernel does not save for "
            "step retries",
        ),
        ("non-real record", "recorded signals that are not Real outputs (wind.seed)"),
    ],
)
def test_where_the_kernel_does_not_apply_the_python_path_runs(
    fmu_paths: dict[str, Path],
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
    change: str,
    why: str,
) -> None:
    """The Python path runs, the result says so and why, and one log line per run says
    it too."""
    run: dict[str, object] = {"stop_time": 0.5}
    feedback_class = FEEDBACK_CLASS
    if change.startswith("retries"):
        run["max_step_retries"] = 1
        feedback_class = "support.made_up_block:StatefulFeedback"
    scenario = plant_scenario(
        tmp_path, intensity=0.3, feedback=FEEDBACK, feedback_class=feedback_class, **run
    )
    if change == "non-real record":
        scenario.record.append("wind.seed")  # an Integer parameter
    with caplog.at_level(logging.INFO, logger="orchestrator.cosim.master"):
        with Master(scenario) as master:
            result = master.run(progress=False)
    assert result.metadata["gs_kernel"] is False
    assert result.metadata["kernel"] == "python"
    assert result.metadata["kernel_fallback"] == why
    assert [r.getMessage() for r in caplog.records] == [
        f"scenario 'plant' runs on the Python path: {why}"
    ]
    assert result.error is None
    assert result.status == "completed" and len(result.data) == 51


@needs_compiler
@pytest.mark.parametrize("fail_at", [None, 1.234], ids=["whole-run", "raises-at-1.24s"])
def test_a_plain_python_unit_is_called_back_from_the_kernel(
    fmu_paths: dict[str, Path], tmp_path: Path, fail_at: float | None
) -> None:
    """A Python unit with no C (neither a function unit nor a built-in one), inside the
    kite-winch loop's inputs: called back from C, the same run to the last bit; an
    exception in its evaluation ends the run with the Python path's error."""
    options = dict(FEEDBACK) if fail_at is None else {**FEEDBACK, "fail_at": fail_at}
    scenario = plant_scenario(
        tmp_path,
        intensity=0.3,
        feedback=options,
        feedback_class="support.made_up_block:PlainFeedback",
        stop_time=3.0,
    )
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    if fail_at is None:
        assert fast.status == "completed" and len(fast.data) == 301
    else:
        assert fast.status == "error" and "made-up failure at 1.24" in fast.error


@needs_compiler
@pytest.mark.parametrize("refuse_at", [None, 1.5], ids=["no-refusal", "refused-at-1.5s"])
def test_step_retries_on_the_kernel_are_the_python_run(
    fmu_paths: dict[str, Path], tmp_path: Path, refuse_at: float | None
) -> None:
    """The default mode (step retries): the kernel saves every FMU's state before each
    step (one state object per FMU, overwritten); a step refused by a unit is rolled back
    and redone in halves on the Python path, then the kernel goes on: the same run to the
    last bit, the same retried steps."""
    options = dict(FEEDBACK) if refuse_at is None else {**FEEDBACK, "refuse_at": refuse_at}
    scenario = plant_scenario(
        tmp_path,
        intensity=0.3,
        feedback=options,
        feedback_class="support.made_up_block:PlainFeedback",
        stop_time=3.0,
        max_step_retries=2,
    )
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.metadata["retried_steps"] == slow.metadata["retried_steps"]
    assert fast.metadata["retried_steps"] == (0 if refuse_at is None else 1)
    assert fast.status == "completed" and len(fast.data) == 301


@needs_compiler
def test_the_result_names_the_kernel_that_ran(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    """On the kernel: ``kernel`` names it and there is no fallback; with the kernel
    switched off (not a fallback): ``python`` and no reason."""
    fast, slow = run_both(plant_scenario(tmp_path, intensity=0.3, stop_time=0.2))
    assert (fast.metadata["kernel"], fast.metadata["kernel_fallback"]) == ("gs_kernel", None)
    assert (slow.metadata["kernel"], slow.metadata["kernel_fallback"]) == ("python", None)


# ------------------------------------------------------------------ linear algebra


def test_invert_small_matches_lapack_and_pivots() -> None:
    """Against numpy.linalg.inv on 200 random 1x1..5x5 matrices of condition < 1e4:
    agreement to 1e-10 relative (rounding of an O(n^3) elimination times the condition
    number); a zero leading entry needs the row exchange; singular gives None."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        n = int(rng.integers(1, 6))
        a = rng.normal(size=(n, n))
        if np.linalg.cond(a) > 1e4:
            continue
        np.testing.assert_allclose(invert_small(a), np.linalg.inv(a), rtol=1e-10, atol=1e-10)
    swap = np.array([[0.0, 2.0], [3.0, 1.0]])
    np.testing.assert_allclose(invert_small(swap) @ swap, np.eye(2), atol=1e-15)
    assert invert_small(np.array([[1.0, 2.0], [2.0, 4.0]])) is None
    assert invert_small(np.zeros((3, 3))) is None
    with pytest.raises(ValueError, match="square"):
        invert_small(np.zeros((2, 3)))


def test_newton_step_is_z_minus_inverse_times_residual() -> None:
    rng = np.random.default_rng(5)
    z, r, inverse = rng.normal(size=3), rng.normal(size=3), rng.normal(size=(3, 3))
    expected = [z[i] - math.fsum(inverse[i, j] * r[j] for j in range(3)) for i in range(3)]
    np.testing.assert_allclose(newton_step(z, inverse, r), expected, rtol=0, atol=1e-15)


def test_without_the_kernel_library_the_python_path_runs(
    fmu_paths: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No kernel library (no compiler, a failed build): the run takes the Python path."""
    monkeypatch.setitem(native._loaded, str(native.SOURCE_DIR / "gs_kernel"), None)  # failed
    scenario = plant_scenario(tmp_path, intensity=0.3, feedback=FEEDBACK, stop_time=1.0)
    with Master(scenario) as master:
        result = master.run(progress=False)
    assert result.metadata["gs_kernel"] is False
    assert result.metadata["kernel_fallback"] == "the gs_kernel library could not be built"
    assert result.status == "completed" and len(result.data) == 101

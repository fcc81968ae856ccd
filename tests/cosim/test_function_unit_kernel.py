"""Function units on the Gauss-Seidel kernel: any FunctionBlock gets the native path.

The kernel calls a :class:`~orchestrator.cosim.function_unit.FunctionUnit`'s compiled
casadi function through casadi's C ABI on the unit's own arrays, and fails an evaluation
as the block defines it (a non-zero status, an output that is not finite). The block
here is made up (tests/support/made_up_block.py), not the kite's: nothing in the kernel
knows a domain. The dive's own blocks are tested in tests/dive/test_dive_kernel.py.
"""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

import numpy as np
import pytest
from support.gs_runs import assert_same_run, plant_scenario, run_both
from support.made_up_block import OUT_OF_RANGE, MadeUpFeedback, OverriddenFeedback, made_up_block

import orchestrator.cosim.native as native
from orchestrator.cosim.master import Master
from orchestrator.cosim.native.casadi_native import call_failure
from orchestrator.cosim.native.gauss_seidel import function_unit_call
from orchestrator.errors import UnitError

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")

CASADI_ABI = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int
)
#: pitch held near 3°: α moves between -3.70° (at 0.16 s) and -0.57° in the 5 s at μ = 30 %
#: (measured); the units' initialisation sees α = 5° once
FEEDBACK = {"gain": 5.0, "alpha_set": 0.05}


def native_call(unit: MadeUpFeedback) -> int:
    """Call the unit's compiled function as the kernel does, on the unit's u and y."""
    binding = unit.native_call()
    assert binding is not None
    return CASADI_ABI(binding.function)(binding.arg, binding.res, binding.iw, binding.w, 0)


def python_outputs(unit: MadeUpFeedback, u: np.ndarray) -> np.ndarray:
    """The unit's outputs on its Python path (``get_outputs``)."""
    unit.set_inputs(u)
    out = np.zeros(len(unit.outputs))
    unit.get_outputs(out)
    return out


@needs_compiler
def test_the_native_call_is_the_python_unit_and_the_block() -> None:
    """500 random (α, ṙ): the kernel's call writes into the unit's y exactly what its
    Python ``evaluate`` computes (the same compiled code on the same numbers), and what
    casadi's virtual machine computes to 1e-12 relative (the same expression graph; the
    generated C and the VM may order operations differently, at rounding level). The
    block's parameters and table reach the native call."""
    block = made_up_block(trim=(0.25, -3.0))
    unit = MadeUpFeedback("feedback", block)
    unit.set_parameters({"gain": 7.0, "alpha_set": 0.02, "u_e0": 15.0})
    unit.initialize(0.0)
    rng = np.random.default_rng(11)
    for u in np.column_stack([rng.uniform(-1.2, 1.2, 500), rng.uniform(-6, 6, 500)]):
        python = python_outputs(unit, u)
        unit.y[:] = np.nan
        assert native_call(unit) == 0
        assert np.array_equal(unit.y, python)
        reference = block.evaluate(u, unit.p, *unit.tables)
        np.testing.assert_allclose(unit.y, reference, rtol=1e-12, atol=0)
        assert unit.y[0] == pytest.approx(7.0 * (0.02 - u[0]) + 0.25, rel=1e-12)
        assert unit.y[1] == pytest.approx(15.0 - 3.0 * u[1], rel=1e-12)


@needs_compiler
def test_a_made_up_block_on_the_kernel_is_its_python_run(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """The plant closed by the made-up feedback (the loop kite-winch solved, the function
    unit evaluated at every point): every record, the end and the Newton statistics are
    identical on the kernel and the Python path; the feedback acts."""
    fast, slow = run_both(plant_scenario(tmp_path, intensity=0.3, feedback=FEEDBACK))
    assert_same_run(fast, slow)
    assert fast.status == "completed" and len(fast.data) == 501
    u_alpha = fast.data["feedback.u_alpha"]
    expected = 5.0 * (0.05 - fast.data["kite.alpha"]) + 0.5
    np.testing.assert_allclose(u_alpha, expected, rtol=1e-12)  # the law, at every point
    assert u_alpha.max() - u_alpha.min() > 0.1  # α moved: a law, not a constant


@needs_compiler
@pytest.mark.parametrize(
    ("options", "detail"),
    [
        ({"alpha_min": -0.06}, r"alpha = -0\.064\d+ rad is below alpha_min$"),
        ({"alpha_floor": -0.06}, r"output margin is not finite \(inputs alpha = -0\.064\d+, "),
    ],
    ids=["status", "not-finite"],
)
def test_a_failed_evaluation_inside_the_kernel_is_the_python_error(
    fmu_paths: dict[str, Path], tmp_path: Path, options: dict[str, float], detail: str
) -> None:
    """α passes -0.06 rad at 0.16 s: with alpha_min = -0.06 the status output turns
    :data:`OUT_OF_RANGE`, with alpha_floor = -0.06 the output ``margin`` turns NaN. The
    run ends at the same point on both paths with the same error (the block's text,
    status ``discard``), the same records and end values."""
    scenario = plant_scenario(tmp_path, intensity=0.3, feedback={**FEEDBACK, **options})
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.status == "error"
    assert fast.error.startswith("unit 'feedback': evaluate returned discard at t = ")
    assert pytest.approx(fast.end_time) == float(fast.error.split("t = ")[1].split(" s")[0])
    assert re.search(detail, fast.error), fast.error
    assert 0.1 < fast.end_time < 5.0 and len(fast.data) > 10  # mid-run, points kept


@needs_compiler
def test_a_failed_casadi_call_is_reported_as_the_python_path_reports_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A compiled function that returns non-zero (the kernel's status fmi2Error) gives
    the error the Python path raises when its own call of that function fails."""
    unit = MadeUpFeedback("feedback")
    unit.set_parameters({})
    unit.initialize(0.0)
    call = function_unit_call(unit)
    assert call is not None and call.status_index == unit.outputs.index("status")
    def failing_call() -> None:  # what the unit's bound call raises when the C returns 1
        raise call_failure("made_up_feedback")

    monkeypatch.setattr(unit, "_evaluate", failing_call)
    with pytest.raises(UnitError) as python_error:
        python_outputs(unit, np.array([0.0, 0.0]))
    assert str(call.error(3)) == str(python_error.value)
    assert "casadi function made_up_feedback failed" in str(python_error.value)


@needs_compiler
def test_the_kernels_error_for_a_status_is_the_units_own() -> None:
    """The error the kernel's side builds from the unit's u and y after a failed status
    is the one the unit raises on the same input."""
    unit = MadeUpFeedback("feedback")
    unit.set_parameters({"alpha_min": -0.1})
    unit.initialize(0.0)
    with pytest.raises(UnitError) as python_error:
        python_outputs(unit, np.array([-0.2, 1.0]))
    assert unit.y[unit.outputs.index("status")] == OUT_OF_RANGE
    call = function_unit_call(unit)
    assert call is not None
    assert str(call.error(2)) == str(python_error.value)
    assert python_error.value.status == "discard"
    assert "alpha = -0.20000000000000001 rad is below alpha_min" in str(python_error.value)


def test_a_changed_evaluate_keeps_the_python_path(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """A subclass that changes ``evaluate`` would be bypassed by the native call: it
    gets none, and the kernel calls it back (with the subclass's outputs)."""
    unit = OverriddenFeedback("feedback")
    unit.set_parameters({})
    unit.initialize(0.0)
    assert unit.native_call() is None and function_unit_call(unit) is None
    scenario = plant_scenario(
        tmp_path,
        intensity=0.3,
        feedback=FEEDBACK,
        feedback_class="support.made_up_block:OverriddenFeedback",
        stop_time=0.5,
    )
    with Master(scenario) as master:
        result = master.run(progress=False)
    assert result.metadata["gs_kernel"] is True
    expected = 0.5 * (5.0 * (0.05 - result.data["kite.alpha"]) + 0.5)
    np.testing.assert_allclose(result.data["feedback.u_alpha"], expected, rtol=1e-12)

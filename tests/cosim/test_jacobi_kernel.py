"""The native fast paths of the Jacobi mode.

With every unit an FMU, ``algorithm = "jacobi"`` steps all units in one call of
a C kernel (orchestrator/cosim/native/jacobi_kernel.c); with Python units or connection
transformations, the Gauss-Seidel kernel (gs_kernel.c) runs Jacobi's order, many steps
per call. It must be invisible but for the speed: the same FMI calls on the
same buffers as the Python path, hence bit-identical records, the same stop,
the same UnitError text for an FMU that fails inside the kernel, the same
rollback on a rejected step, and the stepping API (snapshot/restore) unchanged.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from support.gs_runs import assert_same_run, plant_scenario
from support.master_paths import run_on_both_paths, snapshot_and_restore

import orchestrator.cosim.native as native
from orchestrator.cosim.master import Master
from orchestrator.cosim.python_unit import ConstantInputs
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.paths import REPO_ROOT

SSD = REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"
JACOBI = {"algorithm": "jacobi", "solve_loops": False, "input_extrapolation": False}

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")


def plant(
    tmp_path: Path,
    u_alpha: float = 0.5,
    stop_time: float = 3.0,
    stop: list[dict[str, object]] | None = None,
    **run: object,
) -> object:
    """The 3-FMU plant .ssd alone (no Python unit), Jacobi, turbulent wind (seed 7)."""
    data = {
        "name": "kernel",
        "system": str(SSD),
        "run": {"stop_time": stop_time, "step": 0.01, **JACOBI, **run},
        "units": {
            "kite": {"parameters": {"u_alpha": u_alpha}},  # [V] start value of the open input
            "winch": {"parameters": {"u_e": 20.0}},  # [V]
            "wind": {"parameters": {"seed": 7}},
        },
        "stop": stop or [],
    }
    return parse_scenario(data, tmp_path / "kernel.toml")


def run_both(scenario: object) -> tuple[object, object]:
    """The scenario on the Jacobi kernel path and on the pure-Python Jacobi path."""
    return run_on_both_paths(scenario, "use_jacobi_kernel")


@needs_compiler
@pytest.mark.parametrize("name", ["jacobi_kernel", "gs_kernel"])
def test_kernel_sources_are_warning_free_c11(tmp_path: Path, name: str) -> None:
    """Every C source of the master's kernels (orchestrator/cosim/native) compiles as C11
    with -Wall -Wextra -Wpedantic -Werror (the runtime build drops only -Werror, so that
    a newer compiler's new warning cannot cost the fast path). The package holds no
    other C: blocks are casadi Functions, their C is generated."""
    sources = {p.stem: p for p in native.SOURCE_DIR.glob("*.c")}
    sources |= {p.stem: p for p in (REPO_ROOT / "orchestrator").rglob("*.c")}
    assert set(sources) == {"jacobi_kernel", "gs_kernel"}  # a new kernel joins the list above
    source = sources[name]
    command = [native.find_compiler(), *native.CFLAGS, "-Werror", str(source)]
    proc = subprocess.run(
        [*command, "-o", str(tmp_path / "k.so")], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # not even a note


@needs_compiler
@pytest.mark.parametrize("retries", [0, 2], ids=["no-retries", "states-saved"])
def test_kernel_and_python_jacobi_paths_are_bit_identical(
    fmu_paths: dict[str, Path], tmp_path: Path, retries: int
) -> None:
    """Every recorded value, the end values and the stop are the same to the last bit,
    with and without the state saving of step retries (the kernel saves them too).

    A stop condition that fires mid-run (tether shorter than 499.9 m) checks that the
    stop is tested on the kernel's values at the same point.
    """
    stop = [{"signal": "winch.tether_length", "below": 499.9, "status": "completed"}]
    scenario = plant(tmp_path, stop=stop, max_step_retries=retries)
    fast, slow = run_both(scenario)
    assert fast.metadata["jacobi_kernel"] is True
    assert slow.metadata["jacobi_kernel"] is False
    assert fast.status == slow.status == "completed"
    assert fast.reason == slow.reason
    assert "tether_length" in fast.reason  # ended by the stop condition, not the stop time
    assert 10 < len(fast.data) < 301  # so the stop fired after some steps, before 3 s
    assert fast.data.equals(slow.data)  # exact equality, NaN-aware, same columns and order
    assert fast.end_values == slow.end_values
    assert fast.metadata["steps_done"] == slow.metadata["steps_done"]


@needs_compiler
@pytest.mark.parametrize("retries", [0, 2], ids=["no-retries", "rollback"])
def test_fmu_error_inside_the_kernel_is_the_python_paths_unit_error(
    fmu_paths: dict[str, Path], tmp_path: Path, retries: int
) -> None:
    """A strong pitch-down drives alpha out of the kite's polar: the kite rejects
    fmi2DoStep inside the kernel. The run ends with the Python path's error text
    (unit, FMI function, status, time and the FMU's log lines) and the same records.

    With 2 retries the kernel's saved states are restored and the step redone in
    halves on the Python path: the first half passes, the second fails and is
    halved again, whose second quarter fails for good. The error is then that of
    t_k + 3h/4 (t_k: the last point reached), on both paths alike.
    """
    scenario = plant(tmp_path, u_alpha=-3000.0, stop_time=10.0, max_step_retries=retries)
    fast, slow = run_both(scenario)
    assert fast.metadata["jacobi_kernel"] is True
    assert fast.status == slow.status == "error"
    assert fast.error == slow.error
    assert fast.error.startswith("unit 'kite': fmi2DoStep returned error at t = ")
    # the FMU's log line, fetched as FmuUnit.call_error does
    assert "outside the polar range" in fast.error and "<kite>" in fast.error
    assert fast.end_time == slow.end_time > 0.0
    assert len(fast.data) > 2  # the points before the failure are kept
    assert fast.data.equals(slow.data)
    failed_at = float(re.search(r"at t = (\S+) s", fast.error).group(1))
    h = scenario.run.step
    expected = fast.end_time + (0.75 * h if retries else 0.0)
    assert failed_at == pytest.approx(expected, abs=1e-9)  # .6g in the text: 0.0975 exactly


@needs_compiler
def test_snapshot_restore_on_the_kernel_path(fmu_paths: dict[str, Path], tmp_path: Path) -> None:
    """The stepping API is unchanged: save mid-run, go on, restore, go on again: the same
    records, and the same as a run that never stopped and as the Python path."""
    scenario = plant(tmp_path, stop_time=2.0)
    straight, python_path = run_both(scenario)
    first, second = snapshot_and_restore(scenario, 80)
    assert second.metadata["jacobi_kernel"] is True
    assert first.data.equals(second.data)
    assert first.data.equals(straight.data)
    assert first.data.equals(python_path.data)
    assert len(first.data) == 201


def test_without_a_compiler_the_python_path_runs(
    fmu_paths: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No compiler: one RuntimeWarning saying so, and the Jacobi mode runs on its Python
    path (the same run as ever, only slower)."""
    with pytest.warns(RuntimeWarning, match="no C compiler found"):
        built = native.build_library("jacobi_kernel", tmp_path / "cache", "no-such-cc-kc")
    assert built is None
    assert not (tmp_path / "cache").exists()  # nothing half-built is left behind
    monkeypatch.setitem(native._loaded, str(native.SOURCE_DIR / "jacobi_kernel"), None)  # failed
    with Master(plant(tmp_path, stop_time=0.2)) as master:
        result = master.run(progress=False)
    assert result.status == "completed"
    assert result.metadata["jacobi_kernel"] is False
    assert len(result.data) == 21


# ------------------------------------ Python units: the Gauss-Seidel kernel in Jacobi's order


def with_inputs_unit(
    tmp_path: Path,
    unit_class: str = "constant",
    u_alpha: float = 0.5,
    stop: list[dict[str, object]] | None = None,
    **run: object,
) -> object:
    """The plant in Jacobi mode with its open inputs fed by a Python unit (a ``constant``,
    a table in C on the kernel, or a subclass of it, called back)."""
    data = {
        "name": "jacobi_units",
        "system": str(SSD),
        "run": {"stop_time": 3.0, "step": 0.01, **JACOBI, **run},
        "units": {"wind": {"parameters": {"seed": 7}}},
        "python_units": {
            "inputs": {
                "class": unit_class,
                "options": {"values": {"u_alpha": u_alpha, "u_e": 20.0}},
            }
        },
        "connections": [
            {"from": "inputs.u_alpha", "to": "kite.u_alpha"},
            {"from": "inputs.u_e", "to": "winch.u_e"},
        ],
        "stop": stop or [],
    }
    return parse_scenario(data, tmp_path / "jacobi_units.toml")


class CalledBack(ConstantInputs):
    """A subclass of a built-in unit: the kernel calls it back."""


@needs_compiler
@pytest.mark.parametrize("retries", [0, 2], ids=["no-retries", "states-saved"])
@pytest.mark.parametrize("unit_class", ["constant", f"{__name__}:CalledBack"])
def test_jacobi_with_a_python_unit_runs_on_the_gs_kernel_as_on_the_python_path(
    fmu_paths: dict[str, Path], tmp_path: Path, retries: int, unit_class: str
) -> None:
    """The Jacobi kernel takes FMUs only; with a Python unit the Gauss-Seidel kernel runs
    Jacobi's order (every input set at the top of the step, every output read after it):
    the same records, stop and end values as the Python path, to the last bit."""
    stop = [{"signal": "winch.tether_length", "below": 499.9, "status": "completed"}]
    scenario = with_inputs_unit(tmp_path, unit_class, stop=stop, max_step_retries=retries)
    fast, slow = run_both(scenario)
    assert fast.metadata["kernel"] == "gs_kernel" and fast.metadata["kernel_fallback"] is None
    assert slow.metadata["kernel"] == "python"
    assert_same_run(fast, slow)
    assert "tether_length" in fast.reason and 10 < len(fast.data) < 301


@needs_compiler
def test_a_refused_step_with_a_python_unit_is_retried_as_on_the_python_path(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """A called-back Python unit refuses the step at 1.5 s on the Gauss-Seidel kernel in
    Jacobi's order: every unit rolled back, the step redone in halves on the Python path,
    the outputs read after it as Jacobi reads them, then the kernel goes on; the same run
    as the Python path, one retried step. And a refusal that halving does not cure (the
    kite's alpha out of its polar): the same error and records."""
    scenario = plant_scenario(
        tmp_path,
        intensity=0.3,
        feedback={"gain": 5.0, "alpha_set": 0.05, "refuse_at": 1.5},
        feedback_class="support.made_up_block:PlainFeedback",
        stop_time=3.0,
        max_step_retries=2,
        **JACOBI,
    )
    fast, slow = run_both(scenario)
    assert fast.metadata["kernel"] == "gs_kernel"
    assert_same_run(fast, slow)
    assert fast.metadata["retried_steps"] == slow.metadata["retried_steps"] == 1
    assert fast.status == "completed" and len(fast.data) == 301
    scenario = with_inputs_unit(tmp_path, u_alpha=-3000.0, stop_time=10.0, max_step_retries=2)
    fast, slow = run_both(scenario)
    assert fast.metadata["kernel"] == "gs_kernel"
    assert fast.status == "error" and "outside the polar range" in fast.error
    assert_same_run(fast, slow)
    assert len(fast.data) > 2

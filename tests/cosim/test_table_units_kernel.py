"""The built-in Python units (constant, piecewise_linear) on the Gauss-Seidel kernel.

The kernel evaluates them as tables in time (``np.interp`` of numpy's arithmetic, in
gs_kernel.c): the shipped open-loop scenarios (three plant FMUs and a ``constant`` unit)
and a piecewise-linear schedule must give the Python path's run to the last bit; a
subclass (which may change the calls) is called back instead.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from support.gs_runs import assert_same_run, run_both

import orchestrator.cosim.native as native
from orchestrator.cosim.master import Master
from orchestrator.cosim.native.unit_callback import CallbackUnit
from orchestrator.cosim.python_unit import ConstantInputs
from orchestrator.cosim.scenario import load_scenario, parse_scenario
from orchestrator.paths import REPO_ROOT

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")

OPEN_LOOP = ["open_loop_reel_in", "open_loop_turbulence"]


class ShiftedConstant(ConstantInputs):
    """A subclass of a built-in unit: the kernel cannot know its calls."""


def without_retries(name: str, stop_time: float) -> object:
    """A shipped scenario, shortened, with ``max_step_retries = 0`` (the kernel's mode)."""
    scenario = load_scenario(REPO_ROOT / "scenarios" / f"{name}.toml")
    run = dataclasses.replace(scenario.run, max_step_retries=0, stop_time=stop_time)
    return dataclasses.replace(scenario, run=run)


def schedule_scenario(tmp_path: Path, unit_class: str = "piecewise_linear") -> object:
    """The plant driven by a piecewise-linear schedule: before its first time (held),
    segments whose ends are and are not communication points, after its last (held)."""
    data: dict[str, object] = {
        "name": "schedule",
        "system": str(REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"),
        "run": {"stop_time": 2.5, "step": 0.01, "max_step_retries": 0},
        "units": {"wind": {"parameters": {"seed": 7, "intensity_factor": 0.3}}},
        "python_units": {
            "inputs": {
                "class": unit_class,
                "options": {
                    "times": [0.105, 0.7, 1.0, 1.333, 2.0],
                    "values": {
                        "u_alpha_deg": [0.0, 20.0, 20.0, -10.0, 5.0],  # [deg] of a voltage
                        "u_e": [20.0, 21.5, 19.0, 19.0, 22.0],  # [V]
                    },
                },
            }
        },
        "connections": [
            {"from": "inputs.u_alpha", "to": "kite.u_alpha"},
            {"from": "inputs.u_e", "to": "winch.u_e"},
        ],
        "record": {
            "signals": [
                "inputs.u_alpha",
                "inputs.u_e",
                "kite.theta",
                "kite.tension",
                "winch.reel_speed",
            ]
        },
    }
    return parse_scenario(data, tmp_path / "schedule.toml")


@needs_compiler
@pytest.mark.parametrize("name", OPEN_LOOP)
def test_open_loop_scenarios_on_the_kernel_are_the_python_run(
    fmu_paths: dict[str, Path], name: str
) -> None:
    """The shipped open-loop scenario without retries: the constant unit in C, every
    record, end value and loop statistic the Python path's."""
    fast, slow = run_both(without_retries(name, 3.0))
    assert_same_run(fast, slow)
    assert fast.metadata["kernel_fallback"] is None
    assert len(fast.data) == 301


@needs_compiler
def test_piecewise_linear_schedule_on_the_kernel_is_the_python_run(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """np.interp in C: the schedule's outputs and the plant they drive, to the last bit."""
    fast, slow = run_both(schedule_scenario(tmp_path))
    assert_same_run(fast, slow)
    values = fast.data["inputs.u_e"].to_numpy()
    assert values[0] == 20.0 and values[-1] == 22.0  # held before and after the table
    assert len(set(values.tolist())) > 100  # and interpolated in between


@needs_compiler
def test_a_subclass_of_a_builtin_unit_is_called_back(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """A subclass may change the calls: not evaluated as a table but called back, the
    same run."""
    scenario = parse_scenario(
        {
            "name": "subclass",
            "system": str(REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"),
            "run": {"stop_time": 0.5, "step": 0.01, "max_step_retries": 0},
            "python_units": {
                "inputs": {
                    "class": f"{__name__}:ShiftedConstant",
                    "options": {"values": {"u_alpha": 0.0, "u_e": 20.0}},
                }
            },
            "connections": [
                {"from": "inputs.u_alpha", "to": "kite.u_alpha"},
                {"from": "inputs.u_e", "to": "winch.u_e"},
            ],
        },
        tmp_path / "subclass.toml",
    )
    with Master(scenario) as master:
        master.start()
        calls = master.algorithm._kernel.functions  # noqa: SLF001
        assert [type(c) for c in calls if c is not None] == [CallbackUnit]
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)

"""Runs on the Gauss-Seidel kernel and on the Python path, for the kernel's tests.

``run_both`` runs a scenario on both paths, ``assert_same_run`` says they gave the same
run to the last bit, ``plant_scenario`` is the three plant FMUs alone or closed by the
made-up feedback block (tests/support/made_up_block.py). Used by
tests/cosim/test_gs_kernel.py, tests/cosim/test_function_unit_kernel.py and
tests/dive/test_dive_kernel.py.
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.cosim.scenario import parse_scenario
from orchestrator.paths import REPO_ROOT
from support.master_paths import run_on_both_paths

SSD = REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"
FEEDBACK_CLASS = "support.made_up_block:MadeUpFeedback"
#: the plant's open inputs closed by the made-up feedback, and what it reads
FEEDBACK_LINKS = [
    ("kite.alpha", "feedback.alpha"),
    ("winch.reel_speed", "feedback.reel_speed"),
    ("feedback.u_alpha", "kite.u_alpha"),
    ("feedback.u_e", "winch.u_e"),
]
FEEDBACK_RECORD = ["feedback.u_alpha", "feedback.u_e"]


def run_both(scenario: object) -> tuple[object, object]:
    """The scenario on the Gauss-Seidel kernel path and on the Python path."""
    fast, slow = run_on_both_paths(scenario, "use_gs_kernel")
    assert fast.metadata["gs_kernel"] is True
    assert slow.metadata["gs_kernel"] is False
    return fast, slow


def assert_same_run(fast: object, slow: object) -> None:
    """The same run: status, reason, error text, end, every record to the last bit, the
    end values, the steps and the Newton statistics."""
    assert fast.status == slow.status
    assert fast.reason == slow.reason
    assert fast.error == slow.error
    assert fast.end_time == slow.end_time
    assert fast.data.equals(slow.data)  # exact equality, NaN-aware, same columns and order
    assert fast.end_values == slow.end_values
    assert fast.metadata["steps_done"] == slow.metadata["steps_done"]
    assert fast.metadata["loops"] == slow.metadata["loops"]  # Newton evaluations per point


def plant_scenario(
    tmp_path: Path,
    u_alpha: float = 0.5,
    intensity: float = 1.0,
    feedback: dict[str, object] | None = None,
    feedback_class: str = FEEDBACK_CLASS,
    **run: object,
) -> object:
    """The three FMUs, default mode without retries (the kernel applies), Dryden
    turbulence at ``intensity`` (seed 7), 5 s at 10 ms unless ``run`` says otherwise.

    Without ``feedback`` the open inputs are constant: u_alpha [V] and u_e = 20 V. With
    it (the unit's options) ``feedback_class`` computes them from α and the reel speed.
    """
    data: dict[str, object] = {
        "name": "plant",
        "system": str(SSD),
        "run": {"stop_time": 5.0, "step": 0.01, "max_step_retries": 0, **run},
        "units": {
            "kite": {"parameters": {"u_alpha": u_alpha}},
            "winch": {"parameters": {"u_e": 20.0}},  # [V]
            "wind": {"parameters": {"seed": 7, "intensity_factor": intensity}},
        },
    }
    if feedback is not None:
        data["python_units"] = {"feedback": {"class": feedback_class, "options": feedback}}
        data["connections"] = [{"from": a, "to": b} for a, b in FEEDBACK_LINKS]
        data["record"] = {"signals": ["kite.alpha", "winch.reel_speed", *FEEDBACK_RECORD]}
    return parse_scenario(data, tmp_path / "plant.toml")

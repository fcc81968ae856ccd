"""The native fast path of the default mode (orchestrator/cosim/native/gs_kernel.c, blocks.c).

In the default Gauss-Seidel mode without step retries, a system of FMUs and Python
units with a native twin (the dive's reference, controller and monitor) runs whole
steps in C: extrapolation, steps, the point's schedule with the kite-winch loop
solved by Newton, records and stop tests. It must be invisible but for the speed:
the native blocks compute what the Python ``evaluate`` computes to the last bit, the
kernel makes the same calls on the same buffers as the Python path, so every record,
stop, error text and loop statistic is the same; and where it cannot apply, the
Python path runs.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest
from support.master_paths import run_on_both_paths, snapshot_and_restore

import orchestrator.cosim.native as native
from orchestrator.constants import DEG
from orchestrator.cosim.loops import invert_small, newton_step
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.dive.control import (
    DiveReference,
    Reference,
    RobustnessMonitor,
    TrackingController,
)
from orchestrator.dive.scenarios import dive_scenario, dive_scenario_dict
from orchestrator.errors import UnitError
from orchestrator.kite.aero.polar import DEFAULT_POLAR
from orchestrator.paths import REPO_ROOT

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")

# an optimiser-like reference for (alpha_crit, sigma_ref) = (-2, 2) deg
OMEGA = {
    "gamma_theta_degps": -5.8,
    "mu_theta_per_s": 0.067,
    "gamma_r_mps": -0.1,
    "mu_r_mps_per_deg": -0.035,
}
REFERENCE = Reference.from_paper_units(OMEGA)
SSD = REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"
EVALUATE = ctypes.CFUNCTYPE(
    ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double)
)


def call_block(unit: object, u: np.ndarray) -> tuple[int, np.ndarray, str]:
    """Evaluate ``unit``'s native twin on the whole input vector ``u``."""
    block = unit.native_block()  # type: ignore[attr-defined]
    assert block is not None
    y = np.zeros(len(unit.outputs))  # type: ignore[attr-defined]
    u = np.ascontiguousarray(u, dtype=np.float64)
    status = EVALUATE(block.function)(
        block.block,
        u.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
        y.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
    )
    return status, y, block.message


def call_python(unit: object, u: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Evaluate ``unit`` on its Python path; (outputs, "") or (None, error detail)."""
    unit.set_inputs(u)  # type: ignore[attr-defined]
    out = np.zeros(len(unit.outputs))  # type: ignore[attr-defined]
    try:
        unit.get_outputs(out)  # type: ignore[attr-defined]
    except UnitError as exc:
        return None, exc.detail
    return out, ""


def run_both(scenario: object) -> tuple[object, object]:
    """The scenario on the Gauss-Seidel kernel path and on the Python path."""
    fast, slow = run_on_both_paths(scenario, "use_gs_kernel")
    assert fast.metadata["gs_kernel"] is True
    assert slow.metadata["gs_kernel"] is False
    return fast, slow


def assert_same_run(fast: object, slow: object) -> None:
    assert fast.status == slow.status
    assert fast.reason == slow.reason
    assert fast.error == slow.error
    assert fast.end_time == slow.end_time
    assert fast.data.equals(slow.data)  # exact equality, NaN-aware, same columns and order
    assert fast.end_values == slow.end_values
    assert fast.metadata["steps_done"] == slow.metadata["steps_done"]
    assert fast.metadata["loops"] == slow.metadata["loops"]  # Newton evaluations per point


# ------------------------------------------------------------------ blocks


@needs_compiler
def test_reference_block_is_the_python_reference_bit_for_bit() -> None:
    """θ over [-200°, 100°] crosses both bounds of ṙ_ref and the θ̇_ref bound."""
    unit = DiveReference("reference")
    unit.set_parameters({**OMEGA, "reel_speed_scale": 1.7, "theta_start_deg": 72.0})
    unit.initialize(0.0)
    rng = np.random.default_rng(1)
    thetas = np.concatenate([rng.uniform(-200, 100, 2000) * DEG, [72 * DEG, 0.0, -0.0]])
    clipped = 0
    for theta in thetas:
        status, y, _ = call_block(unit, np.array([theta]))
        python, _ = call_python(unit, np.array([theta]))
        assert status == 0
        assert np.array_equal(y, python), theta
        clipped += y[3] == 0.0
    assert 100 < clipped < len(thetas) - 100  # both the linear and the bounded branches ran


@needs_compiler
def test_monitor_block_is_the_python_monitor_bit_for_bit() -> None:
    unit = RobustnessMonitor("monitor")
    unit.set_parameters({"alpha_crit_deg": -2.5, "wind_nominal": 9.0})
    unit.initialize(0.0)
    rng = np.random.default_rng(2)
    for alpha, airspeed in zip(rng.uniform(-1, 1, 500), rng.uniform(0, 40, 500), strict=True):
        u = np.array([alpha, airspeed])
        status, y, _ = call_block(unit, u)
        assert status == 0
        assert np.array_equal(y, call_python(unit, u)[0])


def controller_inputs(rng: np.random.Generator, n: int) -> np.ndarray:
    """Kite states and winds around the dive's, with references off and on the state."""
    theta = rng.uniform(15, 89, n) * DEG
    refs = np.array([REFERENCE.evaluate(t) for t in theta])
    return np.column_stack(
        [
            theta,
            rng.uniform(-12, 2, n) * DEG,  # θ̇
            rng.uniform(380, 520, n),  # r
            rng.uniform(-6, 0.5, n),  # ṙ
            rng.uniform(-75, -50, n) * DEG,  # α0
            rng.uniform(4, 16, n),  # W_x, turbulent
            rng.uniform(-3, 3, n),
            rng.uniform(-3, 3, n),
            refs[:, 0] + rng.normal(0, 0.5 * DEG, n),
            refs[:, 1],
            refs[:, 2] + rng.normal(0, 0.3, n),
            refs[:, 3],
        ]
    )


@needs_compiler
@pytest.mark.parametrize(
    "options",
    [{}, {"u_alpha_max": 2.0, "u_e_min": -50.0, "u_e_max": 50.0, "b11_min": 0.05}],
    ids=["defaults", "limits-and-guard-active"],
)
def test_controller_block_is_the_python_control_law_bit_for_bit(
    options: dict[str, float],
) -> None:
    """3000 random states: the same five outputs to the last bit, or the same error.

    The second set of options makes the input limits and the b11 floor act often, so
    those branches are compared too; states with α beyond the polar give the error."""
    unit = TrackingController("controller")
    unit.set_parameters(options)
    unit.initialize(0.0)
    rng = np.random.default_rng(3)
    inputs = controller_inputs(rng, 3000)
    inputs[:20, 4] = rng.uniform(100, 150, 20) * DEG  # α far beyond the polar: errors
    outcomes = {"ok": 0, "error": 0, "limited": 0, "guarded": 0}
    for u in inputs:
        status, y, message = call_block(unit, u)
        python, detail = call_python(unit, u)
        if python is None:
            assert status == 1 and message == detail
            outcomes["error"] += 1
            continue
        assert status == 0
        assert np.array_equal(y, python), u
        outcomes["ok"] += 1
        outcomes["limited"] += abs(y[0]) == unit.u_alpha_max or y[1] in (unit.u_e_min, unit.u_e_max)
        outcomes["guarded"] += y[4] == 1.0
    assert outcomes["error"] >= 20 and outcomes["ok"] > 2500
    if options:
        assert outcomes["limited"] > 100 and outcomes["guarded"] > 10


def test_a_changed_evaluate_has_no_native_twin() -> None:
    """A subclass that changes evaluate would be bypassed by a twin: it gets none."""

    class Slower(TrackingController):
        def evaluate(self, time: float) -> None:
            super().evaluate(time)
            self.y[0] *= 0.5

    unit = Slower("controller")
    unit.set_parameters({})
    unit.initialize(0.0)
    assert unit.native_block() is None


# ------------------------------------------------------------------ whole runs


@needs_compiler
@pytest.mark.parametrize(
    ("intensity", "seed", "status"),
    [(0.0, 0, "completed"), (0.12, 5, "slack"), (0.45, 2, "collapsed")],
    ids=["calm", "turbulent-slack", "collapse"],
)
def test_dive_on_the_kernel_is_the_python_dive_bit_for_bit(
    fmu_paths: dict[str, Path], intensity: float, seed: int, status: str
) -> None:
    """The dive with the kite-winch loop solved at every point: every record, the end,
    the stop reason and the Newton statistics are identical on both paths."""
    scenario = dive_scenario(REFERENCE, -2 * DEG, intensity_factor=intensity, seed=seed)
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.status == status, fast.reason
    assert fast.metadata["loops"][0]["units"] == ["kite", "winch"]
    assert fast.metadata["loops"][0]["mean_evaluations"] >= 2.0  # the loop was solved


@needs_compiler
def test_controller_error_inside_the_kernel_is_the_python_error(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """The controller's polar ends at 3°: α passes it mid-dive (it starts at 1.86° and
    rises to 4.3°), the native twin fails inside the kernel with the Python text."""
    lines = DEFAULT_POLAR.read_text().splitlines()
    polar = tmp_path / "short_polar.csv"
    polar.write_text(
        "\n".join(
            line
            for line in lines
            if line.startswith(("#", "alpha")) or float(line.split(",")[0]) <= 3.0
        )
        + "\n"
    )
    scenario = dive_scenario(REFERENCE, -2 * DEG, controller={"polar_file": str(polar)})
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.status == "error"
    assert fast.error.startswith("unit 'controller': evaluate returned error at t = ")
    assert "outside the polar [-90.0, 3.0] deg of " + str(polar) in fast.error
    assert 1.0 < fast.end_time < 40.0 and len(fast.data) > 100  # mid-run, points kept


def plant_scenario(tmp_path: Path, u_alpha: float, intensity: float = 1.0, **run: object) -> object:
    """The three FMUs alone, default mode without retries (the kernel applies), a
    constant pitch input u_alpha [V] and Dryden turbulence at ``intensity``."""
    data = {
        "name": "plant",
        "system": str(SSD),
        "run": {"stop_time": 5.0, "step": 0.01, "max_step_retries": 0, **run},
        "units": {
            "kite": {"parameters": {"u_alpha": u_alpha}},
            "winch": {"parameters": {"u_e": 20.0}},  # [V]
            "wind": {"parameters": {"seed": 7, "intensity_factor": intensity}},
        },
    }
    return parse_scenario(data, tmp_path / "plant.toml")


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
    """At 1e-15 the loop converges at the start (5 evaluations) but not in a gust at
    3.04 s, where two Jacobian refreshes leave 7 evaluations at a test of the limit 6
    (measured): the kernel fails there with the Python path's LoopError."""
    scenario = plant_scenario(tmp_path, 5.0, loop_max_iterations=6, loop_tolerance=1e-15)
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
def test_stepping_api_and_snapshots_on_the_kernel(fmu_paths: dict[str, Path]) -> None:
    """step() one point at a time, snapshot mid-run, go on, restore, go on again: the
    same records as run() on either path."""
    scenario = dive_scenario(REFERENCE, -2 * DEG, intensity_factor=0.1, seed=4, stop_time=8.0)
    straight, python_path = run_both(scenario)
    first, second = snapshot_and_restore(scenario, 300)
    assert second.metadata["gs_kernel"] is True
    for other in (second, straight, python_path):
        assert first.data.equals(other.data)
    assert len(first.data) == 801


@pytest.mark.parametrize(
    "change",
    ["retries", "non-real record", "python unit without twin"],
)
def test_where_the_kernel_does_not_apply_the_python_path_runs(
    fmu_paths: dict[str, Path], change: str
) -> None:
    doc = dive_scenario_dict(REFERENCE, -2 * DEG, stop_time=0.5)
    if change == "retries":
        doc["run"]["max_step_retries"] = 1
    elif change == "non-real record":
        doc["record"]["signals"].append("wind.seed")  # an Integer parameter
    else:
        doc["python_units"]["controller"]["class"] = "orchestrator.cosim.python_unit:ConstantInputs"
        doc["python_units"]["controller"]["options"] = {"values": {"u_alpha": 0.0, "u_e": 0.0}}
        doc["connections"] = [
            c for c in doc["connections"] if not c["to"].startswith("controller.")
        ]
        doc["record"]["signals"] = [
            s for s in doc["record"]["signals"] if not s.startswith("controller.")
        ] + ["controller.u_alpha"]
    with Master(parse_scenario(doc)) as master:
        result = master.run(progress=False)
    assert result.metadata["gs_kernel"] is False
    assert result.error is None and len(result.data) >= 2
    if change != "python unit without twin":  # open loop with u_e = 0: collapses at once
        assert result.status == "completed" and len(result.data) == 51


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
    fmu_paths: dict[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    """No kernel library (no compiler, a failed build): the dive runs on the Python path."""
    monkeypatch.setitem(native._loaded, str(native.SOURCE_DIR / "gs_kernel"), None)  # failed
    scenario = dive_scenario(REFERENCE, -2 * DEG, stop_time=1.0)
    with Master(scenario) as master:
        result = master.run(progress=False)
    assert result.metadata["gs_kernel"] is False
    assert result.status == "completed" and len(result.data) == 101


@needs_compiler
def test_dives_in_parallel_threads_do_not_share_buffers(fmu_paths: dict[str, Path]) -> None:
    """The kernel runs without the GIL: two dives in two threads at once (a Dask worker
    with two threads) give exactly their runs alone. Controllers share compiled code,
    not buffers (a shared casadi work array would mix the two states)."""
    import threading

    scenarios = [
        dive_scenario(REFERENCE, -2 * DEG, intensity_factor=0.1, seed=seed, stop_time=20.0)
        for seed in (1, 2)
    ]
    alone = []
    for scenario in scenarios:
        with Master(scenario) as master:
            alone.append(master.run(progress=False))
    together: list[list[object]] = [[], []]

    def work(i: int) -> None:
        for _ in range(3):  # repeated, so that the runs overlap whatever the start order
            with Master(scenarios[i]) as master:
                together[i].append(master.run(progress=False))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(2):
        assert len(together[i]) == 3  # no thread died
        for result in together[i]:
            assert result.metadata["gs_kernel"] is True, (result.status, result.reason)
            assert result.data.equals(alone[i].data)
    assert not alone[0].data.equals(alone[1].data)  # two different gust histories

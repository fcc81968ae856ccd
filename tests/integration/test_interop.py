"""Interoperability: the plant .ssd in libcosim, and a unit made with another tool.

1. libcosim (libcosimpy, in a subprocess) runs ``systems/kite_plant/SystemStructure.ssd``
   unchanged; our master run the same way (Jacobi, loop not solved, no input
   extrapolation) reproduces every connected signal to 1e-6 relative. The
   difference between libcosim and our default mode is printed.
2. A WinchMotor written with pythonfmu (``tests/support/pythonfmu_winch.py``,
   built at test time) swapped in by one scenario line gives the C unit's results.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from orchestrator.cosim.fmu import FmuUnit
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import load_scenario
from orchestrator.paths import REPO_ROOT

SSD = REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"
INTEROP = Path(__file__).resolve().parent.parent / "support"
STEP = 0.01  # [s] communication step of the issue
STEP_NS = 10_000_000  # the same in libcosim's integer nanoseconds
STOP = 3.0  # [s] 300 steps: long enough for the tension <-> reel loop to ring down
# constant external inputs (left open in the .ssd), and a fixed turbulence seed
# so that neither side derives its own
INITIAL = {
    "kite": {"u_alpha": 0.5},  # [V]
    "winch": {"u_e": 20.0},  # [V]
    "wind": {"seed": 7},
}
LIBCOSIM_MODE = {"algorithm": "jacobi", "solve_loops": False, "input_extrapolation": False}
DEFAULT_MODE: dict[str, object] = {}  # gauss-seidel, loops solved, input extrapolation
EXTRA_SIGNALS = ["kite.theta"]  # recorded besides the connected ones (for the report)

needs_libcosim = pytest.mark.skipif(
    importlib.util.find_spec("libcosimpy") is None, reason="libcosimpy is not installed"
)


def toml_value(value: object) -> str:
    """A scalar as TOML."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def write_scenario(
    path: Path, run: dict[str, object], winch_fmu: Path | None = None, stop: float = STOP
) -> Path:
    """A scenario on the plant .ssd with the constant inputs of INITIAL."""
    lines = [
        f'name = "{path.stem}"',
        f"system = {json.dumps(str(SSD))}",
        "[run]",
        f"stop_time = {stop!r}",
        f"step = {STEP!r}",
        *(f"{k} = {toml_value(v)}" for k, v in run.items()),
    ]
    for unit, values in INITIAL.items():
        if unit == "winch" and winch_fmu is not None:
            lines += ["[units.winch]", f"fmu = {json.dumps(str(winch_fmu))}"]  # the swap
            lines.append("[units.winch.parameters]")
        else:
            lines.append(f"[units.{unit}.parameters]")
        lines += [f"{k} = {toml_value(v)}" for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


def run_ours(path: Path) -> tuple[object, list[str], Master]:
    """Run a scenario file; returns the result, the connected signals and the master."""
    with Master(load_scenario(path)) as master:
        result = master.run(progress=False)
        connected = sorted({f"{c.source_unit}.{c.source_var}" for c in master.connections})
    assert result.status == "completed", result.reason
    return result, connected, master


def scale(x: np.ndarray) -> float:
    """Magnitude of a signal over the run (relative errors of signals that cross zero)."""
    return max(float(np.max(np.abs(x))), 1e-12)


def max_relative(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| relative to the magnitude of b over the run."""
    return float(np.max(np.abs(a - b))) / scale(b)


# ---------------------------------------------------------------- libcosim


@pytest.fixture(scope="module")
def libcosim_result(
    fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, object]:
    """The .ssd run by libcosim in a subprocess (every connected output recorded)."""
    if importlib.util.find_spec("libcosimpy") is None:
        pytest.skip("libcosimpy is not installed")
    work = tmp_path_factory.mktemp("libcosim")
    _, connected, _ = run_ours(write_scenario(work / "probe.toml", LIBCOSIM_MODE, stop=STEP))
    config = {
        "ssd": str(SSD),
        "step_ns": STEP_NS,
        "steps": int(round(STOP / STEP)),
        "initial": INITIAL,
        "signals": [*connected, *EXTRA_SIGNALS],
        "out": str(work / "libcosim.json"),
    }
    (work / "config.json").write_text(json.dumps(config))
    proc = subprocess.run(
        [sys.executable, str(INTEROP / "libcosim_run.py"), str(work / "config.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, f"libcosim failed ({proc.returncode}): {proc.stderr[-2000:]}"
    out = json.loads((work / "libcosim.json").read_text())
    return {
        "time": np.array(out["time_ns"], dtype=np.int64),
        "values": {k: np.array(v) for k, v in out["values"].items()},
        "signals": connected,
    }


@needs_libcosim
def test_libcosim_runs_the_ssd_as_our_jacobi_mode(
    libcosim_result: dict[str, object], tmp_path: Path
) -> None:
    """Same .ssd, same start values, Jacobi, loop not solved: every connected signal to 1e-6.

    Both drive the same FMU binaries with the same call sequence (libcosim's
    fixed-step initialisation rounds, then set inputs / doStep / get outputs
    per step), so the agreement is in fact exact; 1e-6 of each signal's
    magnitude is the issue's bound and leaves room for a libcosim that rounds
    its time points differently.
    """
    result, connected, _ = run_ours(write_scenario(tmp_path / "jacobi.toml", LIBCOSIM_MODE))
    assert result.metadata["jacobi_kernel"]  # our Jacobi mode's native fast path, as shipped
    assert connected == libcosim_result["signals"]
    d = result.data
    # libcosim's time points are integer nanoseconds k * 10 ms
    np.testing.assert_allclose(
        d["time"].to_numpy(), libcosim_result["time"] * 1e-9, rtol=0, atol=1e-12
    )
    for signal in [*connected, *EXTRA_SIGNALS]:
        ours = d[signal].to_numpy()
        theirs = libcosim_result["values"][signal]
        assert ours.shape == theirs.shape, signal
        np.testing.assert_allclose(
            ours, theirs, rtol=1e-6, atol=1e-6 * scale(theirs), err_msg=signal
        )


@needs_libcosim
def test_difference_of_our_default_mode_to_libcosim_is_reported(
    libcosim_result: dict[str, object], tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Print, for users, how far libcosim's Jacobi run is from our other modes.

    libcosim's fixed-step algorithm passes outputs read after a step to the
    inputs of the next one: the rigid-tether loop (kite tension <-> winch
    reel acceleration) is torn with a one-step delay, which rings in the
    tension. Our default mode solves the loop at each point and ramps the
    inputs over the step.
    """
    modes = {
        "default: gauss-seidel, loop solved, extrapolation": DEFAULT_MODE,
        "gauss-seidel, loop solved, no extrapolation": {"input_extrapolation": False},
        "gauss-seidel, loop not solved, no extrapolation": {
            "solve_loops": False,
            "input_extrapolation": False,
        },
        "jacobi, loop not solved (= libcosim)": LIBCOSIM_MODE,
    }
    lc = libcosim_result["values"]
    rows = {}
    for i, (label, run) in enumerate(modes.items()):
        result, _, _ = run_ours(write_scenario(tmp_path / f"mode{i}.toml", run))
        d = result.data
        rows[label] = (
            math.degrees(float(np.max(np.abs(d["kite.theta"].to_numpy() - lc["kite.theta"])))),
            float(np.max(np.abs(d["winch.tether_length"].to_numpy() - lc["winch.tether_length"]))),
            max_relative(d["kite.tension"].to_numpy(), lc["kite.tension"]),
            max_relative(d["winch.reel_speed"].to_numpy(), lc["winch.reel_speed"]),
        )
    with capsys.disabled():
        print(f"\n  libcosim (Jacobi, loop not solved) vs our modes, {STOP:g} s, 10 ms step:")
        head = f"{'|dtheta| deg':>12s} {'|dr| m':>9s} {'tension':>9s} {'speed':>9s}"
        print(f"    {'our mode':52s} {head}")
        for label, (dth, dr, dt, dv) in rows.items():
            print(f"    {label:52s} {dth:12.2e} {dr:9.2e} {dt:9.2e} {dv:9.2e}")
    solved = rows["gauss-seidel, loop solved, no extrapolation"]
    # the one-step delay of the torn loop separates libcosim from a solved loop:
    # far above the 1e-6 parity bound, in the tension first of all
    assert solved[2] > 1e-3
    assert rows["jacobi, loop not solved (= libcosim)"][2] < 1e-6


# ---------------------------------------------------------------- pythonfmu WinchMotor


@pytest.fixture(scope="module")
def pythonfmu_winch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/support/pythonfmu_winch.py built into an FMU (in a fresh process:
    pythonfmu's builder imports the model module by its file name)."""
    if importlib.util.find_spec("pythonfmu") is None:
        pytest.skip("pythonfmu is not installed")
    dest = tmp_path_factory.mktemp("pythonfmu")
    proc = subprocess.run(
        [sys.executable, str(INTEROP / "pythonfmu_winch.py"), str(dest)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    path = dest / "WinchMotor.fmu"
    assert path.exists()
    return path


def test_pythonfmu_winch_has_the_contract_of_the_c_unit(
    fmu_paths: dict[str, Path], pythonfmu_winch: Path
) -> None:
    """Names, value references, causality, variability, units and start values."""
    c_md = read_model_description(str(fmu_paths["WinchMotor"]))
    py_md = read_model_description(str(pythonfmu_winch))  # validates (FMI 2 rules)

    def contract(md: object) -> dict[str, tuple]:
        return {
            v.name: (
                v.valueReference,
                v.causality,
                v.variability,
                v.type,
                v.unit,
                None if v.start is None else float(v.start),
            )
            for v in md.modelVariables
        }

    assert contract(py_md) == contract(c_md)
    assert py_md.generationTool.startswith("PythonFMU")


def test_pythonfmu_dependencies_still_reveal_the_tether_loop(
    fmu_paths: dict[str, Path], pythonfmu_winch: Path, tmp_path: Path
) -> None:
    """pythonfmu lists outputs without a ``dependencies`` attribute ("depends on
    every input"): the master then assumes that every winch output feeds
    through from tension and u_e. That is conservative: the kite <-> winch loop
    is found as with the C unit's exact declaration, and the evaluation order
    is the same (the extra edges are inside the same loop)."""
    unit = FmuUnit("winch", pythonfmu_winch)
    try:
        ft = unit.interface.feedthrough
        assert set(ft) == set(unit.interface.output_names)
        assert all(deps == {"tension", "u_e"} for deps in ft.values())
        assert unit.can_interpolate_inputs is False  # pythonfmu has no input derivatives
    finally:
        unit.close()
    c_unit = FmuUnit("winch", fmu_paths["WinchMotor"])
    try:
        assert c_unit.interface.feedthrough["tether_length"] == set()  # exact declaration
    finally:
        c_unit.close()
    plans = []
    for fmu in (None, pythonfmu_winch):
        path = write_scenario(tmp_path / f"plan_{fmu is None}.toml", DEFAULT_MODE, fmu, stop=STEP)
        with Master(load_scenario(path)) as master:
            plans.append(([sorted(lp.units) for lp in master.loops], master.order))
    assert plans[0] == plans[1]
    assert plans[0][0] == [["kite", "winch"]]


# rounding bound of the swap: the two units integrate the same held-input step
# exactly (closed form vs RK4, exact for a constant acceleration) and differ
# only in the order of floating-point operations (~1e-16 relative per step);
# the loop solve (finite-difference Newton to 1e-9) and 300 steps of the
# coupled plant amplify it to ~1e-12 measured. 1e-9 of each signal's
# magnitude is far below any modelling difference (ramped vs held inputs
# differ by 1e-3 to 1e-2, see the default-mode print).
SWAP_RTOL = 1e-9


@pytest.mark.parametrize(
    "mode",
    [LIBCOSIM_MODE, {"input_extrapolation": False}],
    ids=["jacobi", "gauss-seidel-solved"],
)
def test_pythonfmu_winch_swapped_in_gives_the_c_results(
    fmu_paths: dict[str, Path], pythonfmu_winch: Path, tmp_path: Path, mode: dict[str, object]
) -> None:
    """One scenario line (``[units.winch] fmu = ...``) swaps the unit; same results."""
    c_result, _, _ = run_ours(write_scenario(tmp_path / "c.toml", mode))
    py_result, _, master = run_ours(write_scenario(tmp_path / "py.toml", mode, pythonfmu_winch))
    assert Path(master.units["winch"].path) == pythonfmu_winch
    for column in c_result.data.columns:
        a, b = c_result.data[column].to_numpy(), py_result.data[column].to_numpy()
        if a.dtype == bool:
            assert (a == b).all(), column
            continue
        assert max_relative(b, a) <= SWAP_RTOL, column


def test_pythonfmu_winch_in_default_mode_differs_by_the_held_inputs(
    fmu_paths: dict[str, Path], pythonfmu_winch: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """Default mode ramps the inputs over a step (input extrapolation) for units
    that declare canInterpolateInputs: the C winch does, the pythonfmu one cannot
    (pythonfmu 0.7 does not implement fmi2SetRealInputDerivatives), so it holds
    the tension over the step. The difference is reported, and it is that of
    held vs ramped inputs: the same as the C unit with extrapolation off."""
    c_ramp, _, _ = run_ours(write_scenario(tmp_path / "c.toml", DEFAULT_MODE))
    py_held, _, _ = run_ours(write_scenario(tmp_path / "py.toml", DEFAULT_MODE, pythonfmu_winch))
    d_r = float(
        np.max(np.abs(c_ramp.data["winch.tether_length"] - py_held.data["winch.tether_length"]))
    )
    d_t = max_relative(
        py_held.data["kite.tension"].to_numpy(), c_ramp.data["kite.tension"].to_numpy()
    )
    with capsys.disabled():
        print(
            f"\n  default mode, {STOP:g} s: pythonfmu winch (inputs held) vs C winch (inputs "
            f"ramped): max |dr| {d_r:.2e} m, tension {d_t:.2e} relative"
        )
    assert d_t > 100 * SWAP_RTOL  # a modelling difference, not rounding


def test_pythonfmu_winch_alone_matches_the_c_unit_and_restores_state(
    fmu_paths: dict[str, Path], pythonfmu_winch: Path
) -> None:
    """Both units driven directly with the same inputs, generating then motoring
    (both branches of the efficiency), a state saved and restored on the way."""
    units = [FmuUnit("c", fmu_paths["WinchMotor"]), FmuUnit("py", pythonfmu_winch)]
    try:
        outs = []
        for unit in units:
            unit.set_parameters({"length_start": 300.0, "speed_start": 1.5, "inertia": 3.0})
            unit.initialize(0.0)
            unit.select_inputs(["tension", "u_e"])
            out = np.zeros(len(unit.interface.output_names))
            rows = []
            for k in range(200):
                # u_e = 90 V; tension 700 N, then 0: the drum speeds up reeling
                # out (+10 rad/s2), then reverses and reels in (-60 rad/s2)
                tension = 700.0 if k < 100 else 0.0
                unit.set_inputs(np.array([tension, 90.0]))
                if k == 150:
                    token = unit.get_state()
                unit.do_step(k * STEP, STEP)
                unit.get_outputs(out)
                rows.append(out.copy())
            unit.set_state(token)  # back to t = 1.5 s, step again
            unit.free_state(token)
            unit.set_inputs(np.array([0.0, 90.0]))
            unit.do_step(150 * STEP, STEP)
            unit.get_outputs(out)
            np.testing.assert_array_equal(out, rows[150])
            outs.append(np.array(rows))
        c, py = outs
        names = units[0].interface.output_names
        assert names == units[1].interface.output_names
        speed = c[:, names.index("reel_speed")]
        assert speed.max() > 0 > speed.min()  # both directions of the power flow
        # open loop, constant inputs over each step: only rounding differs
        np.testing.assert_allclose(py, c, rtol=1e-12, atol=1e-9)
    finally:
        for unit in units:
            unit.close()

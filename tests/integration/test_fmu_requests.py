"""FMUs that make requests of the master (issue 13): to end the run, a NaN output, no state.

The FMUs are ours (``tests/support/request_fmu.c``, built at test time): ``counter`` steps
by 1 per doStep like the FMI Reference FMU Stair, ``x`` is the FMU's time; from
``terminate_at`` on, doStep is refused with fmi2Discard and fmi2Terminated true (Stair
does so at 9 s); from ``nan_at`` on, ``counter`` reads NaN (or +Inf) with fmi2OK. Every
case runs on the Python path and on both C kernels (Jacobi, Gauss-Seidel).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import fmpy
import numpy as np
import pytest
from support import request_fmu

from orchestrator.cosim.master import Master
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.cosim.scenario import load_scenario, parse_scenario
from orchestrator.cosim.ssp_writer import Component, Connector, SystemSpec, write_system
from orchestrator.errors import UnitError, UnitTerminated

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)

STEP, STOP = 0.1, 1.0
# a step that is a power of two: t_0 + k h (fmpy) and the master's integer-nanosecond
# clock give the same doubles, so the runs can be compared with fmpy to the last bit
EXACT_STEP = 0.125
# (algorithm, max_step_retries, kernel wanted): the Python path and each C kernel
PATHS = [
    ("gauss-seidel", 2, False),  # Python path
    ("gauss-seidel", 0, True),  # gs_kernel
    ("gauss-seidel", 2, True),  # gs_kernel, saving states, retries on the Python path
    ("jacobi", 2, True),  # jacobi_kernel, saving states
    ("jacobi", 0, False),  # Jacobi Python path
]
IDS = ["gs-python", "gs-kernel", "gs-kernel-retries", "jacobi-kernel", "jacobi-python"]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    dest = tmp_path_factory.mktemp("request_fmu")
    return {
        "state": request_fmu.build(dest, "RequestUnit"),
        "stateless": request_fmu.build(dest, "StatelessUnit", can_save_state=False),
        "mute": request_fmu.build(dest, "MuteUnit", inquiry=False),
    }


def scenario(
    tmp_path: Path,
    fmu: Path,
    algorithm: str,
    retries: int,
    step: float = STEP,
    **params: float,
) -> Path:
    """A one-unit system of ``fmu`` and a scenario recording every point."""
    outputs = [Connector("counter", "output"), Connector("x", "output")]
    write_system(SystemSpec("one", [Component("u", fmu, outputs)]), tmp_path / "system")
    lines = [
        'name = "requests"',
        'system = "system"',
        "[run]",
        f"stop_time = {STOP!r}",
        f"step = {step!r}",
        f'algorithm = "{algorithm}"',
        f"max_step_retries = {retries}",
        "[units.u.parameters]",
        *(f"{k} = {v!r}" for k, v in params.items()),
    ]
    path = tmp_path / "requests.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def run(path: Path, kernel: bool) -> tuple[object, Master]:
    with Master(load_scenario(path)) as master:
        master.use_gs_kernel = master.use_jacobi_kernel = kernel
        result = master.run(progress=False)
    return result, master


@pytest.mark.parametrize(("algorithm", "retries", "kernel"), PATHS, ids=IDS)
def test_a_requested_termination_ends_the_run_with_every_row_as_fmpy(
    fmus: dict[str, Path], tmp_path: Path, algorithm: str, retries: int, kernel: bool
) -> None:
    """Terminated at 0.5 s: status ``terminated``, no step retried, the rows of
    ``fmpy.simulate_fmu`` (same step, 0.125 s, output every step) equal to the last bit.

    fmpy samples the outputs after each doStep, and once more at the last successful
    time after the refused step (``force=True``), so its last row, t = 0.5 s, appears
    twice; ours is recorded once. Both FMU outputs have no feedthrough (no inputs), so
    the sampling conventions agree otherwise."""
    path = scenario(tmp_path, fmus["state"], algorithm, retries, EXACT_STEP, terminate_at=0.5)
    result, master = run(path, kernel)
    assert result.status == "terminated", result.reason
    assert "requested termination at t = 0.5 s" in result.reason
    assert "terminate_at reached" in result.reason  # the FMU's log line
    assert result.metadata["retried_steps"] == 0
    expected_kernel = {"gauss-seidel": "gs_kernel", "jacobi": "jacobi_kernel"}[algorithm]
    assert result.metadata[expected_kernel] is kernel
    reference = fmpy.simulate_fmu(
        str(fmus["state"]),
        stop_time=STOP,
        step_size=EXACT_STEP,
        output_interval=EXACT_STEP,
        start_values={"terminate_at": 0.5},
    )
    assert reference["time"][-1] == reference["time"][-2] == 0.5  # fmpy's repeated sample
    reference = reference[:-1]
    np.testing.assert_array_equal(result.data["time"].to_numpy(), reference["time"])
    for name in ("counter", "x"):
        np.testing.assert_array_equal(result.data[f"u.{name}"].to_numpy(), reference[name])


@pytest.mark.parametrize(("algorithm", "retries", "kernel"), PATHS, ids=IDS)
@pytest.mark.parametrize("fmu", ["state", "mute"])
def test_a_refused_step_without_termination_is_still_retried_and_an_error(
    fmus: dict[str, Path], tmp_path: Path, algorithm: str, retries: int, kernel: bool, fmu: str
) -> None:
    """fmi2Discard with fmi2Terminated false (or an FMU that cannot answer the inquiry, as
    pythonfmu 0.7): the step is retried in halves while retries are left, then the run
    ends ``error`` at the step's start with the FMU's own log line, not the complaint
    about the inquiry."""
    path = scenario(tmp_path, fmus[fmu], algorithm, retries, reject_at=0.5)
    result, _ = run(path, kernel)
    assert result.status == "error"
    assert "fmi2DoStep returned discard at t = 0.5 s" in result.reason
    assert "step refused: reject_at reached" in result.reason
    assert "fmi2GetBooleanStatus" not in result.reason
    # each retry's first half starts at 0.5 s too and is refused again; retried_steps
    # counts the retries that succeeded
    assert result.metadata["retried_steps"] == 0
    np.testing.assert_array_equal(result.data["u.counter"].to_numpy(), np.arange(6.0))


@pytest.mark.parametrize(("algorithm", "retries", "kernel"), PATHS, ids=IDS)
@pytest.mark.parametrize("inf_out", [0.0, 1.0], ids=["nan", "inf"])
def test_a_non_finite_output_with_ok_is_an_error_naming_unit_and_variable(
    fmus: dict[str, Path],
    tmp_path: Path,
    algorithm: str,
    retries: int,
    kernel: bool,
    inf_out: float,
) -> None:
    """counter reads NaN (or +Inf) with fmi2OK from t = 0.3 s: the run ends ``error`` at
    0.3 s with the message naming unit and variable, and the rows before it kept."""
    path = scenario(tmp_path, fmus["state"], algorithm, retries, nan_at=0.3, inf_out=inf_out)
    result, _ = run(path, kernel)
    assert result.status == "error"
    bad = "inf" if inf_out else "nan"
    assert f"unit 'u': fmi2GetReal returned ok at t = 0.3 s: output 'counter' = {bad}" in (
        result.reason
    )
    # rows at 0, 0.1, 0.2: the same values as the steps give (exact: counter counts steps,
    # x is t_k + h computed by the FMU as the master computes t_k)
    np.testing.assert_array_equal(result.data["time"].to_numpy(), [0.0, 0.1, 0.2])
    np.testing.assert_array_equal(result.data["u.counter"].to_numpy(), [0.0, 1.0, 2.0])


@pytest.mark.parametrize(("algorithm", "retries", "kernel"), PATHS[:3], ids=IDS[:3])
def test_a_unit_that_cannot_save_its_state_runs_without_retries_and_one_warning(
    fmus: dict[str, Path], tmp_path: Path, algorithm: str, retries: int, kernel: bool
) -> None:
    """canGetAndSetFMUstate="false" (and fmi2GetFMUstate fails, as some exports do): with
    retries asked for, the master never saves states, warns once naming the unit, and
    the run completes with the results of a run with ``max_step_retries = 0``."""
    path = scenario(tmp_path, fmus["stateless"], algorithm, retries)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result, _ = run(path, kernel)
    assert result.status == "completed", result.reason
    mine = [w for w in caught if "cannot save its state" in str(w.message)]
    assert len(mine) == (1 if retries else 0), [str(w.message) for w in caught]
    if retries:
        assert "unit 'u' cannot save its state" in str(mine[0].message)
    np.testing.assert_array_equal(result.data["u.counter"].to_numpy(), np.arange(11.0))


def test_kitecosim_run_exits_0_on_a_requested_termination(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """The command line: exit 0, summary status ``terminated``, the rows written."""
    path = scenario(tmp_path, fmus["state"], "gauss-seidel", 2, terminate_at=0.5)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "run", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert '"status": "terminated"' in (out / "summary.json").read_text()
    assert len((out / "results.csv").read_text().strip().splitlines()) == 1 + 6


def test_kitecosim_run_warns_once_in_one_line_for_a_unit_without_state(
    fmus: dict[str, Path], tmp_path: Path
) -> None:
    """The default max_step_retries = 2 with an FMU that cannot save its state: one
    warning line on stderr naming the unit, and the run completes (exit 0)."""
    path = scenario(tmp_path, fmus["stateless"], "gauss-seidel", 2)
    proc = subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", "run", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines() == [
        "kitecosim run: warning: unit 'u' cannot save its state: steps are not retried "
        "(max_step_retries = 2 ignored)"
    ]


# ---------------------------------------------------------------- in a retried step


class Source(PythonUnit):
    """y = 1 (no inputs)."""

    outputs = ("y",)

    def evaluate(self, time: float) -> None:
        self.y[0] = 1.0


class Integrator(PythonUnit):
    """x' = u, y = x; refuses steps longer than 0.06 s (every 0.1 s step is halved)."""

    inputs = ("u",)
    outputs = ("y",)
    state_attributes = ("x",)

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.x = 0.0

    def evaluate(self, time: float) -> None:
        self.y[0] = self.x

    def advance(self, time: float, step: float) -> None:
        if step > 0.06:
            raise UnitError(self.name, "advance", "discard", time, f"step {step} too long")
        self.x += step * self.u[0]


class Quitter(PythonUnit):
    """Asks to end the run in a step that begins at or after ``at`` [s]."""

    def __init__(self, name: str, at: float) -> None:
        super().__init__(name)
        self.at = at

    def advance(self, time: float, step: float) -> None:
        if time >= self.at:
            raise UnitTerminated(self.name, time, "done")


def test_a_termination_inside_a_retried_step_ends_at_the_last_consistent_point(
    tmp_path: Path,
) -> None:
    """Every step is redone in halves (the integrator refuses 0.1 s); the quitter asks to
    end in the second half of [0.3, 0.4]. The run ends ``terminated`` at t = 0.3 s and
    the last row holds the values of t = 0.3 s, not of the half point 0.35 s solved for
    the retry: with rows every 2 points, 0.3 s is recorded at the end, and equals the
    row of a run stopped at 0.3 s (exactly: the same operations)."""
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(
        '<ssd:SystemStructureDescription version="1.0" name="empty" '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription">'
        '<ssd:System name="empty"><ssd:Elements/></ssd:System></ssd:SystemStructureDescription>'
    )

    def result(stop_time: float) -> object:
        data = {
            "system": str(ssd),
            "run": {"stop_time": stop_time, "step": 0.1, "max_step_retries": 1},
            "connections": [{"from": "src.y", "to": "i.u"}],
            "record": {"signals": ["i.y"], "every": 2},
        }
        units = {"src": Source("src"), "i": Integrator("i"), "q": Quitter("q", 0.35)}
        with Master(parse_scenario(data, tmp_path / "mock.toml"), units=units) as master:
            return master.run(progress=False)

    ended, reference = result(1.0), result(0.3)
    assert ended.status == "terminated", ended.reason
    assert ended.reason == "unit 'q' requested termination at t = 0.35 s: done"
    assert reference.status == "completed"
    # the integer-nanosecond clock: the third row is at 3e8 ns = 0.3 s (not the
    # 3 * 0.1 = 0.30000000000000004 s of t_0 + k h)
    np.testing.assert_array_equal(ended.data["time"].to_numpy(), [0.0, 0.2, 0.3])
    np.testing.assert_array_equal(ended.data.to_numpy(), reference.data.to_numpy())
    assert ended.data["i.y"].iloc[-1] == pytest.approx(0.3, rel=1e-12)  # x(0.3), not x(0.35)


@pytest.mark.parametrize(("algorithm", "retries", "kernel"), PATHS, ids=IDS)
def test_a_fatal_fmu_is_never_called_again(
    fmus: dict[str, Path], tmp_path: Path, algorithm: str, retries: int, kernel: bool
) -> None:
    """fmi2Fatal from 0.5 s: FMI allows no further call, not even fmi2FreeInstance, and the
    FMU aborts the process on one. In a child process (a crash must not take pytest with
    it), the run ends ``error`` naming the status and the FMU's log line, the rows before
    it kept, no step retried, and the process exits normally."""
    path = scenario(tmp_path, fmus["state"], algorithm, retries, fatal_at=0.5)
    code = (
        "import sys; sys.path.insert(0, 'tests')\n"
        "from orchestrator.cosim.master import Master\n"
        "from orchestrator.cosim.scenario import load_scenario\n"
        f"with Master(load_scenario({str(path)!r})) as master:\n"
        f"    master.use_gs_kernel = master.use_jacobi_kernel = {kernel}\n"
        "    result = master.run(progress=False)\n"
        "print(result.status, len(result.data), result.metadata['retried_steps'])\n"
        "print(result.reason)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    status, reason = proc.stdout.splitlines()[:2]
    assert status == "error 6 0"  # rows 0 .. 0.5 s
    assert "fmi2DoStep returned fatal at t = 0.5 s" in reason
    assert "fatal_at reached" in reason

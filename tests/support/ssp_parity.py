"""SSP test material (``tests/data/ssp/``) run by kitecosim's Jacobi master, by libcosim and
by fmpy's ``simulate_ssp``, and compared sample by sample
(``tests/integration/test_ssp_parity.py``).

libcosim runs in a subprocess, through ``tests/support/libcosim_run.py`` (libcosim aborts
the whole process on some errors); it records Real variables only, and steps from t = 0
(``simulate_until(steps * step_ns)``), so the material compared here starts at 0.

Alignment of the samples (checked on the typed FMU, whose outputs show the times and
inputs each step was given):

- **libcosim**: its time-series observer samples every variable after initialisation
  (step 0, t_0) and after each step k (t_k), right after ``fmi2DoStep`` and before the
  outputs are passed on: an output is the one read after the step; an input is the value
  that step used. kitecosim's Jacobi records point k after reading the outputs of the
  step to t_k (inputs: the values that step used). So row k is row k, t_0 .. t_N, and
  the times are the same doubles (both ``k * step_ns / 1e9``).
- **fmpy** ``simulate_ssp``: no sample at t_0; its row k, labelled t_k, holds the outputs
  read after the step from t_k (our row k + 1) and, for an input connector, the value
  passed on after that step, which the next step uses (our row k + 2). It starts every
  connector at 0.0 instead of initialising the connected inputs, so it agrees with a
  master that does only where each connected output is 0 at t_0.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy.ssp.simulation import simulate_ssp

from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import dump_scenario
from support import typed_fmu
from support.fmpy_parity import run_scenario

MATERIAL = Path(__file__).resolve().parents[1] / "data" / "ssp"
LIBCOSIM_RUN = Path(__file__).resolve().parent / "libcosim_run.py"
#: [s] a power of two: k * STEP is exact, in libcosim's integer nanoseconds and in fmpy's sums
STEP = 0.125
STEP_NS = 125_000_000
#: the typed FMU's Real variables (inputs, parameters, outputs): what libcosim_run.py records
REAL_VARIABLES = tuple(v.name for v in typed_fmu.VARIABLES if v.type == "Real")


def material(name: str, typed: Path, folder: Path) -> Path:
    """A copy of ``tests/data/ssp/<name>`` in ``folder`` with the typed FMU beside its files."""
    target = folder / name
    shutil.copytree(MATERIAL / name, target)
    shutil.copyfile(typed, target / "TypedUnit.fmu")
    return target


def pack(folder: Path, archive: Path) -> Path:
    """Every file under ``folder`` into the .ssp ``archive``, at its relative path."""
    with zipfile.ZipFile(archive, "w") as zipped:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                zipped.write(path, path.relative_to(folder).as_posix())
    return archive


def real_signals(units: Iterable[str]) -> list[str]:
    """Every Real variable of each typed-FMU unit, as ``unit.variable``."""
    return [f"{unit}.{name}" for unit in units for name in REAL_VARIABLES]


def jacobi_run(system: Path, folder: Path, signals: list[str], kernel: bool = True) -> RunResult:
    """``system`` run by kitecosim as libcosim runs it: Jacobi, :data:`STEP`, no step
    retried, the times of the system's DefaultExperiment; ``signals`` recorded
    (``kernel=False``: the Python path)."""
    folder.mkdir(parents=True, exist_ok=True)
    run = {"algorithm": "jacobi", "step": STEP, "max_step_retries": 0}
    data = {"name": "parity", "system": str(system), "run": run, "record": {"signals": signals}}
    path = folder / "scenario.toml"
    path.write_text(dump_scenario(data))
    result = run_scenario(path, kernel=kernel)
    assert result.status == "completed", result.reason
    return result


@dataclass(frozen=True)
class LibcosimRun:
    """What libcosim recorded: the times [ns] of t_0 .. t_N and each signal's values."""

    time_ns: np.ndarray
    values: dict[str, np.ndarray]


def libcosim_run(system: Path, folder: Path, signals: list[str], steps: int) -> LibcosimRun:
    """``system`` (an .ssd, a folder holding one, or an .ssp) loaded by libcosim as it is,
    ``steps`` steps of :data:`STEP_NS`, the Real ``signals`` recorded; in a subprocess."""
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "libcosim.json"
    config = {"ssd": str(system), "step_ns": STEP_NS, "steps": steps, "signals": signals}
    config["out"] = str(out)
    (folder / "libcosim.config.json").write_text(json.dumps(config))
    proc = subprocess.run(
        [sys.executable, str(LIBCOSIM_RUN), str(folder / "libcosim.config.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, f"libcosim failed ({proc.returncode}): {proc.stderr[-2000:]}"
    data = json.loads(out.read_text())
    values = {name: np.array(v, dtype=np.float64) for name, v in data["values"].items()}
    return LibcosimRun(np.array(data["time_ns"], dtype=np.int64), values)


def assert_libcosim_parity(ours: RunResult, theirs: LibcosimRun, signals: list[str]) -> None:
    """The same times and, row for row, the same bits of every signal."""
    data = ours.data
    np.testing.assert_array_equal(data["time"].to_numpy(), theirs.time_ns / 1e9)
    for signal in signals:
        np.testing.assert_array_equal(
            data[signal].to_numpy(), theirs.values[signal], err_msg=signal, strict=True
        )


def fmpy_ssp_run(archive: Path, stop_time: float) -> np.ndarray:
    """``archive`` run by fmpy's ``simulate_ssp`` from 0 to ``stop_time``, step :data:`STEP`:
    its structured array (``time`` and each connector by path)."""
    return simulate_ssp(str(archive), start_time=0.0, stop_time=stop_time, step_size=STEP)


def assert_fmpy_parity(
    ours: RunResult, theirs: np.ndarray, outputs: list[str], inputs: list[str]
) -> None:
    """fmpy's rows against ours with the shifts of the module docstring: its times are
    our t_0 .. t_{N-1}, its outputs our rows 1 .. N, its inputs our rows 2 .. N."""
    data = ours.data
    n = len(theirs)
    assert len(data) == n + 1, (len(data), n)
    np.testing.assert_array_equal(theirs["time"], data["time"].to_numpy()[:-1])
    for signal in outputs:
        np.testing.assert_array_equal(theirs[signal], data[signal].to_numpy()[1:], err_msg=signal)
    for signal in inputs:
        np.testing.assert_array_equal(
            theirs[signal][:-1], data[signal].to_numpy()[2:], err_msg=signal
        )

"""Sanitizer and memory checks of the plant and block FMUs.

    python bench/sanitize.py [--fuzz-calls 10000] [--out build/sanitize]
                             [--skip-native] [--skip-pytest] [--skip-valgrind]

Exit status 0 only when every step passed and no sanitizer wrote a report.

1. **Build** the FMUs with ``-fsanitize=address,undefined -fno-sanitize-recover=all``
   (CMake option ``KC_SANITIZE``) into a separate folder, ``<out>/fmus``
   (build tree ``<out>/cmake``); ``fmus/`` is left alone.
2. **Native ASan + LSan**: the plain-C driver ``tests/support/kc_fmu_driver.c``,
   itself compiled with the sanitizers, runs the 20 s open-loop reel-in
   maneuver of the three sanitized plant FMUs (state save/serialise/restore, a
   rollback, input derivatives) and 1000 instantiate/free cycles of each plant
   and block FMU, with
   ``detect_leaks=1``: any leak or memory error in our code fails the step.
3. **pytest under the sanitizers**: the FMU tests (conformance, the three
   units, the block FMUs, the fuzz run with ``--fuzz-calls`` calls per FMU, the regressions,
   the FMI 3.0 builds of the units),
   the campaign tests (a short Dask campaign), FMU units loaded from several
   threads, and the tests of the master's C kernels (Jacobi and Gauss-Seidel,
   a block's casadi-generated function called from the kernel; built sanitized
   with ``KITECOSIM_NATIVE_SANITIZE=1`` into ``<out>/native-cache``), with
   ``KITECOSIM_FMU_DIR=<out>/fmus`` and the ASan/UBSan runtimes in
   ``LD_PRELOAD`` (Python is not instrumented, so the runtime must be loaded
   first). Leak detection is OFF here (``ASAN_OPTIONS=detect_leaks=0``):
   CPython deliberately leaves objects alive at exit and every such stack runs
   through the interpreter that also calls our FMUs, so suppressions cannot
   tell its leaks from ours -- our leaks are checked in steps 2 and 4 instead.
   ASan reports go to ``<out>/logs/`` (UBSan, next to ASan, prints to stderr,
   which is scanned); any report, of any process of the run, fails it. A
   sanitizer error in our code also aborts the process (halt_on_error,
   -fno-sanitize-recover): a test or a fuzz case (a worker crash) fails.
4. **valgrind memcheck** of the same maneuver and 200 cycles per FMU with the
   normal (uninstrumented) build, ``--leak-check=full
   --errors-for-leak-kinds=all``: zero errors and zero bytes in use at exit.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from support.kc_native import compile_driver, maneuver_command, unzip_fmu  # noqa: E402

from orchestrator.dive.block_fmus import BLOCKS, build, ensure_fmus  # noqa: E402
from orchestrator.kite.fmus import UNITS  # noqa: E402

PYTEST_FILES = [
    "tests/fmus/test_fmu_conformance.py",
    "tests/fmus/test_block_fmus.py",
    "tests/fmus/test_kite_plant.py",
    "tests/fmus/test_kite_plant_3d.py",
    "tests/fmus/test_winch_motor.py",
    "tests/fmus/test_dryden_wind.py",
    "tests/fmus/test_fuzz_fmus.py",
    "tests/fmus/test_fmu_regressions.py",
    "tests/fmus/test_fmi3_units.py",
    "tests/cosim/test_campaign.py",
    "tests/cosim/test_jacobi_kernel.py",
    "tests/cosim/test_gs_kernel.py",
    "tests/cosim/test_function_unit_kernel.py",
    "tests/cosim/test_fmu_unit.py",
]


@dataclass
class Step:
    name: str
    ok: bool
    seconds: float
    summary: str


def _runtime(name: str) -> str:
    """Absolute path of a gcc sanitizer runtime (libasan.so, libubsan.so)."""
    compiler = shutil.which("gcc") or shutil.which("cc") or "gcc"
    result = subprocess.run(
        [compiler, f"-print-file-name={name}"], capture_output=True, text=True, check=True
    )
    path = Path(result.stdout.strip()).resolve()
    if not path.is_file():
        raise RuntimeError(f"sanitizer runtime {name} not found (gcc says {path})")
    return str(path)


#: what a sanitizer prints (UBSan next to ASan ignores log_path and prints to stderr)
REPORT_MARKERS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:")


def _reports(log_dir: Path) -> list[Path]:
    return sorted(p for p in log_dir.glob("*") if p.is_file() and p.stat().st_size > 0)


def _printed_reports(text: str) -> int:
    return sum(text.count(marker) for marker in REPORT_MARKERS)


def _sanitizer_env(log_dir: Path, prefix: str, leaks: bool) -> dict[str, str]:
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = ":".join(
        [
            f"detect_leaks={1 if leaks else 0}",
            "halt_on_error=1",
            "detect_stack_use_after_return=1",
            f"log_path={log_dir / (prefix + '-asan')}",
        ]
    )
    env["UBSAN_OPTIONS"] = ":".join(
        ["halt_on_error=1", "print_stacktrace=1", f"log_path={log_dir / (prefix + '-ubsan')}"]
    )
    return env


def native_asan(out: Path, fmus: dict[str, Path], log_dir: Path) -> Step:
    t0 = time.monotonic()
    driver = compile_driver(out / "bin", sanitize=True)
    dirs = {name: unzip_fmu(path, out / "unzipped") for name, path in fmus.items()}
    env = _sanitizer_env(log_dir, "native", leaks=True)
    runs = [maneuver_command(driver, dirs)]
    runs += [[str(driver), "cycle", str(dirs[name]), "1000"] for name in [*UNITS, *BLOCKS]]
    lines, ok, printed = [], True, 0
    for command in runs:
        result = subprocess.run(command, capture_output=True, text=True, env=env, timeout=900)
        ok &= result.returncode == 0
        printed += _printed_reports(result.stdout + result.stderr)
        lines.append(result.stdout.strip() or result.stderr.strip()[-500:])
    n_reports = len(_reports(log_dir)) + printed
    ok &= n_reports == 0
    summary = "\n    ".join(lines)
    return Step(
        "native driver, ASan+UBSan+LSan",
        ok,
        time.monotonic() - t0,
        f"{n_reports} sanitizer reports\n    {summary}",
    )


def pytest_under_sanitizers(
    out: Path, fmu_dir: Path, log_dir: Path, fuzz_calls: int, select: str | None = None
) -> Step:
    t0 = time.monotonic()
    env = _sanitizer_env(log_dir, "pytest", leaks=False)
    env["LD_PRELOAD"] = ":".join([_runtime("libasan.so"), _runtime("libubsan.so")])
    env["KITECOSIM_FMU_DIR"] = str(fmu_dir)
    env["KITECOSIM_FUZZ_CALLS"] = str(fuzz_calls)
    # the master's C kernels (orchestrator/cosim/native) built with the sanitizers too, into a
    # cache of their own
    env["KITECOSIM_NATIVE_SANITIZE"] = "1"
    env["KITECOSIM_CACHE"] = str(out / "native-cache")
    command = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-rfE",
        "--durations=15",
        "-p",
        "no:cacheprovider",
        *PYTEST_FILES,
        *(["-k", select] if select else []),
    ]
    result = subprocess.run(
        command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=3600
    )
    (out / "pytest.log").write_text(result.stdout + result.stderr)
    n_reports = len(_reports(log_dir)) + _printed_reports(result.stdout + result.stderr)
    tail = (result.stdout.strip().splitlines() or ["(no output)"])[-1]
    ok = result.returncode == 0 and n_reports == 0
    summary = f"{tail}; {n_reports} sanitizer reports; log {out / 'pytest.log'}"
    if result.returncode != 0:
        # the log stays in the build folder, which a CI run does not keep: name the
        # failing tests and show their assertion lines here
        summary += "\n    " + "\n    ".join(_failure_lines(result.stdout))
    return Step(
        "pytest, FMUs and kernels with ASan+UBSan (LD_PRELOAD)", ok, time.monotonic() - t0, summary
    )


def _failure_lines(pytest_output: str, limit: int = 60) -> list[str]:
    """The ``FAILED``/``ERROR`` summary lines of a pytest run and the first ``E`` lines
    of each failure, at most ``limit`` lines in all."""
    lines = pytest_output.splitlines()
    summary = [line for line in lines if line.startswith(("FAILED ", "ERROR "))]
    errors = [line for line in lines if line.startswith("E ")]
    return (summary + errors)[:limit] or lines[-limit:]


def valgrind(out: Path) -> Step:
    t0 = time.monotonic()
    tool = shutil.which("valgrind")
    if tool is None:
        return Step("valgrind memcheck", False, 0.0, "valgrind is not installed")
    driver = compile_driver(out / "bin", sanitize=False)
    dirs = {name: unzip_fmu(path, out / "unzipped-plain") for name, path in ensure_fmus().items()}
    base = [
        tool,
        "--error-exitcode=99",
        "--leak-check=full",
        "--show-leak-kinds=all",
        "--errors-for-leak-kinds=all",
        "--track-origins=yes",
    ]
    runs = {
        "maneuver 20 s": maneuver_command(driver, dirs),
        **{
            f"{name} x200": [str(driver), "cycle", str(dirs[name]), "200"]
            for name in [*UNITS, *BLOCKS]
        },
    }
    ok, lines = True, []
    for label, command in runs.items():
        result = subprocess.run(base + command, capture_output=True, text=True, timeout=1800)
        errors = re.search(r"ERROR SUMMARY: (\d+) errors", result.stderr)
        in_use = re.search(r"in use at exit: ([\d,]+) bytes in ([\d,]+) blocks", result.stderr)
        n_errors = int(errors.group(1)) if errors else -1
        leaked = in_use.group(1) if in_use else "?"
        ok &= result.returncode == 0 and n_errors == 0 and leaked == "0"
        lines.append(f"{label}: {n_errors} errors, {leaked} bytes in use at exit")
        if result.returncode != 0:
            (out / f"valgrind-{label.split()[0]}.log").write_text(result.stderr)
    return Step("valgrind memcheck (plain build)", ok, time.monotonic() - t0, "\n    ".join(lines))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "sanitize")
    parser.add_argument(
        "--fuzz-calls", type=int, default=10_000, help="fuzzed FMI calls per FMU in the pytest step"
    )
    parser.add_argument(
        "-k", dest="select", metavar="EXPR", help="only the pytest tests matching EXPR (pytest -k)"
    )
    parser.add_argument("--skip-native", action="store_true")
    parser.add_argument("--skip-pytest", action="store_true")
    parser.add_argument("--skip-valgrind", action="store_true")
    args = parser.parse_args(argv)

    out = args.out.resolve()
    log_dir = out / "logs"
    if log_dir.exists():
        shutil.rmtree(log_dir)
    log_dir.mkdir(parents=True)
    t0 = time.monotonic()
    fmus = build(fmu_dir=out / "fmus", build_dir=out / "cmake", sanitize=True)
    steps = [Step("build with KC_SANITIZE=ON", True, time.monotonic() - t0, str(out / "fmus"))]
    if not args.skip_native:
        steps.append(native_asan(out, fmus, log_dir))
    if not args.skip_pytest:
        steps.append(
            pytest_under_sanitizers(out, out / "fmus", log_dir, args.fuzz_calls, args.select)
        )
    if not args.skip_valgrind:
        steps.append(valgrind(out))

    for step in steps:
        print(
            f"[{'ok' if step.ok else 'FAILED'}] {step.name} ({step.seconds:.0f} s)\n"
            f"    {step.summary}"
        )
    reports = _reports(log_dir)
    for report in reports:
        print(f"\n==== {report}\n{report.read_text()[-3000:]}")
    failed = not all(step.ok for step in steps) or bool(reports)
    print("\nsanitize:", "FAILED" if failed else "no sanitizer report, no valgrind error or leak")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Memory of the plant and block FMUs: repeated instantiate/free does not grow, the
plain-C reel-in maneuver runs, and the sanitizer/valgrind script finds nothing.

The FMUs are driven from C (tests/support/kc_fmu_driver.c, via dlopen) so that
the figures are the FMUs' own, without the Python interpreter's allocations.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
from support.kc_native import (
    compile_driver,
    links_sanitizer,
    maneuver_command,
    parse_fields,
    unzip_fmu,
)

from orchestrator.dive.block_fmus import BLOCKS
from orchestrator.kite.fmus import UNITS
from orchestrator.paths import REPO_ROOT

ROOT = REPO_ROOT
CYCLES = 10_000
# glibc's smallest heap chunk is 32 bytes, and every cycle makes more than ten
# allocations (instance, name, data, scratch, RK4 work, input ramps, two FMU
# states, the polar's arrays, ...). Leaking even the smallest one per cycle
# adds 32 B x 10 000 = 312 KiB to the heap in use and to the resident set.
MAX_HEAP_GROWTH = 16 * 1024  # bytes: 1/20 of the smallest per-cycle leak
MAX_RSS_GROWTH = 256  # KiB: below the smallest per-cycle leak (312 KiB)
# Measured: heap growth 0 B; RSS +64..128 KiB once (malloc arena and stdio
# pages touched after the first measurement), then flat from mid-run to end.
MAX_RSS_GROWTH_SECOND_HALF = 64  # KiB


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return compile_driver(tmp_path_factory.mktemp("driver"))


@pytest.fixture(scope="module")
def unzipped(
    fmu_paths: dict[str, Path],
    block_fmu_paths: dict[str, Path],
    tmp_path_factory: pytest.TempPathFactory,
) -> dict:
    folder = tmp_path_factory.mktemp("fmus")
    paths = {**fmu_paths, **block_fmu_paths}
    return {name: unzip_fmu(path, folder) for name, path in paths.items()}


@pytest.mark.parametrize("name", [*UNITS, *BLOCKS])
def test_instantiating_and_freeing_10000_times_does_not_grow_memory(
    driver: Path, unzipped: dict[str, Path], name: str
) -> None:
    if links_sanitizer(unzipped[name]):
        pytest.skip(
            "sanitizer build: ASan's quarantine keeps freed memory resident; "
            "LSan checks leaks in bench/sanitize.py"
        )
    result = subprocess.run(
        [str(driver), "cycle", str(unzipped[name]), str(CYCLES)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    fields = parse_fields(result.stdout)
    assert int(fields["cycles"]) == CYCLES
    heap_growth = int(fields["heap_after_bytes"]) - int(fields["heap_before_bytes"])
    rss_growth = int(fields["rss_after_kib"]) - int(fields["rss_before_kib"])
    late_growth = int(fields["rss_after_kib"]) - int(fields["rss_mid_kib"])
    assert int(fields["heap_before_bytes"]) > 0  # mallinfo2 works: the check is real
    assert heap_growth < MAX_HEAP_GROWTH, result.stdout
    assert rss_growth < MAX_RSS_GROWTH, result.stdout
    assert late_growth <= MAX_RSS_GROWTH_SECOND_HALF, result.stdout


def test_plain_c_reel_in_maneuver_runs_and_rolls_back_exactly(
    driver: Path, unzipped: dict[str, Path]
) -> None:
    """The maneuver that valgrind and ASan check (bench/sanitize.py) really runs:
    20 s of open-loop reel-in, every call fmi2OK, the mid-run rollback bit-identical."""
    result = subprocess.run(
        maneuver_command(driver, unzipped),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    fields = parse_fields(result.stdout)
    assert fields["steps"] == "2000" and fields["rollback_identical"] == "1"
    # the coupled plant moved (the winch's tether length and the kite's tension are
    # physics of the scenario, asserted by the master's tests, not here)
    values = [float(fields[k]) for k in ("tether_length", "reel_speed", "theta", "tension")]
    assert all(math.isfinite(v) for v in values) and values[0] != 500.0 and values[1] != 0.0


@pytest.mark.slow
@pytest.mark.sanitize
def test_sanitizers_and_valgrind_report_nothing() -> None:
    """bench/sanitize.py: ASan/UBSan/LSan on the C driver, the FMU tests and a short
    campaign under ASan/UBSan, valgrind memcheck of the maneuver (about 2.5 min)."""
    result = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "sanitize.py")],
        capture_output=True,
        text=True,
        timeout=1800,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stdout[-6000:] + result.stderr[-3000:]
    assert "0 sanitizer reports" in result.stdout
    assert "maneuver 20 s: 0 errors, 0 bytes in use at exit" in result.stdout

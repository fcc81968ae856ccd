"""Long fuzz run of the plant FMUs (the CI-sized run is tests/fmus/test_fuzz_fmus.py).

    python bench/fuzz_fmus.py --calls 10000 [--units KitePlant ...] [--seed 1]
                              [--call-timeout 10] [--fmu-dir DIR] [--jobs 2]

Generates random FMI 2.0 call programs with the hypothesis strategies of
``tests/fmu_fuzz.py`` (random, extreme, NaN and infinite values, forbidden call
orders, random communication points and steps, FMU state get/set and
(de)serialisation of corrupted bytes, random polar files), runs each in a
worker process (restarted after a crash or hang) until at least ``--calls``
FMI calls per FMU were made, and prints per FMU: cases, calls, statuses,
crashes, hangs, rejections without a message naming the function/variable,
non-finite Real outputs after fmi2OK, forbidden calls answered fmi2OK, and the
slowest call. Exit status 1 when any property failed. ``--fmu-dir`` fuzzes
FMUs built elsewhere (e.g. the sanitizer build: run it with the sanitizer
runtime preloaded, see bench/sanitize.py).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import seed as hypothesis_seed  # noqa: E402
from support.fmu_fuzz import FuzzStats, FuzzWorker, ModelInfo, cases, check_case  # noqa: E402

from orchestrator.kite.fmus import UNITS, ensure_fmus, fmu_paths  # noqa: E402

BATCH = 200  # examples per hypothesis run (each run has its own seed)


def fuzz_unit(path: Path, calls: int, seed: int, call_timeout: float) -> dict[str, Any]:
    """Fuzz one FMU until ``calls`` FMI calls were made; return its figures."""
    info = ModelInfo.from_fmu(path)
    stats = FuzzStats()
    t0 = time.monotonic()
    with FuzzWorker(path, call_timeout=call_timeout) as worker:
        batch = 0
        while stats.calls < calls:

            @hypothesis_seed(seed * 1_000_003 + batch)
            @settings(
                max_examples=BATCH,
                deadline=None,
                database=None,
                phases=[Phase.generate],
                suppress_health_check=list(HealthCheck),
            )
            @given(case=cases(info))
            def run(case: dict[str, Any]) -> None:
                if stats.calls >= calls:
                    return
                result = worker.run(case)
                stats.add(result, check_case(info, case, result), case)

            run()
            batch += 1
        restarts = worker.restarts
    elapsed = time.monotonic() - t0
    return {
        "unit": info.name,
        "cases": stats.cases,
        "calls": stats.calls,
        "statuses": stats.by_status(),
        "ok_steps": stats.ok_steps,
        "crashes": stats.crashes,
        "hangs": stats.hangs,
        "unlogged_rejections": stats.unlogged,
        "nonfinite_outputs": stats.nonfinite,
        "forbidden_answered_ok": stats.forbidden_ok,
        "worker_starts": restarts,
        "slowest_call_s": stats.max_call_seconds,
        "seconds": elapsed,
        "examples": stats.examples,
        "reproducers": stats.reproducers,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=10_000, help="FMI calls per FMU (minimum)")
    parser.add_argument("--units", nargs="*", default=list(UNITS), choices=list(UNITS))
    parser.add_argument("--seed", type=int, default=int(time.time()) % 100_000)
    parser.add_argument("--call-timeout", type=float, default=10.0, help="seconds per call")
    parser.add_argument("--fmu-dir", type=Path, help="fuzz the FMUs in this folder as they are")
    parser.add_argument("--jobs", type=int, default=2, help="FMUs fuzzed in parallel")
    parser.add_argument("--json", type=Path, help="also write the figures to this file")
    args = parser.parse_args(argv)

    paths = fmu_paths(args.fmu_dir) if args.fmu_dir else ensure_fmus()
    print(
        f"fuzzing {', '.join(args.units)}: >= {args.calls} calls each, seed {args.seed}, "
        f"call timeout {args.call_timeout} s"
    )
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [
            pool.submit(fuzz_unit, paths[unit], args.calls, args.seed, args.call_timeout)
            for unit in args.units
        ]
        results = [f.result() for f in futures]

    header = (
        f"{'unit':<11} {'cases':>6} {'calls':>8} {'OK':>7} {'Discard':>7} {'Error':>7} "
        f"{'crash':>5} {'hang':>4} {'unlogged':>8} {'nonfinite':>9} {'forbidOK':>8} "
        f"{'slowest':>8} {'calls/s':>7}"
    )
    print(header)
    failed = False
    for r in results:
        s = r["statuses"]
        print(
            f"{r['unit']:<11} {r['cases']:>6} {r['calls']:>8} {s.get('OK', 0):>7} "
            f"{s.get('Discard', 0):>7} {s.get('Error', 0):>7} {r['crashes']:>5} "
            f"{r['hangs']:>4} {r['unlogged_rejections']:>8} {r['nonfinite_outputs']:>9} "
            f"{r['forbidden_answered_ok']:>8} {r['slowest_call_s']:>7.3f}s "
            f"{r['calls'] / r['seconds']:>7.0f}"
        )
        bad = (
            r["crashes"]
            + r["hangs"]
            + r["unlogged_rejections"]
            + r["nonfinite_outputs"]
            + r["forbidden_answered_ok"]
        )
        failed |= bad > 0
    for r in results:
        for example in r["examples"]:
            print(f"\n[{r['unit']}] {example}")
    if args.json:
        args.json.write_text(json.dumps({"seed": args.seed, "results": results}, indent=1))
    print(
        "\nresult:",
        "FAILED"
        if failed
        else "no crash, hang, unlogged rejection, non-finite output or forbidden call answered OK",
    )
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())

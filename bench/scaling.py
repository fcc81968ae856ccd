"""Cost against system size: N units in a chain, per unit and step (issue 15).

    python bench/scaling.py [--sizes 3 10 30 100] [--stop 2] [--repeat 3]

The system: N typed test FMUs (``tests/support/typed_fmu.c``, built here) in a chain,
``u{i}.real_out -> u{i+1}.real_in`` (every output feeds through: the schedule is the
chain's order), and the same chain with an algebraic loop in every pair
(``u{2j+1}.real_out -> u{2j}.real_in`` too: N/2 two-unit loops, each solved by the
Gauss-Seidel loop solver; gains 0.5, so every loop is linear and contracting). 10 ms
step, the real outputs recorded. The steps are timed one ``Master.step`` call each (the
same small Python call per step at every size).

For each size, each mode (Gauss-Seidel C kernel with retries off; Gauss-Seidel default
mode, states saved for step retries; Jacobi C kernel with retries off and with them) it
prints the wall time per step [µs], per unit and step [µs], and the ratio of the per-unit
cost to the smallest size's in the same run (1.0 is flat; an O(N²) part shows as a ratio
growing with N). Set-up (building the Master: reading the system, instantiating, the
schedule, the loops; and initialising, which for Jacobi is libcosim's N rounds over N
units, O(N²) by design) is timed apart, per unit. Each figure is the best of ``--repeat``
runs.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
from support import typed_fmu  # noqa: E402

from orchestrator.cosim.master import Master  # noqa: E402
from orchestrator.cosim.scenario import parse_scenario  # noqa: E402
from orchestrator.cosim.ssp import Connection  # noqa: E402
from orchestrator.cosim.ssp_writer import Component, Connector, SystemSpec, write_system  # noqa: E402

STEP = 0.01  # [s]
#: label -> run settings
MODES: dict[str, dict[str, object]] = {
    "Gauss-Seidel kernel, retries off": {"max_step_retries": 0},
    "Gauss-Seidel default (retries 2)": {},
    "Jacobi kernel, retries off": {"algorithm": "jacobi", "max_step_retries": 0},
    "Jacobi kernel, retries 2": {"algorithm": "jacobi"},
}


def chain_system(folder: Path, fmu: Path, n: int, loops: bool) -> Path:
    """N typed units in a chain (and with ``loops``, a back edge in every pair)."""
    names = [f"u{i}" for i in range(n)]
    connectors = [Connector("real_in", "input"), Connector("real_out", "output")]
    spec = SystemSpec(
        f"chain{n}",
        [Component(name, fmu, list(connectors), {"gain": 0.5}) for name in names],
        [Connection(names[i], "real_out", names[i + 1], "real_in") for i in range(n - 1)],
        start_time=0.0,
    )
    if loops:
        spec.connections += [
            Connection(names[i + 1], "real_out", names[i], "real_in") for i in range(0, n - 1, 2)
        ]
        # u{2j} is fed from u{2j+1} now: its chain input from u{2j-1} is dropped
        spec.connections = [
            c
            for c in spec.connections
            if not (
                c.target_var == "real_in"
                and int(c.target_unit[1:]) % 2 == 0
                and int(c.source_unit[1:]) == int(c.target_unit[1:]) - 1
            )
        ]
    return write_system(spec, folder)


def run_once(system: Path, n: int, settings: dict[str, object], stop: float) -> tuple[float, float]:
    """(set-up [s]: building the Master and initialising the units, wall time per step [s])
    of one run; says when a mode that wants a kernel ran on the Python path."""
    data = {
        "system": str(system),
        "run": {"step": STEP, "stop_time": stop, **settings},
        "record": {"signals": [f"u{i}.real_out" for i in range(n)]},
    }
    started = time.perf_counter()
    with Master(parse_scenario(data)) as master:
        master.start()  # Jacobi initialises as libcosim does: N rounds over N units
        initialised = time.perf_counter()
        while master.step():
            pass
        ended = time.perf_counter()
        result = master.result()
        if result.status != "completed":
            raise SystemExit(f"N={n} {settings}: {result.status}: {result.message}")
        kernel = getattr(master.algorithm, "kernel_name", None)
    wants_kernel = settings.get("max_step_retries") == 0 or settings.get("algorithm") == "jacobi"
    if wants_kernel and kernel is None:
        print(f"  note: N={n} {settings} ran on the Python path", file=sys.stderr)
    return initialised - started, (ended - initialised) / round(stop / STEP)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 10, 30, 100])
    parser.add_argument("--stop", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmu = typed_fmu.build(Path(tmp) / "fmu")
        for loops in (False, True):
            print(f"\n{'chain with a loop in every pair' if loops else 'chain'}, 10 ms step")
            header = ("mode", "N", "us/step", "us/unit", "ratio", "set-up us/unit")
            print("{:34} {:>4} {:>9} {:>8} {:>6} {:>15}".format(*header))
            for label, settings in MODES.items():
                first = None
                for n in args.sizes:
                    system = chain_system(Path(tmp) / f"n{n}-{loops}", fmu, n, loops)
                    runs = [run_once(system, n, settings, args.stop) for _ in range(args.repeat)]
                    setup = min(r[0] for r in runs)
                    per_step = min(r[1] for r in runs)
                    per_unit = per_step / n
                    first = first or per_unit
                    print(
                        f"{label:34} {n:4d} {per_step * 1e6:9.1f} {per_unit * 1e6:8.2f} "
                        f"{per_unit / first:6.2f} {setup / n * 1e6:15.0f}"
                    )


if __name__ == "__main__":
    main()

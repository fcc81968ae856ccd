"""Native cost of one fmi2DoStep of each plant FMU (C loop, no Python in it).

    python bench/fmu_step_cost.py [--steps 20000] [--comm-step 0.01] [--repeat 1]

Communication step 10 ms and each unit's default internal step (1 ms RK4 for
KitePlant, KitePlant3D and WinchMotor, 10 ms noise samples for DrydenWind). Prints
microseconds per doStep and the real-time factor, and KitePlant3D's cost as a multiple
of KitePlant's in the same run.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from fmpy import extract, read_model_description

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from fmi_c_build import compile_bench_program  # noqa: E402

from orchestrator.kite.fmus import ensure_fmus  # noqa: E402

# Start values keeping each unit in its normal operating range for the run.
START = {
    "KitePlant": {},
    "WinchMotor": {"tension": 600.0, "u_e": 90.0},
    "DrydenWind": {"intensity_factor": 0.1},
    # off the plane: a lateral wind and a roll (the arithmetic is the same either way)
    "KitePlant3D": {"wind_y": 1.0, "roll_angle": 0.05},
}


def _command(exe: Path, unzip: str, name: str, steps: int, comm_step: float) -> list[str]:
    """The driver's command line for the unzipped FMU ``name`` with its :data:`START`."""
    md = read_model_description(unzip)
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    assigns = [f"{vrs[k]}={v}" for k, v in START[name].items()]
    lib = Path(unzip) / "binaries" / "linux64" / f"{name}.so"
    uri = (Path(unzip) / "resources").as_uri()
    return [str(exe), str(lib), md.guid, uri, str(steps), str(comm_step), *assigns]


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--comm-step", type=float, default=0.01)
    parser.add_argument(
        "--repeat", type=int, default=1, help="rounds over all units (in turn), the best kept"
    )
    args = parser.parse_args()
    paths = ensure_fmus()
    unzips = {name: extract(str(path)) for name, path in paths.items()}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            exe = compile_bench_program("native_driver.c", Path(tmp))
            commands = {
                name: _command(exe, unzip, name, args.steps, args.comm_step)
                for name, unzip in unzips.items()
            }
            cost = dict.fromkeys(commands, float("inf"))
            for _ in range(args.repeat):
                for name, command in commands.items():
                    out = subprocess.run(command, check=True, capture_output=True, text=True)
                    cost[name] = min(cost[name], float(out.stdout.strip()))
    finally:
        for unzip in unzips.values():
            shutil.rmtree(unzip, ignore_errors=True)
    print(f"{'unit':12s} {'us/doStep':>10s} {'x real time':>12s}")
    for name, seconds in cost.items():
        print(f"{name:12s} {seconds * 1e6:10.3f} {args.comm_step / seconds:12.0f}")
    print(f"KitePlant3D / KitePlant: {cost['KitePlant3D'] / cost['KitePlant']:.2f}")


if __name__ == "__main__":
    main()

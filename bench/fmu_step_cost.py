"""Native cost of one fmi2DoStep of each plant FMU (C loop, no Python in it).

    python bench/fmu_step_cost.py [--steps 20000] [--comm-step 0.01]

Communication step 10 ms and each unit's default internal step (1 ms RK4 for
KitePlant and WinchMotor, 10 ms noise samples for DrydenWind). Prints
microseconds per doStep and the real-time factor.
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
}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--comm-step", type=float, default=0.01)
    args = parser.parse_args()
    paths = ensure_fmus()
    with tempfile.TemporaryDirectory() as tmp:
        exe = compile_bench_program("native_driver.c", Path(tmp))
        print(f"{'unit':12s} {'us/doStep':>10s} {'x real time':>12s}")
        for name, path in paths.items():
            unzip = extract(str(path))
            try:
                md = read_model_description(unzip)
                vrs = {v.name: v.valueReference for v in md.modelVariables}
                assigns = [f"{vrs[k]}={v}" for k, v in START[name].items()]
                lib = Path(unzip) / "binaries" / "linux64" / f"{name}.so"
                uri = (Path(unzip) / "resources").as_uri()
                out = subprocess.run(
                    [
                        str(exe),
                        str(lib),
                        md.guid,
                        uri,
                        str(args.steps),
                        str(args.comm_step),
                        *assigns,
                    ],
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout
                seconds = float(out.strip())
                print(f"{name:12s} {seconds * 1e6:10.3f} {args.comm_step / seconds:12.0f}")
            finally:
                shutil.rmtree(unzip, ignore_errors=True)


if __name__ == "__main__":
    main()

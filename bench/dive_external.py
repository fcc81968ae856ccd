"""Run an exported dive system in libcosim and Ecos and compare it with our run.

    python bench/dive_external.py DIR [--tools libcosim ecos jacobi] [--json OUT]
                                      [--theta-deg 0.5] [--r-m 1.0]

DIR is a folder of ``kitecosim dive ... --export DIR``. Each external tool loads
``DIR/SystemStructure.ssd`` unchanged, in a subprocess (``tests/support/libcosim_run.py``,
``tests/support/ecos_run.py``: native code that may end the process on an FMU error),
and runs it with the step of ``DIR/scenario.toml`` to the system's DefaultExperiment
stop time. θ(t) (``kite.theta``) and r(t) (``winch.tether_length``) are compared with
``DIR/results.csv`` (our master: Gauss-Seidel, the rigid-tether loop solved, inputs
extrapolated) at every communication point until our run's end. ``jacobi`` is our
own master on the same system in libcosim's algorithm (Jacobi, loop torn, inputs
held): beside libcosim it shows that the deviation is the algorithm's, not the
system's.

Both tools pass each output to its inputs after the step: the tension <-> reel
acceleration loop is torn and every connection (the feedback through reference and
controller too) is delayed by one step. The printed maxima are what that costs.
Exit status 1 when a tool fails or a deviation exceeds its bound.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from orchestrator.cosim.master import Master  # noqa: E402
from orchestrator.cosim.results import read_results  # noqa: E402
from orchestrator.cosim.scenario import (  # noqa: E402
    load_scenario,
    parse_scenario,
    read_scenario_document,
)
from orchestrator.cosim.ssp import read_ssd  # noqa: E402

SUPPORT = ROOT / "tests" / "support"
THETA, TETHER = "kite.theta", "winch.tether_length"
SIGNALS = [THETA, TETHER]
TOOLS = ("libcosim", "ecos", "jacobi")
LIBCOSIM_MODE = {"algorithm": "jacobi", "solve_loops": False, "input_extrapolation": False}
TIMEOUT = 600  # [s] of one external run


def _experiment(folder: Path) -> tuple[float, float, float]:
    """(step, start, stop) [s]: the step of the folder's scenario, the system's times."""
    system = read_ssd(folder / "SystemStructure.ssd")
    step = load_scenario(folder / "scenario.toml").run.step
    if system.stop_time is None:
        raise SystemExit(f"{folder / 'SystemStructure.ssd'}: no DefaultExperiment stopTime")
    return step, system.start_time or 0.0, system.stop_time


def _subprocess(script: str, config: dict, work: Path) -> dict:
    config_file = work / f"{script}.json"
    config_file.write_text(json.dumps(config))
    proc = subprocess.run(
        [sys.executable, str(SUPPORT / f"{script}.py"), str(config_file)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{script} exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
    return json.loads(Path(config["out"]).read_text())


def run_libcosim(folder: Path, work: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(times [s], {signal: values}) of libcosim on ``folder``'s system."""
    step, start, stop = _experiment(folder)
    step_ns = int(round(step * 1e9))
    out = _subprocess(
        "libcosim_run",
        {
            "ssd": str(folder / "SystemStructure.ssd"),
            "step_ns": step_ns,
            "steps": int(round((stop - start) / step)),
            "signals": SIGNALS,
            "out": str(work / "libcosim_out.json"),
        },
        work,
    )
    times = np.array(out["time_ns"], dtype=np.int64) * 1e-9
    return times, {k: np.array(v) for k, v in out["values"].items()}


def run_ecos(folder: Path, work: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(times [s], {signal: values}) of Ecos on ``folder``'s system."""
    step, start, stop = _experiment(folder)
    out = _subprocess(
        "ecos_run",
        {
            "ssp": str(folder),
            "step": step,
            "steps": int(round((stop - start) / step)),
            "parameter_set": read_ssd(folder / "SystemStructure.ssd").name,
            "signals": SIGNALS,
            "out": str(work / "ecos_out.json"),
        },
        work,
    )
    return np.array(out["time"]), {k: np.array(v) for k, v in out["values"].items()}


def run_jacobi(folder: Path, work: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(times [s], {signal: values}) of our master on the system in libcosim's mode."""
    doc, path = read_scenario_document(folder / "scenario.toml")
    doc["run"] = {**doc.get("run", {}), **LIBCOSIM_MODE}
    with Master(parse_scenario(doc, path)) as master:
        result = master.run(progress=False)
    d = result.data
    return d["time"].to_numpy(), {s: d[s].to_numpy() for s in SIGNALS}


RUNNERS = {"libcosim": run_libcosim, "ecos": run_ecos, "jacobi": run_jacobi}


def compare(
    reference: tuple[np.ndarray, dict[str, np.ndarray]],
    run: tuple[np.ndarray, dict[str, np.ndarray]],
    step: float,
) -> dict[str, float]:
    """Deviations of ``run`` from ``reference`` (each (times, {signal: values})) at their
    common communication points, until the shorter one ends.

    Returns max |Δθ| [deg] and max |Δr| [m] with their times [s], the deviations at the
    last point compared, the points compared and the last one's time.
    """
    (t_ref, ref), (times, values) = reference, run
    n = min(len(t_ref), len(times))
    if np.max(np.abs(times[:n] - t_ref[:n])) > 1e-6 * step:
        raise RuntimeError("the communication points differ")
    theta = np.abs(values[THETA][:n] - ref[THETA][:n])
    r = np.abs(values[TETHER][:n] - ref[TETHER][:n])
    i, j = int(np.argmax(theta)), int(np.argmax(r))
    return {
        "theta_deg": math.degrees(float(theta[i])),
        "theta_at_s": float(t_ref[i]),
        "r_m": float(r[j]),
        "r_at_s": float(t_ref[j]),
        "theta_end_deg": math.degrees(float(theta[n - 1])),
        "r_end_m": float(r[n - 1]),
        "points": n,
        "until_s": float(t_ref[n - 1]),
    }


def _line(label: str, row: dict[str, float]) -> str:
    return (
        f"  {label:20s} max |dtheta| = {row['theta_deg']:.3g} deg (t = {row['theta_at_s']:.2f} s),"
        f" max |dr| = {row['r_m']:.3g} m (t = {row['r_at_s']:.2f} s) over {row['points']}"
        f" points to t = {row['until_s']:g} s"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the tools, print the deviations; exit status 1 on a failure or a bound exceeded."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", type=Path, help="a folder of kitecosim dive --export")
    parser.add_argument("--tools", nargs="+", choices=TOOLS, default=list(TOOLS))
    parser.add_argument("--json", type=Path, help="write the figures here")
    parser.add_argument("--theta-deg", type=float, default=0.5, help="bound of |Δθ| [deg]")
    parser.add_argument("--r-m", type=float, default=1.0, help="bound of |Δr| [m]")
    args = parser.parse_args(argv)
    folder = args.folder.resolve()
    ours = read_results(folder)
    step, _, stop = _experiment(folder)
    print(
        f"{folder}: our run to t = {ours['time'].iloc[-1]:g} s, the system's stop time "
        f"{stop:g} s, step {step:g} s"
    )
    figures: dict[str, dict] = {}
    failed = False
    mine = (ours["time"].to_numpy(), {s: ours[s].to_numpy() for s in (THETA, TETHER)})
    runs = {}
    with tempfile.TemporaryDirectory(prefix="dive_external_") as tmp:
        for tool in args.tools:
            try:
                runs[tool] = RUNNERS[tool](folder, Path(tmp))
                row = compare(mine, runs[tool], step)
            except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:
                print(f"  {tool:20s} FAILED: {exc}")
                figures[tool] = {"error": str(exc)}
                failed = True
                continue
            row["ok"] = row["theta_deg"] <= args.theta_deg and row["r_m"] <= args.r_m
            failed |= not row["ok"]
            figures[tool] = row
            verdict = "within" if row["ok"] else "BEYOND"
            print(f"{_line(tool, row)}: {verdict} {args.theta_deg:g} deg / {args.r_m:g} m")
    if "libcosim" in runs and "jacobi" in runs:
        # the same algorithm on the same system: what is left is not the algorithm's
        row = compare(runs["jacobi"], runs["libcosim"], step)
        figures["libcosim_vs_jacobi"] = row
        print(_line("libcosim vs jacobi", row))
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

"""Wall time per communication step of the 3-FMU plant: our master vs libcosim vs C.

    python bench/master_vs_libcosim.py [--stop 20] [--repeat 5] [--profile]

One run, side by side, on ``systems/kite_plant/SystemStructure.ssd`` with a
10 ms step and the same start values (u_alpha = 0.5 V, u_e = 20 V, turbulence
seed 7):

* our master (``Master.run``, recording every signal), in its default mode
  (Gauss-Seidel, tether loop solved, input extrapolation, states saved for
  step retries) on the native Gauss-Seidel kernel
  ``orchestrator/cosim/native/gs_kernel.c`` (whole steps, the loop solve and the
  state saves included, in C) and on the Python path, the same without step
  retries, and in Jacobi mode (loop not solved, no extrapolation:
  libcosim's algorithm). The Jacobi mode runs on the product's fast path, the
  C kernel ``orchestrator/cosim/native/jacobi_kernel.c`` that does the whole step of
  all units in one foreign call: with the default step retries (every state
  saved before each step, as the default mode does), without them
  (``max_step_retries = 0``: libcosim's calls exactly), and, for comparison,
  on its pure-Python path (kernel off: three foreign calls per unit and step);
* the bare fast path of our FMU units (set inputs, doStep, get outputs from a
  Python loop, no master logic): the floor of a Python master on fmpy that
  makes three foreign calls per unit and step, which the kernel goes below;
* libcosim's own C++ loop (libcosimpy ``simulate_until``, log level WARNING,
  no observer), in a subprocess;
* Ecos's C++ loop (ecospy ``step(n)``, one call, log level warn), in a subprocess, on
  the same ``.ssd`` with the same start values;
* a native C loop (``bench/native_plant_loop.c``, built here with gcc) calling
  the same three FMU binaries with libcosim's call sequence.

Then the shipped open-loop scenario (``scenarios/open_loop_reel_in.toml``: the three
FMUs and a ``constant`` Python unit) on each path: default settings (step retries) on
the Gauss-Seidel kernel and on the Python path, retries off on the kernel (the constant
unit a table in C), the same with the constant unit called back from C (a subclass: the
kernel's path for any other Python unit) and on the Python path, and in Jacobi mode (the
Gauss-Seidel kernel in Jacobi's order, and the Python path); beside them, in each
repeat, Ecos and the native C loop on the plant ``.ssd`` with the scenario's inputs as
start values (the constant unit's values, no turbulence: the same FMU work, without the
loop solve, the extrapolation, the state saves and the records). Each path is timed over
its steps alone (after ``Master.start``, as the other tools' loops are timed after their
initialisation) and over the whole run (``wall_time_s``); with the ratios to Ecos, kernel
vs Python path, default vs retries off, and the callback's cost per call
(``--open-loop`` prints only that table).

Prints microseconds per step (our master's steps alone, after ``Master.start``: the
other tools' loops are timed after their initialisation) and the ratios to libcosim, to
Ecos and to the native C loop. Each figure is the
best of ``--repeat`` runs (the least disturbed by the rest of the machine);
the median is printed beside it. ``--profile`` adds a cProfile of both master
modes (top functions by own time).

The Jacobi runs, the C loop and libcosim call the same FMUs in the same order:
their final values must agree exactly, which the script checks (and that the
Jacobi rows did run on the kernel, or on the Python path where said).
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import dataclasses
import json
import pstats
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from fmi_c_build import compile_bench_program  # noqa: E402

from orchestrator.cosim.algorithms.jacobi import Jacobi  # noqa: E402
from orchestrator.cosim.master import Master  # noqa: E402
from orchestrator.cosim.python_unit import ConstantInputs  # noqa: E402
from orchestrator.cosim.results import RunResult  # noqa: E402
from orchestrator.cosim.scenario import load_scenario, parse_scenario  # noqa: E402
from orchestrator.cosim.ssp import read_ssd  # noqa: E402
from orchestrator.kite.fmus import ensure_fmus  # noqa: E402
from orchestrator.paths import REPO_ROOT  # noqa: E402

SSD = REPO_ROOT / "systems" / "kite_plant" / "SystemStructure.ssd"
STEP = 0.01  # [s]
STEP_NS = 10_000_000
INITIAL: dict[str, dict[str, float | int]] = {
    "kite": {"u_alpha": 0.5},  # [V]
    "winch": {"u_e": 20.0},  # [V]
    "wind": {"seed": 7},
}
JACOBI: dict[str, object] = {
    "algorithm": "jacobi",
    "solve_loops": False,
    "input_extrapolation": False,
}
# label -> (run settings, C kernels on)
MODES: dict[str, tuple[dict[str, object], bool]] = {
    "ours, default (gauss-seidel, loop solved), C kernel": ({}, True),
    "ours, default, python path (kernel off)": ({}, False),
    "ours, default, no step retries, C kernel": ({"max_step_retries": 0}, True),
    "ours, jacobi (as libcosim), C kernel": (JACOBI, True),
    "ours, jacobi, C kernel, no step retries": ({**JACOBI, "max_step_retries": 0}, True),
    "ours, jacobi, python path (kernel off)": (JACOBI, False),
}
PARITY = ("ours, jacobi (as libcosim), C kernel", "ours, jacobi, C kernel, no step retries")


def scenario(stop: float, run: dict[str, object], tmp: Path) -> object:
    """The bench scenario on the plant .ssd."""
    data = {
        "name": "bench",
        "system": str(SSD),
        "run": {"stop_time": stop, "step": STEP, **run},
        "units": {u: {"parameters": dict(p)} for u, p in INITIAL.items()},
    }
    return parse_scenario(data, tmp / "bench.toml")


def timed_steps(master: Master) -> tuple[float, RunResult]:
    """Start ``master``, then time its steps alone (``Master.advance``, as Ecos's and
    libcosim's loops are timed after their initialisation): the seconds and the result."""
    master.start()
    started = time.perf_counter()
    while master.advance(master.scenario.run.n_steps):
        pass
    seconds = time.perf_counter() - started
    return seconds, master.result()


def time_master(
    stop: float, run: dict[str, object], tmp: Path, kernel: bool = True
) -> tuple[float, dict[str, float]]:
    """Seconds per step of one master run's steps (C kernels on or off), and its final
    values.

    The Jacobi kernel applies to the Jacobi mode, the Gauss-Seidel kernel to the
    default mode (with or without step retries)."""
    with Master(scenario(stop, run, tmp)) as master:
        master.use_jacobi_kernel = master.use_gs_kernel = kernel
        seconds, result = timed_steps(master)
    if result.status != "completed":
        raise RuntimeError(f"bench run ended with {result.status}: {result.reason}")
    used = result.metadata["jacobi_kernel"] or result.metadata["gs_kernel"]
    if used != kernel:
        raise RuntimeError(f"the C kernel was {'not ' * kernel}used (compiler missing?)")
    return seconds / result.metadata["steps_done"], result.end_values


OPEN_LOOP = REPO_ROOT / "scenarios" / "open_loop_reel_in.toml"
# label -> (run settings over the scenario's, kernels on, constant unit class)
OPEN_LOOP_PATHS: dict[str, tuple[dict[str, object], bool, str]] = {
    "default settings, gs kernel": ({}, True, "constant"),
    "no step retries, gs kernel": ({"max_step_retries": 0}, True, "constant"),
    "no step retries, gs kernel, unit called back": (
        {"max_step_retries": 0},
        True,
        "__main__:CalledBackConstant",
    ),
    "default settings, python path (kernel off)": ({}, False, "constant"),
    "no step retries, python path (kernel off)": ({"max_step_retries": 0}, False, "constant"),
    "jacobi, gs kernel in jacobi's order": (JACOBI, True, "constant"),
    "jacobi, python path (kernel off)": (JACOBI, False, "constant"),
}


class CalledBackConstant(ConstantInputs):
    """The constant unit as a subclass: the kernel calls it back instead of reading its
    table (the path of any Python unit without C)."""


class CountedConstant(CalledBackConstant):
    """The called-back constant counting the kernel's calls into it (calls per step)."""

    calls = 0

    def get_outputs(self, out: np.ndarray) -> None:
        CountedConstant.calls += 1
        super().get_outputs(out)

    def do_step(self, time: float, step: float) -> None:
        CountedConstant.calls += 1
        super().do_step(time, step)


def time_open_loop(
    stop: float, settings: dict[str, object], kernel: bool, unit_class: str
) -> tuple[float, float, dict]:
    """Seconds per step of the open-loop scenario on one path: the whole run (the result's
    ``wall_time_s``: initialisation, first point, kernel set-up and the end included) and
    the steps alone (``Master.advance`` after ``start``, as Ecos's and libcosim's loops are
    timed after their initialisation); and the result metadata."""
    sc = load_scenario(OPEN_LOOP)
    run = dataclasses.replace(sc.run, stop_time=stop, **settings)
    spec = dataclasses.replace(sc.python_units["inputs"], class_name=unit_class)
    sc = dataclasses.replace(sc, run=run, python_units={**sc.python_units, "inputs": spec})
    with Master(sc) as master:
        master.use_gs_kernel = master.use_jacobi_kernel = kernel
        stepping, result = timed_steps(master)
    if result.status != "completed":
        raise RuntimeError(f"open-loop run ended with {result.status}: {result.reason}")
    steps = result.metadata["steps_done"]
    return result.metadata["wall_time_s"] / steps, stepping / steps, result.metadata


def open_loop_start_values() -> dict[str, dict[str, float | int]]:
    """The open-loop scenario as start values of the plant's FMUs, for the tools that
    cannot run its Python unit: the constant unit's values on the inputs it feeds, and
    the scenario's parameters (no turbulence)."""
    sc = load_scenario(OPEN_LOOP)
    values = sc.python_units["inputs"].options["values"]
    initial: dict[str, dict[str, float | int]] = {
        unit: dict(override.parameters) for unit, override in sc.units.items()
    }
    for source, target in sc.connections:
        unit, var = target.split(".")
        initial.setdefault(unit, {})[var] = values[source.split(".")[1]]
    return initial


def open_loop_table(stop: float, repeat: int, tmp: Path) -> None:
    """Print the open-loop scenario's cost per step on each path, Ecos's and the C loop's on
    the same plant with the same inputs (constant, as start values), and the ratios."""
    samples: dict[str, list[tuple[float, float]]] = {label: [] for label in OPEN_LOOP_PATHS}
    paths: dict[str, str] = {}
    initial = open_loop_start_values()
    peers: dict[str, list[float]] = {"Ecos step(n)": [], "native C loop": []}
    for settings, kernel, unit_class in OPEN_LOOP_PATHS.values():
        time_open_loop(STEP * 10, settings, kernel, unit_class)  # warm-up
    with native_loop(stop, tmp, initial) as time_c_loop:
        for _ in range(repeat):  # the paths in turn: each repeat sees the same machine load
            for label, (settings, kernel, unit_class) in OPEN_LOOP_PATHS.items():
                whole, stepping, metadata = time_open_loop(stop, settings, kernel, unit_class)
                samples[label].append((whole, stepping))
                paths[label] = metadata["kernel"] + (
                    f" ({metadata['kernel_fallback']})" if metadata["kernel_fallback"] else ""
                )
            peers["Ecos step(n)"].append(time_child("--ecos-child", stop, tmp, initial))
            peers["native C loop"].append(time_c_loop()[0])
    best = {label: min(s for _, s in values) for label, values in samples.items()}
    ecos, c_loop = min(peers["Ecos step(n)"]), min(peers["native C loop"])
    print(f"{'':48s} {'steps':>8s} {'(median)':>10s} {'run':>8s} {'x Ecos':>7s} {'x C':>6s}")
    for label, values in samples.items():
        print(
            f"{label:48s} {best[label] * 1e6:8.2f} "
            f"{f'({statistics.median(s for _, s in values) * 1e6:.2f})':>10s} "
            f"{min(w for w, _ in values) * 1e6:8.2f} {best[label] / ecos:7.2f} "
            f"{best[label] / c_loop:6.2f}  path {paths[label]}"
        )
    for label, values in peers.items():
        print(
            f"{label + ', the plant, same inputs':48s} {min(values) * 1e6:8.2f} "
            f"{f'({statistics.median(values) * 1e6:.2f})':>10s} {'':8s} "
            f"{min(values) / ecos:7.2f} {min(values) / c_loop:6.2f}"
        )
    CountedConstant.calls = 0
    time_open_loop(STEP * 100, {"max_step_retries": 0}, True, "__main__:CountedConstant")
    calls = CountedConstant.calls / 100  # per step (the start's calls are on the Python side)
    default, kernel, called_back, default_python, python, jacobi, jacobi_python = (
        best[x] for x in OPEN_LOOP_PATHS
    )
    print("(us per step: 'steps' the stepping alone, best of the repeats; 'run' the whole run)")
    print(f"ratio default settings, gs kernel / Ecos: {default / ecos:.3f}")
    print(f"ratio kernel / python path, default settings: {default / default_python:.3f}")
    print(f"ratio kernel / python path, no retries: {kernel / python:.3f}")
    print(f"ratio default settings / no retries, kernel: {default / kernel:.2f}")
    print(f"ratio default settings / no retries, python path: {default_python / python:.2f}")
    print(f"ratio jacobi, kernel / python path: {jacobi / jacobi_python:.3f}")
    print(
        f"callback: {calls:.2f} calls per step, "
        f"{(called_back - kernel) / calls * 1e9:.0f} ns per call more than the table in C"
    )


def time_fast_path(stop: float, tmp: Path) -> float:
    """Seconds per step of a bare Python loop over the FMU units' fast path (Jacobi)."""
    with Master(scenario(stop, JACOBI, tmp)) as master:
        y, state = master.y, master.state
        plan = [
            (master.units[n], state.in_index[n], state.in_buf[n], state.out_views[n])
            for n in master.order
        ]
        Jacobi(state, master.scenario.run).initialize(0.0)  # initial values, as in jacobi
        n = int(round(stop / STEP))
        start = time.perf_counter()
        for k in range(n):
            t = k * STEP
            for unit, index, buf, out in plan:
                np.take(y, index, out=buf)
                unit.set_inputs(buf)
                unit.do_step(t, STEP)
                unit.get_outputs(out)
        return (time.perf_counter() - start) / n


# ---------------------------------------------------------------- libcosim


def libcosim_child(config_path: str) -> int:
    """In the subprocess: run libcosim's loop and print seconds per step (JSON)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.WARNING)
    cfg = json.loads(Path(config_path).read_text())
    execution = CosimExecution.from_ssp_file(cfg["ssd"], step_size=STEP_NS)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    for unit, values in cfg["initial"].items():
        refs = {v.name.decode(): v for v in execution.slave_variables(index[unit])}
        for name, value in values.items():
            if refs[name].type == 0:
                execution.real_initial_value(index[unit], refs[name].reference, float(value))
            else:
                execution.integer_initial_value(index[unit], refs[name].reference, int(value))
    steps = int(cfg["steps"])
    # the first call initialises (FMU set-up is not part of the loop's cost)
    if not execution.simulate_until(STEP_NS):
        return 1
    start = time.perf_counter()
    if not execution.simulate_until(steps * STEP_NS):
        return 1
    seconds = time.perf_counter() - start
    print(json.dumps({"seconds_per_step": seconds / (steps - 1)}))
    return 0


def ecos_child(config_path: str) -> int:
    """In the subprocess: run Ecos's loop (ecospy, one ``step(n)`` call) and print seconds
    per step (JSON)."""
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    cfg = json.loads(Path(config_path).read_text())
    sim = EcosSimulation(ssp_path=str(Path(cfg["ssd"]).parent), step_size=STEP)
    try:
        for unit, values in cfg["initial"].items():
            for name, value in values.items():  # Ecos names a variable "unit::variable"
                setter = sim.set_integer if isinstance(value, int) else sim.set_real
                setter(f"{unit}::{name}", value)
        if not sim.init():
            print(f"init failed: {EcosLib.get_last_error()}", file=sys.stderr)
            return 1
        steps = int(cfg["steps"])
        sim.step(1)  # the first step after initialisation, as for libcosim
        start = time.perf_counter()
        sim.step(steps - 1)
        seconds = time.perf_counter() - start
        sim.terminate()
    finally:
        sim.free()
    print(json.dumps({"seconds_per_step": seconds / (steps - 1)}))
    return 0


def time_child(
    flag: str, stop: float, tmp: Path, initial: dict[str, dict[str, float | int]] = INITIAL
) -> float:
    """Seconds per step of another tool's loop, ``--libcosim-child`` or ``--ecos-child``,
    in a subprocess (native code that may end the process), from the start values
    ``initial``."""
    config = tmp / "child.json"
    config.write_text(
        json.dumps({"ssd": str(SSD), "steps": int(round(stop / STEP)), "initial": initial})
    )
    proc = subprocess.run(
        [sys.executable, __file__, flag, str(config)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"{flag} run failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return float(json.loads(proc.stdout.strip().splitlines()[-1])["seconds_per_step"])


# ---------------------------------------------------------------- native C


def native_config(
    stop: float, work: Path, unzip: dict[str, str], initial: dict[str, dict[str, float | int]]
) -> tuple[Path, list[str]]:
    """Write the C loop's config (units in the .ssd's order, start values ``initial``);
    returns it and the sources."""
    system = read_ssd(SSD)
    names = list(system.components)
    lines = [f"units {len(names)}"]
    vrs: dict[str, dict[str, tuple[int, str]]] = {}
    for name in names:
        md = read_model_description(unzip[name])
        vrs[name] = {v.name: (v.valueReference, v.type) for v in md.modelVariables}
        ident = md.coSimulation.modelIdentifier
        lib = Path(unzip[name]) / "binaries" / "linux64" / f"{ident}.so"
        uri = (Path(unzip[name]) / "resources").as_uri()
        params = initial.get(name, {})
        lines.append(f"{lib} {md.guid} {uri} {name} {len(params)}")
        for key, value in params.items():
            vr, kind = vrs[name][key]
            lines.append(f"{'i' if kind == 'Integer' else 'r'} {vr} {value!r}")
    lines.append(f"conns {len(system.connections)}")
    sources = []
    for c in system.connections:
        lines.append(
            f"{names.index(c.source_unit)} {vrs[c.source_unit][c.source_var][0]} "
            f"{names.index(c.target_unit)} {vrs[c.target_unit][c.target_var][0]}"
        )
        sources.append(f"{c.source_unit}.{c.source_var}")
    lines.append(f"steps {int(round(stop / STEP))} {STEP!r}")
    path = work / "native.cfg"
    path.write_text("\n".join(lines) + "\n")
    return path, sources


def time_native(exe: Path, config: Path, sources: list[str]) -> tuple[float, dict[str, float]]:
    """Seconds per step of the C loop, and its final values of the connection sources."""
    out = subprocess.run(
        [str(exe), str(config)], check=True, capture_output=True, text=True, timeout=600
    ).stdout.split("\n")
    seconds = float(out[0].split()[1])
    values = [float(line.split()[1]) for line in out[1:] if line.startswith("value")]
    return seconds, dict(zip(sources, values, strict=True))


@contextlib.contextmanager
def native_loop(
    stop: float, tmp: Path, initial: dict[str, dict[str, float | int]]
) -> Iterator[Callable[[], tuple[float, dict[str, float]]]]:
    """The C loop built and configured for ``initial``: a function timing one run of it
    (seconds per step, final values of the connection sources)."""
    system = read_ssd(SSD)
    work = Path(tempfile.mkdtemp(dir=tmp))
    unzip = {name: extract(str(path)) for name, path in system.components.items()}
    try:
        exe = compile_bench_program("native_plant_loop.c", work, "-Wall", "-Wextra")
        config, sources = native_config(stop, work, unzip, initial)
        yield lambda: time_native(exe, config, sources)
    finally:
        for folder in unzip.values():
            shutil.rmtree(folder, ignore_errors=True)


# ---------------------------------------------------------------- report


def profile(
    stop: float, run: dict[str, object], kernel: bool, tmp: Path, label: str, top: int = 14
) -> None:
    """cProfile one master run; print the functions with the most own time."""
    with Master(scenario(stop, run, tmp)) as master:
        master.use_jacobi_kernel = master.use_gs_kernel = kernel
        prof = cProfile.Profile()
        prof.enable()
        master.run(progress=False)
        prof.disable()
    print(f"\n--- cProfile, {label} (own time, top {top}) ---")
    stats = pstats.Stats(prof)
    stats.sort_stats("tottime").print_stats(top)


def main() -> int:
    """Run every measurement and print the table."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--stop", type=float, default=20.0, help="simulated time [s]")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--profile", action="store_true", help="cProfile the master modes")
    parser.add_argument("--open-loop", action="store_true", help="only the open-loop table")
    parser.add_argument("--libcosim-child", help=argparse.SUPPRESS)
    parser.add_argument("--ecos-child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.libcosim_child:
        return libcosim_child(args.libcosim_child)
    if args.ecos_child:
        return ecos_child(args.ecos_child)
    ensure_fmus()
    if args.open_loop:
        print(f"\nopen loop, {OPEN_LOOP.relative_to(REPO_ROOT)}, best of {args.repeat}")
        with tempfile.TemporaryDirectory(prefix="kc_bench_") as tmp_name:
            open_loop_table(args.stop, args.repeat, Path(tmp_name))
        return 0
    steps = int(round(args.stop / STEP))
    with tempfile.TemporaryDirectory(prefix="kc_bench_") as tmp_name:
        tmp = Path(tmp_name)
        finals: dict[str, dict[str, float]] = {}
        samples: dict[str, list[float]] = {}
        for run, kernel in MODES.values():
            time_master(STEP * 10, run, tmp, kernel)  # warm-up (imports, kernel build, caches)
        with native_loop(args.stop, tmp, INITIAL) as time_c_loop:
            for _ in range(args.repeat):  # every row in turn: each repeat sees the same load
                for label, (run, kernel) in MODES.items():
                    seconds, finals[label] = time_master(args.stop, run, tmp, kernel)
                    samples.setdefault(label, []).append(seconds)
                for label, measure in (
                    ("python floor: FMU fast path only", lambda: time_fast_path(args.stop, tmp)),
                    (
                        "libcosim simulate_until",
                        lambda: time_child("--libcosim-child", args.stop, tmp),
                    ),
                    ("Ecos step(n)", lambda: time_child("--ecos-child", args.stop, tmp)),
                ):
                    samples.setdefault(label, []).append(measure())
                seconds, finals["native"] = time_c_loop()
                samples.setdefault("native C loop", []).append(seconds)
        rows = {label: (min(v), statistics.median(v)) for label, v in samples.items()}
        if args.profile:
            for label, (run, kernel) in MODES.items():
                profile(args.stop, run, kernel, tmp, label)
    reference = rows["libcosim simulate_until"][0]
    print(
        f"\n3-FMU kite plant, {SSD.relative_to(REPO_ROOT)}, step {STEP * 1e3:g} ms, "
        f"{steps} steps, best of {args.repeat} (median)"
    )
    header = ("", "us/step", "(median)", "x libcosim", "x Ecos", "x native")
    print("{:44s} {:>9s} {:>10s} {:>11s} {:>7s} {:>9s}".format(*header))
    native_best, ecos_best = rows["native C loop"][0], rows["Ecos step(n)"][0]
    for label, (best, median) in rows.items():
        print(
            f"{label:44s} {best * 1e6:9.2f} {f'({median * 1e6:.2f})':>10s} "
            f"{best / reference:11.2f} {best / ecos_best:7.2f} {best / native_best:9.1f}"
        )
    print()
    worst = 0.0
    for label in (*PARITY, "ours, jacobi, python path (kernel off)"):
        ours = finals[label]
        diff = max(abs(ours[s] - v) / max(abs(v), 1e-12) for s, v in finals["native"].items())
        print(f"{label} vs native C loop, final values: max relative difference {diff:.1e}")
        worst = max(worst, diff)
    print(f"\nopen loop, {OPEN_LOOP.relative_to(REPO_ROOT)}, best of {args.repeat}")
    with tempfile.TemporaryDirectory(prefix="kc_bench_") as tmp_name:
        open_loop_table(args.stop, args.repeat, Path(tmp_name))
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    sys.exit(main())

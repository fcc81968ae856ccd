"""Speed of the closed-loop dive, side by side in one run (a benchmark, not a test).

    python bench/dive_bench.py [--reference R.json] [--runs 20] [--skip-campaign]

1. One closed-loop 40 s dive at 10 ms communication step through the master
   (3 FMUs + reference + controller + σ monitor): wall time and real-time factor
   (goal >= 200x), best of 3, on the native Gauss-Seidel kernel (the default) and
   on the Python path for comparison.
2. The same closed loop as one monolithic ODE (casadi model of eq. 4 + the same
   control law, continuous in time) with scipy ``solve_ivp`` (RK45, rtol 1e-6),
   best of 3: goal "co-simulation not slower".
3. One 20-run turbulence level (μ = 5 %) on 1 and on 2 local Dask workers, best
   of 5 levels each (goal speed-up >= 1.8x), and the peak memory of the driver
   process before and after (should stay flat in the number of runs). Beside it,
   the same runs on a bare multiprocessing pool of 1 and 2 processes: the
   speed-up this machine gives any scheduler at that run length.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from orchestrator.constants import DEG  # noqa: E402
from orchestrator.cosim.campaign import (  # noqa: E402
    RunSpec,
    close_client,
    draw_seeds,
    execute_run,
    run_campaign,
    start_client,
)
from orchestrator.cosim.master import Master  # noqa: E402
from orchestrator.cosim.scenario import dump_scenario  # noqa: E402
from orchestrator.dive.control import (  # noqa: E402
    Reference,
    TrackingController,
    quasi_steady_alpha0,
)
from orchestrator.dive.scenarios import dive_scenario, dive_scenario_dict  # noqa: E402
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar  # noqa: E402
from orchestrator.kite.model import KiteModel  # noqa: E402

# an optimiser-like reference for (alpha_crit, sigma_ref) = (-2, 2) deg
DEFAULT_OMEGA = {
    "gamma_theta_degps": -5.8,
    "mu_theta_per_s": 0.067,
    "gamma_r_mps": -0.1,
    "mu_r_mps_per_deg": -0.035,
}
ALPHA_CRIT = -2.0 * DEG
DURATION = 40.0
LEVEL_KEY, LEVEL_MU = "units.wind.parameters.intensity_factor", 0.05  # the benchmarked level


def cosimulation(reference: Reference, native: bool) -> tuple[float, float]:
    """Best of 3: (start + stepping [s], the whole ``run()`` with the result table [s]).

    ``native``: the Gauss-Seidel C kernel (the default); False forces the Python path.
    """
    scenario = dive_scenario(reference, ALPHA_CRIT, stop_time=DURATION)
    scenario.stop = [s for s in scenario.stop if s.status != "completed"]
    best, best_total = math.inf, math.inf
    for _ in range(3):
        with Master(scenario) as master:
            master.use_gs_kernel = native
            started = time.perf_counter()
            result = master.run(progress=False)
            total = time.perf_counter() - started
        if result.metadata["gs_kernel"] != native or result.status != "completed":
            raise RuntimeError(f"unexpected run: {result.status}, kernel {native}")
        best = min(best, result.metadata["wall_time_s"])
        best_total = min(best_total, total)
    return best, best_total


def monolithic(reference: Reference) -> tuple[float, int]:
    model = KiteModel(read_polar(DEFAULT_POLAR))
    controller = TrackingController("controller")
    controller.set_parameters({})
    controller.initialize(0.0)
    out = np.zeros(len(controller.outputs))

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        controller.set_inputs(np.array([*x, 10.0, 0.0, 0.0, *reference.evaluate(x[0])]))
        controller.get_outputs(out)
        dx, _tension = model.winch_ode(x, out[:2], [10.0, 0.0, 0.0])
        return np.asarray(dx).ravel()

    alpha0 = quasi_steady_alpha0(reference)
    d0, _, r0, _ = reference.evaluate(reference.theta_start)
    x0 = np.array([reference.theta_start, d0, 500.0, r0, alpha0])
    best = math.inf
    for _ in range(3):
        started = time.perf_counter()
        sol = solve_ivp(rhs, (0.0, DURATION), x0, method="RK45", rtol=1e-6, atol=1e-8)
        best = min(best, time.perf_counter() - started)
    return best, int(sol.nfev)


def campaign_level(
    reference: Reference, runs: int, workers: int, folder: Path, repeat: int = 5
) -> list[float]:
    """Wall times of ``repeat`` levels on a warmed-up local cluster of ``workers``
    processes, started as the command line starts it (start-up excluded; a fresh store
    each): with the native kernel a level lasts about a second, short enough for the
    load of the machine's neighbours to show."""
    doc = dive_scenario_dict(reference, ALPHA_CRIT)
    doc["run"]["stop_time"] = DURATION
    scenario = folder / "scenario.toml"
    scenario.write_text(dump_scenario(doc))
    specs = [
        RunSpec(f"r{i:03d}", s, {LEVEL_KEY: LEVEL_MU}) for i, s in enumerate(draw_seeds(11, runs))
    ]
    # warm-up runs of the level itself, as the pool's: the master a worker keeps for the
    # level's overrides is built there (a run.stop_time override would build another)
    warm = [RunSpec(f"warm{i}", i, {LEVEL_KEY: LEVEL_MU}) for i in range(2 * workers)]
    client = start_client(workers, None)
    try:
        run_campaign(
            scenario,
            warm,
            folder / f"warm{workers}.sqlite",
            client=client,
            progress=False,
            metrics="orchestrator.dive.scenarios:dive_metrics",
        )
        times = []
        for attempt in range(repeat):
            started = time.perf_counter()
            run_campaign(
                scenario,
                specs,
                folder / f"w{workers}_{attempt}.sqlite",
                client=client,
                progress=False,
                metrics="orchestrator.dive.scenarios:dive_metrics",
            )
            times.append(time.perf_counter() - started)
        return times
    finally:
        close_client(client)


def _pool_run(job: tuple[str, int]) -> dict[str, object]:
    path, seed = job
    return execute_run(
        path, {LEVEL_KEY: LEVEL_MU}, seed, "orchestrator.dive.scenarios:dive_metrics"
    )


def pool_levels(
    reference: Reference,
    runs: int,
    folder: Path,
    repeat: int = 5,
    sizes: tuple[int, ...] = (1, 2),
) -> dict[int, float]:
    """The same level's runs on a bare ``multiprocessing`` pool of each of ``sizes``
    processes (no Dask, no store), best of ``repeat``: the ceiling of any scheduler on this
    machine."""
    import multiprocessing

    doc = dive_scenario_dict(reference, ALPHA_CRIT)
    doc["run"]["stop_time"] = DURATION
    scenario = folder / "pool.toml"
    scenario.write_text(dump_scenario(doc))
    jobs = [(str(scenario), seed) for seed in draw_seeds(11, runs)]
    best = {}
    for processes in sizes:
        with multiprocessing.get_context("spawn").Pool(processes) as pool:
            pool.map(_pool_run, jobs[: 2 * processes])  # warm-up: imports, FMUs, kernels
            times = []
            for _ in range(repeat):
                started = time.perf_counter()
                pool.map(_pool_run, jobs, chunksize=1)
                times.append(time.perf_counter() - started)
        best[processes] = min(times)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--reference", help="optimiser JSON (default: a built-in (-2, 2) row)")
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--skip-campaign", action="store_true")
    args = parser.parse_args()
    values = json.loads(Path(args.reference).read_text()) if args.reference else DEFAULT_OMEGA
    reference = Reference.from_paper_units(values)

    steps = DURATION / 0.01
    wall, total = cosimulation(reference, native=True)
    print(
        f"co-simulated dive, {DURATION:.0f} s at 10 ms: {wall:.3f} s wall, "
        f"{DURATION / wall:.0f}x real time ({wall / steps * 1e6:.1f} us/step); goal >= 200x; "
        f"{total:.3f} s with the result table ({DURATION / total:.0f}x)"
    )
    py_wall, _ = cosimulation(reference, native=False)
    print(
        f"  the same on the Python path (use_gs_kernel = False): {py_wall:.3f} s, "
        f"{DURATION / py_wall:.0f}x real time ({py_wall / steps * 1e6:.1f} us/step)"
    )
    mono, nfev = monolithic(reference)
    print(
        f"monolithic solve_ivp (RK45, rtol 1e-6) of the same closed loop: {mono:.3f} s wall "
        f"({nfev} evaluations); co-simulation / monolithic = {wall / mono:.2f} (goal <= 1)"
    )
    if args.skip_campaign:
        return
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with tempfile.TemporaryDirectory() as tmp:
        ones = campaign_level(reference, args.runs, 1, Path(tmp))
        twos = campaign_level(reference, args.runs, 2, Path(tmp))
    one, two = min(ones), min(twos)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(
        f"{args.runs}-run level (mu = 5 %): 1 worker {one:.2f} s, 2 workers {two:.2f} s, "
        f"speed-up {one / two:.2f}x (goal >= 1.8x; warmed-up clusters, best of {len(ones)})"
    )
    print(
        f"  every level [s]: 1 worker {' '.join(f'{t:.2f}' for t in ones)}; "
        f"2 workers {' '.join(f'{t:.2f}' for t in twos)}"
    )
    print(f"driver peak RSS: {rss0 / 1024:.0f} MiB before, {rss1 / 1024:.0f} MiB after the levels")
    with tempfile.TemporaryDirectory() as tmp:
        pool = pool_levels(reference, args.runs, Path(tmp))
    print(
        f"  the same runs on a bare multiprocessing pool (no Dask, no store): 1 process "
        f"{pool[1]:.2f} s, 2 processes {pool[2]:.2f} s, speed-up {pool[1] / pool[2]:.2f}x "
        "(this machine's ceiling for any scheduler)"
    )


if __name__ == "__main__":
    main()

"""Per-run cost of a campaign outside the kernel, its throughput against a bare pool, and
a worker's memory over many runs (a benchmark, not a test).

    python bench/campaign_bench.py [--runs 20] [--repeat 5] [--memory [--memory-runs 10000]]

1. Per-run time outside the kernel (goal <= 2 ms; wall time and the thread's CPU time):
   the 40 s closed-loop dive run as a campaign worker runs it
   (:func:`~orchestrator.cosim.campaign.member.execute_job_run`: the job's folder rebuilt
   once, the master kept and restarted), minus the time spent in the master's stepping
   (``Master._advance``, the native kernel); beside it the same runs with a new master
   each (the scenario parsed, the master built and the FMUs instantiated per run: more
   than the path before masters were kept, which reset cached FMUs). Median and best of
   ``--members`` runs each.
2. A ``--runs``-run level (mu = 5 %) on 2 local Dask workers (the campaign, its store
   included) and the same runs on a bare ``multiprocessing`` pool of 2 processes, measured
   alternately, best of ``--repeat`` each: throughput ratio pool time / campaign time
   (goal >= 0.90).
3. ``--memory``: the RSS of this process running ``--memory-runs`` short members itself
   (0.2 s dives: the member's own memory), then one Dask worker's RSS after a warm-up and
   after as many runs of one campaign, and the driver's (Dask's bookkeeping included).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from dive_bench import (  # noqa: E402
    ALPHA_CRIT,
    DEFAULT_OMEGA,
    DURATION,
    LEVEL_KEY,
    LEVEL_MU,
    campaign_level,
    pool_levels,
)

from orchestrator.cosim.campaign import (  # noqa: E402
    RunSpec,
    close_client,
    draw_seeds,
    masters,
    run_campaign,
    start_client,
)
from orchestrator.cosim.campaign.jobfiles import pack_job  # noqa: E402
from orchestrator.cosim.campaign.member import execute_job_run  # noqa: E402
from orchestrator.cosim.master import Master  # noqa: E402
from orchestrator.cosim.scenario import dump_scenario  # noqa: E402
from orchestrator.dive.control import Reference  # noqa: E402
from orchestrator.dive.scenarios import dive_scenario_dict  # noqa: E402

METRICS = "orchestrator.dive.scenarios:dive_metrics"


def dive_file(folder: Path, stop_time: float = DURATION) -> Path:
    doc = dive_scenario_dict(Reference.from_paper_units(DEFAULT_OMEGA), ALPHA_CRIT)
    doc["run"]["stop_time"] = stop_time
    path = folder / f"dive_{stop_time:g}.toml"
    path.write_text(dump_scenario(doc))
    return path


class KernelClock:
    """Time spent in ``Master._advance`` (the stepping: the native kernel) [s]: wall time
    (``total``) and this thread's CPU time (``cpu``)."""

    def __init__(self) -> None:
        self.total = self.cpu = 0.0
        self._advance = Master._advance

    def __enter__(self) -> KernelClock:
        clock, advance = self, self._advance

        def timed(master: Master, max_steps: int) -> None:
            started, cpu = time.perf_counter(), time.thread_time()
            try:
                advance(master, max_steps)
            finally:
                clock.total += time.perf_counter() - started
                clock.cpu += time.thread_time() - cpu

        Master._advance = timed  # type: ignore[method-assign]
        return self

    def __exit__(self, *exc: object) -> None:
        Master._advance = self._advance  # type: ignore[method-assign]


def outside_kernel(folder: Path, members: int, reuse: bool) -> tuple[list[float], list[float]]:
    """Per-run seconds outside the kernel of ``members`` runs (after 3 warm-up runs): wall
    time, and the thread's CPU time (what another process on the same core does not
    change)."""
    job = pack_job(dive_file(folder))
    seeds = draw_seeds(3, members + 3)
    costs, cpu_costs = [], []
    for i, seed in enumerate(seeds):
        if not reuse:
            masters.close_masters()
        with KernelClock() as kernel:
            started, cpu = time.perf_counter(), time.thread_time()
            record = execute_job_run(job, {LEVEL_KEY: LEVEL_MU}, seed, METRICS)
            elapsed, cpu_elapsed = time.perf_counter() - started, time.thread_time() - cpu
        if record["status"] != "completed":
            raise RuntimeError(f"unexpected run: {record}")
        if i >= 3:
            costs.append(elapsed - kernel.total)
            cpu_costs.append(cpu_elapsed - kernel.cpu)
    masters.close_masters()
    return costs, cpu_costs


def throughput(folder: Path, runs: int, repeat: int) -> tuple[list[float], list[float]]:
    """(campaign level times, pool level times) [s], measured alternately."""
    reference = Reference.from_paper_units(DEFAULT_OMEGA)
    campaign, pool = [], []
    for attempt in range(repeat):
        (folder / f"c{attempt}").mkdir()
        campaign += campaign_level(reference, runs, 2, folder / f"c{attempt}", repeat=1)
        pool.append(pool_levels(reference, runs, folder, repeat=1, sizes=(2,))[2])
    return campaign, pool


def worker_memory(folder: Path, runs: int) -> tuple[float, float, float, float]:
    """(worker RSS after the warm-up, after ``runs`` runs, driver RSS before, after) [MiB]."""
    import psutil

    scenario = dive_file(folder, stop_time=0.2)
    client = start_client(1, None)
    try:

        def rss() -> float:
            (value,) = client.run(lambda: psutil.Process().memory_info().rss).values()  # type: ignore[attr-defined]
            return value / 2**20

        warm = [RunSpec(f"w{i:03d}", i, {LEVEL_KEY: LEVEL_MU}) for i in range(100)]
        run_campaign(scenario, warm, folder / "warm.sqlite", client=client, metrics=METRICS)
        before, driver_before = rss(), psutil.Process().memory_info().rss / 2**20
        specs = [
            RunSpec(f"r{i:05d}", seed, {LEVEL_KEY: LEVEL_MU})
            for i, seed in enumerate(draw_seeds(5, runs))
        ]
        run_campaign(scenario, specs, folder / "many.sqlite", client=client, metrics=METRICS)
        return before, rss(), driver_before, psutil.Process().memory_info().rss / 2**20
    finally:
        close_client(client)


def member_memory(folder: Path, runs: int) -> tuple[float, float]:
    """(RSS after 100 warm-up runs, after ``runs`` runs) [MiB] of this process running the
    members itself as a worker does (no Dask, no store)."""
    import psutil

    job = pack_job(dive_file(folder, stop_time=0.2))
    seeds = draw_seeds(5, runs + 100)
    before = 0.0
    for i, seed in enumerate(seeds):
        if i == 100:
            before = psutil.Process().memory_info().rss / 2**20
        execute_job_run(job, {LEVEL_KEY: LEVEL_MU}, seed, METRICS)
    masters.close_masters()
    return before, psutil.Process().memory_info().rss / 2**20


def _ms(values: list[float]) -> str:
    return f"median {statistics.median(values) * 1e3:.2f} ms, best {min(values) * 1e3:.2f} ms"


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--members", type=int, default=30)
    parser.add_argument("--memory", action="store_true")
    parser.add_argument("--memory-runs", type=int, default=10_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        kept, kept_cpu = outside_kernel(folder, args.members, reuse=True)
        fresh, fresh_cpu = outside_kernel(folder, args.members, reuse=False)
        print(
            f"per run outside the kernel ({DURATION:.0f} s dive): kept master {_ms(kept)} "
            f"(goal <= 2 ms); a new master and new FMU instances each run {_ms(fresh)}; "
            f"ratio of medians {statistics.median(fresh) / statistics.median(kept):.2f}x"
        )
        print(
            f"  the same as CPU time of the worker's thread: kept master {_ms(kept_cpu)}; "
            f"new master {_ms(fresh_cpu)}"
        )
        campaign, pool = throughput(folder, args.runs, args.repeat)
        ratio = min(pool) / min(campaign)
        print(
            f"{args.runs}-run level on 2 workers: campaign best {min(campaign):.2f} s, bare "
            f"pool of 2 processes best {min(pool):.2f} s: throughput {ratio:.2f} of the pool's"
            f" (goal >= 0.90; best of {args.repeat}, measured alternately)"
        )
        print(
            f"  every level [s]: campaign {' '.join(f'{t:.2f}' for t in campaign)}; "
            f"pool {' '.join(f'{t:.2f}' for t in pool)}"
        )
        if args.memory:
            own0, own1 = member_memory(folder, args.memory_runs)
            print(
                f"RSS over {args.memory_runs} members run in this process (no Dask, no store): "
                f"{own0:.1f} MiB after 100 warm-up runs, {own1:.1f} MiB after"
            )
            before, after, d0, d1 = worker_memory(folder, args.memory_runs)
            print(
                f"worker RSS over {args.memory_runs} runs (0.2 s dives, one worker): "
                f"{before:.1f} MiB after 100 warm-up runs, {after:.1f} MiB after "
                f"({after - before:+.1f} MiB); driver {d0:.1f} -> {d1:.1f} MiB"
            )


if __name__ == "__main__":
    main()

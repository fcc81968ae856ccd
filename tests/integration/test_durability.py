"""A campaign killed with SIGKILL at random points and restarted loses and duplicates no
run, and its final table equals an uninterrupted one (issue 6, durable campaigns)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
from support.run_records import comparable, stored_runs

from orchestrator.cosim.campaign import RunStore
from orchestrator.paths import REPO_ROOT

SCENARIO = REPO_ROOT / "scenarios" / "open_loop_turbulence.toml"


def command(out: Path) -> list[str]:
    # 60 open-loop runs of 20 s in turbulence, without stop conditions: about 8 s of work
    return [
        sys.executable,
        "-m",
        "orchestrator.cli",
        "campaign",
        str(SCENARIO),
        "--runs",
        "60",
        "--seed",
        "3",
        "--set",
        "run.stop_time=20.0",
        "--set",
        "stop=[]",
        "--workers",
        "2",
        "--out",
        str(out),
    ]


def table(out: Path) -> pd.DataFrame:
    store = RunStore(out / "runs.sqlite")
    try:
        frame = store.records()
    finally:
        store.close()
    return comparable(frame)


def test_sigkill_at_random_points_loses_and_duplicates_nothing(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    straight = tmp_path / "straight"
    subprocess.run(command(straight), check=True, env=env, capture_output=True, timeout=300)
    killed = tmp_path / "killed"
    rng = random.Random(20261213)
    # kill when the store holds a chosen number of runs (not after a fixed sleep: on a slow
    # machine the cluster's start-up alone can outlast it), plus a random delay within a run
    targets = sorted(rng.sample(range(1, 50), 3))
    kills, partial = 0, []
    for target in targets:
        proc = subprocess.Popen(
            command(killed),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline = time.monotonic() + 240
        while proc.poll() is None and stored_runs(killed) < target:
            if time.monotonic() > deadline:
                break
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, 0.2))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the driver and its Dask workers
            kills += 1
            proc.wait(timeout=60)
            partial.append(stored_runs(killed))
        proc.wait(timeout=60)
    subprocess.run(command(killed), check=True, env=env, capture_output=True, timeout=300)
    final = table(killed)
    # at least one kill hit the campaign in the middle, with runs done and runs to do
    assert any(0 < n < 60 for n in partial), f"no kill landed mid-campaign: {partial}"
    assert len(final) == 60 and final["run_id"].is_unique
    pd.testing.assert_frame_equal(final, table(straight), check_exact=True)

"""A campaign on workers that do not see the project tree: the scheduler and workers run in
a mount namespace (``unshare -m``) where the checkout and the editable install's tree are
hidden under tmpfs, and kitecosim comes from a wheel of this tree; their records equal
those of the same campaign on a local cluster, record for record."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from support.dask_cluster import local_client
from support.run_records import comparable

import orchestrator
from orchestrator.cosim.campaign import (
    RunSpec,
    close_client,
    draw_seeds,
    run_campaign,
    start_client,
)
from orchestrator.kite.metrics import PLANT_METRICS
from orchestrator.paths import REPO_ROOT

pytestmark = pytest.mark.slow

TURBULENT = REPO_ROOT / "scenarios" / "open_loop_turbulence.toml"
BIN = Path(sys.executable).parent  # dask's commands of this interpreter, never PATH's
#: how long the namespace's scheduler and workers get to start [s] (the workers compile
#: the native kernels into their own cache first)
START_TIMEOUT = 120.0


def specs() -> list[RunSpec]:
    return [
        RunSpec(
            f"r{i}", seed, {"run.stop_time": 1.0, "units.wind.parameters.intensity_factor": 0.1}
        )
        for i, seed in enumerate(draw_seeds(515, 4))
    ]


def _unshare_problem() -> str | None:
    if shutil.which("unshare") is None:
        return "no unshare command"
    probe = subprocess.run(
        ["unshare", "-m", "sh", "-c", "mount -t tmpfs none /mnt"],
        capture_output=True,
        text=True,
        check=False,
    )
    if probe.returncode != 0:
        return f"unshare -m with a tmpfs mount is not permitted here: {probe.stderr.strip()}"
    return None


def _hidden_trees() -> list[Path]:
    """This checkout and the tree an editable install of kitecosim points to."""
    trees = {REPO_ROOT.resolve(), Path(orchestrator.__file__).resolve().parents[1]}
    import importlib.metadata

    try:
        direct = importlib.metadata.distribution("kitecosim").read_text("direct_url.json")
    except importlib.metadata.PackageNotFoundError:
        direct = None
    if direct and json.loads(direct).get("dir_info", {}).get("editable"):
        trees.add(Path(json.loads(direct)["url"].removeprefix("file://")).resolve())
    return sorted(trees)


def _bound_back(tree: Path) -> list[str]:
    """What a hidden tree still shows: the first folder of the interpreter's prefix, bound
    back, where the prefix lies inside it (a checkout's own ``.venv``), else nothing."""
    prefix = Path(sys.prefix).resolve()
    return [prefix.relative_to(tree).parts[0]] if prefix.is_relative_to(tree) else []


def _namespace_script(tmp: Path, site: Path) -> str:
    """Shell lines run in the new mount namespace: the trees hidden (the interpreter's
    prefix bound back if it lies inside one), then the scheduler and two workers."""
    prefix = Path(sys.prefix).resolve()
    keep = tmp / "prefix"
    keep.mkdir()
    lines = ["set -e", "mount --make-rprivate /", f"mount --bind {prefix} {keep}"]
    lines += [f"mount -t tmpfs tmpfs {shlex.quote(str(t))}" for t in _hidden_trees()]
    lines += [f"mkdir -p {prefix}", f"mount --bind {keep} {prefix}", f"cd {tmp}"]
    env = (
        f"env -u PYTHONPATH PYTHONPATH={site} KITECOSIM_CACHE={tmp / 'native'} "
        f"KITECOSIM_JOB_CACHE={tmp / 'jobs'} PYTHONNOUSERSITE=1"
    )
    file = tmp / "scheduler.json"
    lines += [
        f"{env} {BIN / 'dask'} scheduler --port 0 --no-dashboard --scheduler-file {file} &",
        f"{env} {BIN / 'dask'} worker --scheduler-file {file} --nworkers 2 --nthreads 1 "
        f"--no-dashboard --local-directory {tmp / 'dask'} &",
        "wait",
    ]
    return "\n".join(lines)


def _wheel_site(tmp: Path) -> Path:
    """This tree built as a wheel (``pip wheel --no-deps``) and installed into a folder."""
    wheels, site = tmp / "wheels", tmp / "site"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet"]
    # build isolation: the build backend pyproject.toml asks for, not this venv's setuptools
    built = subprocess.run(
        [*pip, "wheel", "--no-deps", "-w", wheels, REPO_ROOT], capture_output=True, text=True
    )
    assert built.returncode == 0, f"pip wheel failed: {built.stderr[-2000:]}"
    (wheel,) = wheels.glob("kitecosim-*.whl")
    subprocess.run([*pip, "install", "--no-deps", "--target", site, wheel], check=True)
    return site


@pytest.fixture(scope="module")
def hidden_cluster(
    fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> Iterator[tuple[object, Path]]:
    """A client of a scheduler and 2 workers that see neither tree, and the wheel's site."""
    problem = _unshare_problem()
    if problem:
        pytest.skip(problem)
    tmp = tmp_path_factory.mktemp("anywhere")
    site = _wheel_site(tmp)
    namespace = subprocess.Popen(
        ["unshare", "-m", "sh", "-c", _namespace_script(tmp, site)],
        start_new_session=True,  # its own process group: stopped as one below
        stdout=subprocess.DEVNULL,
        stderr=open(tmp / "namespace.log", "w"),  # noqa: SIM115 - kept for the cluster's life
    )
    client = None
    try:
        deadline = time.monotonic() + START_TIMEOUT
        file = tmp / "scheduler.json"
        while not file.exists() and namespace.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        if not file.exists():
            pytest.fail(f"no scheduler started: {(tmp / 'namespace.log').read_text()[-2000:]}")
        client = start_client(0, json.loads(file.read_text())["address"])
        client.wait_for_workers(2, timeout=START_TIMEOUT)  # type: ignore[attr-defined]
        yield client, site
    finally:
        if client is not None:
            close_client(client)
        os.killpg(namespace.pid, signal.SIGTERM)
        try:
            namespace.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(namespace.pid, signal.SIGKILL)
            namespace.wait()


def test_the_workers_see_no_tree_and_import_the_wheel(hidden_cluster: tuple[object, Path]) -> None:
    import cloudpickle

    client, site = hidden_cluster
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers lack tests/
    seen = client.run(  # type: ignore[attr-defined]
        _what_a_worker_sees, [str(t) for t in _hidden_trees()], str(TURBULENT)
    )
    assert len(seen) == 2
    for package, listings, scenario_visible in seen.values():
        assert Path(package).is_relative_to(site), package
        assert listings == [_bound_back(tree) for tree in _hidden_trees()]
        assert not scenario_visible


def test_a_hidden_tree_campaign_equals_the_local_one(
    hidden_cluster: tuple[object, Path], tmp_path: Path
) -> None:
    client, _ = hidden_cluster
    hidden = run_campaign(
        TURBULENT,
        specs(),
        tmp_path / "hidden.sqlite",
        client=client,
        progress=False,
        metrics=PLANT_METRICS,
    )
    with local_client(2) as local:
        here = run_campaign(
            TURBULENT,
            specs(),
            tmp_path / "local.sqlite",
            client=local,
            progress=False,
            metrics=PLANT_METRICS,
        )
    assert set(hidden["status"]) == {"completed"}
    # the same code on the same FMU binaries: equal records, bit for bit
    assert comparable(hidden).equals(comparable(here))


def _what_a_worker_sees(trees: list[str], scenario: str) -> tuple[str, list[list[str]], bool]:
    import orchestrator as package

    return package.__file__, [os.listdir(t) for t in trees], os.path.exists(scenario)

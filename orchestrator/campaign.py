"""Monte-Carlo campaigns: many seeded runs of one scenario, on Dask, durable and resumable.

A campaign is a list of :class:`RunSpec` (a run id, a seed and scenario overrides
such as ``{"units.wind.parameters.intensity_factor": 0.08}``). Seeds come from
one master seed (:func:`draw_seeds`), so a campaign is reproducible and every
run sees different turbulence.

Runs execute on a Dask cluster: a local one by default (``workers`` processes,
one thread each), or an existing scheduler (``scheduler="tcp://host:8786"``).
Each worker process instantiates the FMUs once and resets them between runs.
Every finished run is written at once, in its own transaction, to a SQLite
store; a rerun with the same store skips what is done, so an interrupted
campaign resumes where it stopped and never duplicates a run. A run whose unit
fails becomes a record with status ``error`` and its reason; a worker that dies
is replaced by Dask, which retries its run once, after which the run is recorded
as failed.
"""

from __future__ import annotations

import atexit
import copy
import importlib
import json
import math
import sqlite3
import sys
import threading
import time as wallclock
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.errors import KitecosimError, ScenarioError

#: per-run record columns always present (metrics add their own)
BASE_COLUMNS = ("run_id", "seed", "status", "end_time_s", "reason", "wall_time_s")


class CampaignError(KitecosimError, RuntimeError):
    """A campaign cannot start or go on (unreachable scheduler, bad store, bad specs)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign.

    Attributes
    ----------
    run_id : str
        Unique key in the store.
    seed : int
        Master seed of the run (``run.seed``).
    overrides : dict
        Dotted scenario keys to set, e.g. ``{"units.wind.parameters.intensity_factor": 0.1}``.
    tags : dict
        Extra columns copied into the record (e.g. the level of a search).
    """

    run_id: str
    seed: int
    overrides: dict[str, object] = field(default_factory=dict)
    tags: dict[str, object] = field(default_factory=dict)


def draw_seeds(master_seed: int, count: int, stream: str = "") -> list[int]:
    """``count`` run seeds from one master seed (numpy SeedSequence), stable across
    processes and platforms. ``stream`` separates independent families of runs."""
    key = [master_seed & 0xFFFFFFFF] + [ord(c) for c in stream]
    seq = np.random.SeedSequence(key)
    return [int(s & 0x7FFFFFFF) for s in seq.generate_state(count, dtype=np.uint32)]


def apply_overrides(data: dict, overrides: dict[str, object], file: str) -> dict:
    """A copy of a scenario dict with dotted keys set (tables created as needed)."""
    out = copy.deepcopy(data)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node = out
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(
                    file, dotted, "override goes through a value that is not a table"
                )
        node[parts[-1]] = value
    return out


# ---------------------------------------------------------------- worker side

_UNIT_CACHE: dict[tuple[int, str, str], object] = {}


def _close_cache() -> None:
    for unit in _UNIT_CACHE.values():
        unit.close()  # type: ignore[attr-defined]
    _UNIT_CACHE.clear()


atexit.register(_close_cache)


def _cached_units(scenario: object) -> dict[str, object]:
    """FMU units of this worker thread, instantiated once, reset for each run (per
    thread: a worker with several threads runs several maneuvers at once)."""
    from orchestrator.fmu_unit import FmuUnit
    from orchestrator.system import read_ssd

    system = read_ssd(scenario.system)  # type: ignore[attr-defined]
    units = {}
    for name, path in system.components.items():
        override = scenario.units.get(name)  # type: ignore[attr-defined]
        fmu = str(override.fmu if override and override.fmu else path)
        key = (threading.get_ident(), name, fmu)
        unit = _UNIT_CACHE.get(key)
        if unit is None:
            unit = FmuUnit(name, Path(fmu))
            _UNIT_CACHE[key] = unit
        else:
            unit.reset()  # type: ignore[attr-defined]
        units[name] = unit
    return units


def default_metrics(result: object) -> dict[str, float]:
    """Metrics of any plant run: tension minimum, turbulence maximum, final tether length."""
    data = result.data  # type: ignore[attr-defined]
    metrics: dict[str, float] = {}
    if "kite.tension" in data:
        metrics["tension_min_N"] = float(data["kite.tension"].min())
    if "wind.turbulence_norm" in data:
        metrics["turbulence_max_mps"] = float(data["wind.turbulence_norm"].max())
    if "winch.tether_length" in data:
        metrics["tether_length_end_m"] = float(data["winch.tether_length"].iloc[-1])
    return metrics


def _resolve(spec: str) -> Callable[[object], dict[str, float]]:
    module, _, name = spec.partition(":")
    return getattr(importlib.import_module(module), name)


def execute_run(
    scenario_file: str, overrides: dict[str, object], seed: int, metrics: str
) -> dict[str, object]:
    """Run one campaign member in this process and return its record (no store access)."""
    from orchestrator.master import Master
    from orchestrator.scenario import parse_scenario

    path = Path(scenario_file)
    data = tomllib.loads(path.read_text())
    data = apply_overrides(data, {**overrides, "run.seed": seed}, str(path))
    scenario = parse_scenario(data, path)
    started = wallclock.perf_counter()
    master = Master(scenario, units=_cached_units(scenario))
    try:
        result = master.run(progress=False)
    finally:
        master.close()
    record: dict[str, object] = {
        "status": result.status,
        "end_time_s": float(result.end_time),
        "reason": result.reason,
        "wall_time_s": wallclock.perf_counter() - started,
    }
    record.update(_resolve(metrics)(result))
    return record


# ---------------------------------------------------------------- store


class RunStore:
    """Durable per-run records in SQLite (one transaction per record).

    Parameters
    ----------
    path : Path
        The database file (created with its folder).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._db = sqlite3.connect(self.path, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS runs (run_id TEXT PRIMARY KEY, seed INTEGER NOT NULL,"
                " status TEXT NOT NULL, record TEXT NOT NULL)"
            )
        except sqlite3.DatabaseError as exc:
            raise CampaignError(f"{self.path}: not a usable campaign store ({exc})") from exc

    def done(self) -> set[str]:
        """Run ids already recorded."""
        return {row[0] for row in self._db.execute("SELECT run_id FROM runs")}

    def add(self, record: dict[str, object]) -> None:
        """Write one finished run atomically; a second record of the same id is refused."""
        text = json.dumps(record, sort_keys=True, allow_nan=True)
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")
            self._db.execute(
                "INSERT OR IGNORE INTO runs (run_id, seed, status, record) VALUES (?, ?, ?, ?)",
                (record["run_id"], record["seed"], record["status"], text),
            )

    def records(self) -> pd.DataFrame:
        """All records, sorted by run id (so a table does not depend on completion order)."""
        rows = [
            json.loads(r[0]) for r in self._db.execute("SELECT record FROM runs ORDER BY run_id")
        ]
        return pd.DataFrame(rows)

    def close(self) -> None:
        self._db.close()


# ---------------------------------------------------------------- driver


@dataclass
class CampaignProgress:
    """Counts shown while a campaign runs."""

    total: int
    done: int = 0
    failed: int = 0
    started: float = field(default_factory=wallclock.perf_counter)

    def line(self) -> str:
        elapsed = wallclock.perf_counter() - self.started
        eta = elapsed / self.done * (self.total - self.done) if self.done else math.nan
        return (
            f"\r  runs {self.done}/{self.total}  failures {self.failed}  "
            f"elapsed {elapsed:6.1f} s  eta {eta:6.1f} s"
        )


def start_client(workers: int, scheduler: str | None) -> object:
    """A Dask client: on the scheduler at ``scheduler``, else on a new local cluster of
    ``workers`` processes with one thread each. Close it with :func:`close_client`."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - dask is a declared dependency
        raise CampaignError(
            "dask[distributed] is not installed: pip install 'kitecosim[campaign]'"
        ) from exc
    if scheduler:
        try:
            return Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from exc
    if workers < 1:
        raise CampaignError(f"--workers must be >= 1, got {workers}")
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=40,
    )
    return Client(cluster)


def close_client(client: object) -> None:
    """Close a client of :func:`start_client` and the local cluster it started, if any."""
    client.close()  # type: ignore[attr-defined]
    cluster = getattr(client, "cluster", None)
    if cluster is not None:
        cluster.close()


def run_campaign(
    scenario_file: Path,
    specs: Iterable[RunSpec],
    store_path: Path,
    workers: int = 2,
    scheduler: str | None = None,
    metrics: str = "orchestrator.campaign:default_metrics",
    progress: bool | None = None,
    client: object | None = None,
    stop_when: Callable[[list[dict[str, object]]], bool] | None = None,
) -> pd.DataFrame:
    """Run every spec not yet in the store; return all records of the store.

    Parameters
    ----------
    scenario_file : Path
        The scenario TOML every run starts from.
    specs : iterable of RunSpec
        The runs (ids must be unique).
    store_path : Path
        SQLite store; reused to resume.
    workers : int
        Worker processes of the local cluster (ignored with ``scheduler`` or ``client``).
    scheduler : str, optional
        Address of an existing Dask scheduler.
    metrics : str
        ``module:function`` computing extra record columns from a RunResult.
    progress : bool, optional
        Progress line on stderr (default: when stderr is a terminal).
    client : dask.distributed.Client, optional
        A client to reuse across campaigns (not closed here).
    stop_when : callable, optional
        Called with the records finished so far in this call; when it returns True,
        runs not yet started are cancelled (e.g. a level that already failed twice).
    """
    scenario_file = Path(scenario_file).resolve()
    if not scenario_file.exists():
        raise CampaignError(f"{scenario_file}: no such scenario file")
    specs = list(specs)
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise CampaignError("run ids of a campaign must be unique")
    _resolve(metrics)  # fail early on a bad metrics path
    store = RunStore(store_path)
    try:
        todo = [s for s in specs if s.run_id not in store.done()]
        show = sys.stderr.isatty() if progress is None else progress
        state = CampaignProgress(total=len(specs), done=len(specs) - len(todo))
        if todo:
            own = client is None
            client = client or start_client(workers, scheduler)
            try:
                _submit_all(client, scenario_file, todo, metrics, store, state, show, stop_when)
            finally:
                if own:
                    close_client(client)
            if show:
                sys.stderr.write("\n")
        return store.records()
    finally:
        store.close()


def _submit_all(
    client: object,
    scenario_file: Path,
    todo: list[RunSpec],
    metrics: str,
    store: RunStore,
    state: CampaignProgress,
    show: bool,
    stop_when: Callable[[list[dict[str, object]]], bool] | None,
) -> None:
    from dask.distributed import as_completed

    # one map, not a submit per run: one message to the scheduler for the whole batch
    submitted = client.map(  # type: ignore[attr-defined]
        execute_run,
        [str(scenario_file)] * len(todo),
        [spec.overrides for spec in todo],
        [spec.seed for spec in todo],
        [metrics] * len(todo),
        pure=False,
        retries=1,
    )
    futures = dict(zip(submitted, todo, strict=True))
    finished: list[dict[str, object]] = []
    # results fetched by the iterator as runs finish (no extra round trip per run)
    iterator = as_completed(list(futures), with_results=True, raise_errors=False)
    for future, outcome in iterator:
        spec = futures[future]
        base = {"run_id": spec.run_id, "seed": spec.seed, **spec.tags}
        if future.cancelled():
            continue
        if future.status == "error":
            # with raise_errors=False an erred future's result is (type, exception, traceback)
            outcome = outcome[1] if isinstance(outcome, tuple) else outcome
        if isinstance(outcome, ScenarioError):  # bad input: stop, keep what is stored
            _cancel_unfinished(futures)
            raise CampaignError(f"run {spec.run_id}: {outcome}") from outcome
        if isinstance(outcome, dict):
            record = {**base, **outcome}
        else:  # a lost worker or a crash (the exception) becomes a failed run
            exc = outcome
            record = {
                **base,
                "status": "error",
                "end_time_s": math.nan,
                "reason": f"worker failed: {type(exc).__name__}: {exc}",
                "wall_time_s": math.nan,
            }
        store.add(record)
        finished.append(record)
        state.done += 1
        state.failed += record["status"] != "completed"
        if show:
            sys.stderr.write(state.line())
            sys.stderr.flush()
        if stop_when is not None and stop_when(finished):
            _cancel_unfinished(futures)
            break


def _cancel_unfinished(futures: Iterable[object]) -> None:
    for future in futures:
        if not future.done():  # type: ignore[attr-defined]
            future.cancel()  # type: ignore[attr-defined]

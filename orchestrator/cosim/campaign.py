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
fails, or whose metrics function raises, becomes a record with status ``error``
and its reason; a worker that dies is replaced by Dask, which retries its run
once, after which the run is recorded as failed. Bad input found on a worker
(a :class:`~orchestrator.errors.ScenarioError`) stops the campaign; it comes
back as a value, so Dask neither retries nor logs it.

A store knows its job: the first call writes a job description into it (a JSON
dict: the scenario document, the overrides, the master seed, the metrics
function, the sha256 of the files the runs read; see :func:`campaign_job`), and
a later call with another job is refused with one line naming the differences,
before any run; ``force_new`` discards the old store instead. A store without a
job record but with runs (made by an earlier kitecosim) is refused as well. The
run count is not part of a campaign's job: :func:`draw_seeds` is
prefix-consistent (the first 10 of 30 seeds are the 10 seeds of a 10-run
campaign), so a rerun with more runs extends a campaign and one with fewer
reports the requested subset. Results only ever list the runs of the request.

A local cluster's worker processes do not see Ctrl-C (SIGINT is blocked in the
threads that start them): the driver alone is interrupted, closes the cluster
with Dask's logs silenced, and the command ends with one line.
"""

from __future__ import annotations

import atexit
import contextlib
import copy
import json
import logging
import math
import signal
import sqlite3
import sys
import threading
import time as wallclock
import tomllib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.compat import import_named_module
from orchestrator.cosim.scenario import read_scenario_document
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
    from orchestrator.cosim.fmu import FmuUnit
    from orchestrator.cosim.ssp import read_ssd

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


def resolve_metrics(spec: str, option: str = "--metrics") -> Callable[[object], dict[str, float]]:
    """The metrics function named by ``module:function``.

    Raises
    ------
    CampaignError
        Naming ``option`` and ``spec`` when the text is not ``module:function``, the
        module cannot be imported or has no such function.
    """
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise CampaignError(f"{option} {spec!r}: expected module:function")
    try:
        target = import_named_module(module)
    except ImportError as exc:
        raise CampaignError(f"{option} {spec!r}: cannot import {module} ({exc})") from exc
    function = getattr(target, name, None)
    if not callable(function):
        raise CampaignError(f"{option} {spec!r}: {module} has no function {name!r}")
    return function  # type: ignore[no-any-return]


def execute_run(
    scenario_file: str, overrides: dict[str, object], seed: int, metrics: str
) -> dict[str, object]:
    """Run one campaign member in this process and return its record (no store access).

    A metrics function that raises gives a record with status ``error`` and the reason
    ``metrics module:function: ExcType: message``; bad input raises (ScenarioError,
    CampaignError for a metrics path that does not resolve here).
    """
    from orchestrator.cosim.master import Master
    from orchestrator.cosim.scenario import parse_scenario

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
    function = resolve_metrics(metrics)
    try:
        values = function(result)
    except Exception as exc:  # noqa: BLE001 - any failure of user code is the run's error
        detail = " ".join(str(exc).split())  # one line in the record and on the terminal
        record.update(status="error", reason=f"metrics {metrics}: {type(exc).__name__}: {detail}")
    else:
        record.update(values)
    return record


def _dask_run(
    scenario_file: str, overrides: dict[str, object], seed: int, metrics: str
) -> dict[str, object] | KitecosimError:
    """:func:`execute_run` as Dask calls it: bad input comes back as a value (the
    driver stops the campaign on it), so Dask neither logs it nor retries it."""
    try:
        return execute_run(scenario_file, overrides, seed, metrics)
    except KitecosimError as exc:
        return exc


# ---------------------------------------------------------------- store


def campaign_job(
    scenario: dict,
    overrides: dict[str, object],
    master_seed: int,
    metrics: str,
    files: dict[str, str] | None = None,
) -> dict[str, object]:
    """The job description of a ``kitecosim campaign`` store.

    Parameters
    ----------
    scenario : dict
        The scenario document (the parsed TOML of the scenario file, before overrides).
    overrides : dict
        The dotted keys set for every run (``--set``).
    master_seed : int
        The seed the run seeds are drawn from (:func:`draw_seeds`).
    metrics : str
        ``module:function`` of the per-run metrics.
    files : dict, optional
        ``{relative path: sha256}`` of the files the runs read (system, FMUs, data).

    The run count is not part of it: the seeds of N runs are the first N of any longer
    campaign (:func:`draw_seeds` is prefix-consistent).
    """
    return {
        "command": "campaign",
        "scenario": scenario,
        "overrides": dict(overrides),
        "seed": int(master_seed),
        "metrics": metrics,
        "files": dict(files or {}),
    }


#: top-level job keys shown first when two jobs differ (then the others, sorted)
_KEY_ORDER = ("command", "seed", "runs", "max_failures", "metrics", "overrides", "scenario")
#: differences named in a refusal before "and K more"
_SHOWN_DIFFERENCES = 3


def _job_text(job: dict[str, object]) -> str:
    # canonical text: compared as text, so a NaN of a TOML document equals itself
    return json.dumps(job, sort_keys=True, allow_nan=True, default=str)


def _flatten(value: object, prefix: str = "") -> dict[str, str]:
    """Dotted keys of nested dicts -> JSON text of their leaf values."""
    if isinstance(value, dict) and value:
        flat: dict[str, str] = {}
        for key, item in value.items():
            flat.update(_flatten(item, f"{prefix}.{key}" if prefix else str(key)))
        return flat
    return {prefix: json.dumps(value, sort_keys=True, allow_nan=True, default=str)}


def _short(text: str | None, width: int = 60) -> str:
    if text is None:
        return "(none)"
    return text if len(text) <= width else text[: width - 3] + "..."


def job_differences(old: dict[str, object], new: dict[str, object]) -> list[str]:
    """``key: old -> new`` for every dotted key whose value differs, most telling first."""
    a, b = _flatten(old), _flatten(new)

    def rank(key: str) -> tuple[bool, int, str]:
        top = key.split(".", 1)[0]
        prose = key.endswith(".description")  # free text: the least telling, last
        return (prose, _KEY_ORDER.index(top) if top in _KEY_ORDER else len(_KEY_ORDER), key)

    keys = sorted(set(a) | set(b), key=rank)
    return [f"{k}: {_short(a.get(k))} -> {_short(b.get(k))}" for k in keys if a.get(k) != b.get(k)]


def remove_store(path: Path) -> None:
    """Delete a SQLite store and its ``-wal``, ``-shm`` and ``-journal`` files."""
    for suffix in ("", "-wal", "-shm", "-journal"):
        part = Path(f"{path}{suffix}")
        try:
            part.unlink(missing_ok=True)
        except OSError as exc:
            raise CampaignError(f"{part}: cannot remove the old store ({exc})") from exc


_HOW_TO_GO_ON = "rerun with --force-new to discard them, or choose another --out"


class RunStore:
    """Durable per-run records in SQLite (one transaction per record).

    Parameters
    ----------
    path : Path
        The database file (created with its folder).
    job : dict, optional
        The job the caller will run (e.g. :func:`campaign_job`): written into a new store,
        compared with the one of an existing store. Without it the store is opened as it is
        (to read it).
    force_new : bool
        Delete an existing store first.

    Raises
    ------
    CampaignError
        The file is not a store; or, with ``job``, the store holds runs of another job or
        runs without a job record (the message names the store and the differences).
    """

    def __init__(
        self, path: Path, job: dict[str, object] | None = None, force_new: bool = False
    ) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise CampaignError(
                f"{self.path.parent}: cannot create the store folder ({exc})"
            ) from exc
        if force_new:
            remove_store(self.path)
        try:
            self._db = sqlite3.connect(self.path, isolation_level=None)
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS runs (run_id TEXT PRIMARY KEY, seed INTEGER NOT NULL,"
                " status TEXT NOT NULL, record TEXT NOT NULL)"
            )
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)"
            )
        except sqlite3.DatabaseError as exc:
            raise CampaignError(f"{self.path}: not a usable campaign store ({exc})") from exc
        if job is not None:
            try:
                self._claim(job)
            except BaseException:
                self._db.close()
                raise

    def _claim(self, job: dict[str, object]) -> None:
        """Write ``job`` into a new store, or check it against the stored one."""
        text = _job_text(job)
        with self._db:
            self._db.execute("BEGIN IMMEDIATE")  # two drivers on one store: one claims it
            row = self._db.execute("SELECT value FROM meta WHERE key = 'job'").fetchone()
            if row is None:
                count = self._db.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
                if count:
                    raise CampaignError(
                        f"{self.path}: made by an earlier kitecosim without a job record "
                        f"({count} runs); {_HOW_TO_GO_ON}"
                    )
                self._db.execute("INSERT INTO meta (key, value) VALUES ('job', ?)", (text,))
                return
        if row[0] == text:
            return
        try:
            stored = json.loads(row[0])
        except json.JSONDecodeError as exc:
            raise CampaignError(f"{self.path}: unreadable job record ({exc})") from exc
        diffs = job_differences(stored, json.loads(text))
        shown = ", ".join(diffs[:_SHOWN_DIFFERENCES])
        if len(diffs) > _SHOWN_DIFFERENCES:
            shown += f" and {len(diffs) - _SHOWN_DIFFERENCES} more"
        raise CampaignError(
            f"{self.path}: holds the runs of another job ({shown}); {_HOW_TO_GO_ON}"
        )

    def job(self) -> dict[str, object] | None:
        """The job description kept in the store (None for a store of an earlier version)."""
        row = self._db.execute("SELECT value FROM meta WHERE key = 'job'").fetchone()
        return None if row is None else json.loads(row[0])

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

    def records(self, ids: Iterable[str] | None = None) -> pd.DataFrame:
        """Records sorted by run id (so a table does not depend on completion order): all of
        them, or those of the run ids ``ids``."""
        wanted = None if ids is None else set(ids)
        rows = [
            json.loads(record)
            for run_id, record in self._db.execute(
                "SELECT run_id, record FROM runs ORDER BY run_id"
            )
            if wanted is None or run_id in wanted
        ]
        if not rows:  # the columns every record has, so that an empty table can be indexed
            return pd.DataFrame(columns=list(BASE_COLUMNS))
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


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    """SIGINT blocked in this thread while the block runs.

    Threads started meanwhile (Dask's IO loop of a new cluster) keep the blocked mask for
    good, and so do the processes they start (the workers, spawned again after a crash):
    a Ctrl-C on the terminal, sent to the whole process group, reaches the driver's main
    thread alone, which then closes the cluster. A Ctrl-C during the block is not lost:
    it is raised when the block ends. Outside the main thread (no Ctrl-C there), a no-op.
    """
    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):
        yield
        return
    # multiprocessing starts its resource tracker with the first process it spawns and
    # then *unblocks* SIGINT in the spawning thread (Dask's IO loop): start it here first
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a pending Ctrl-C is raised here


@contextlib.contextmanager
def _dask_silenced() -> Iterator[None]:
    """Dask's log handlers at CRITICAL (the closing of a cluster whose workers are busy or
    lost logs warnings and errors that are not the user's concern)."""
    from distributed.utils import silence_logging_cmgr

    with silence_logging_cmgr(logging.CRITICAL):
        yield


def start_client(workers: int, scheduler: str | None) -> object:
    """A Dask client: on the scheduler at ``scheduler``, else on a new local cluster of
    ``workers`` processes with one thread each. Close it with :func:`close_client`.

    The local cluster's logs are silenced (a run's failure reaches the user as its record
    or as one CampaignError line), and its workers do not receive Ctrl-C (see
    :func:`_sigint_blocked`).
    """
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
    cluster = client = None
    try:
        with _sigint_blocked():
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,
            )
            client = Client(cluster)
    except BaseException:  # a Ctrl-C during the start-up: leave no cluster behind
        if client is not None:
            close_client(client)
        elif cluster is not None:
            with _sigint_blocked(), _dask_silenced():
                cluster.close()
        raise
    return client


def close_client(client: object) -> None:
    """Close a client of :func:`start_client` and the local cluster it started, if any.

    Quietly (Dask's logs silenced) and to the end: a Ctrl-C meanwhile is raised after.
    """
    with _sigint_blocked(), _dask_silenced():
        client.close()  # type: ignore[attr-defined]
        cluster = getattr(client, "cluster", None)
        if cluster is not None:
            cluster.close()


def check_scenario(data: dict, path: Path) -> None:
    """Check a campaign's scenario document (overrides applied) in this process, before
    dispatching.

    Parses it and builds its :class:`Master` once (the units check every parameter name and
    value), then frees it: a ``--set`` typo is one ScenarioError here, not an error on
    every worker.

    Raises
    ------
    ScenarioError, UnitError
        Naming the file (``path``) and the key.
    """
    from orchestrator.cosim.master import Master
    from orchestrator.cosim.scenario import parse_scenario

    Master(parse_scenario(data, Path(path).resolve())).close()


def run_campaign(
    scenario_file: Path,
    specs: Iterable[RunSpec],
    store_path: Path,
    workers: int = 2,
    scheduler: str | None = None,
    metrics: str = "orchestrator.cosim.campaign:default_metrics",
    progress: bool | None = None,
    client: object | None = None,
    stop_when: Callable[[list[dict[str, object]]], bool] | None = None,
    job: dict[str, object] | None = None,
    force_new: bool = False,
    say_resuming: bool = True,
) -> pd.DataFrame:
    """Run every spec not yet in the store; return the records of ``specs``.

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
    job : dict, optional
        The job description kept in the store (:func:`campaign_job`); default: the
        scenario document and ``metrics``. A store of another job is refused.
    force_new : bool
        Discard an existing store first.
    say_resuming : bool
        Write ``resuming: N of M runs done`` on stderr when runs of ``specs`` are stored.

    Returns
    -------
    pandas.DataFrame
        The records of the run ids of ``specs`` that are stored (never other runs of the
        store), sorted by run id.

    Raises
    ------
    CampaignError
        Bad specs, a metrics path that does not resolve, a store of another job (before
        any run), bad input found on a worker (naming the run).
    """
    scenario_file = Path(scenario_file).resolve()
    if not scenario_file.exists():
        raise CampaignError(f"{scenario_file}: no such scenario file")
    specs = list(specs)
    ids = [s.run_id for s in specs]
    if len(set(ids)) != len(ids):
        raise CampaignError("run ids of a campaign must be unique")
    resolve_metrics(metrics)  # fail early on a bad metrics path
    if job is None:
        job = {"scenario": read_scenario_document(scenario_file)[0], "metrics": metrics}
    store = RunStore(store_path, job=job, force_new=force_new)
    try:
        done = store.done() & set(ids)
        todo = [s for s in specs if s.run_id not in done]
        if done and say_resuming:
            print(f"resuming: {len(done)} of {len(specs)} runs done", file=sys.stderr, flush=True)
        show = sys.stderr.isatty() if progress is None else progress
        state = CampaignProgress(total=len(specs), done=len(done))
        if todo:
            own = client is None
            client = client or start_client(workers, scheduler)
            try:
                _submit_all(client, scenario_file, todo, metrics, store, state, show, stop_when)
            finally:
                if show:  # end the progress line, also when interrupted
                    sys.stderr.write("\n")
                if own:
                    close_client(client)
        return store.records(ids)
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
        _dask_run,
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
        if isinstance(outcome, ScenarioError | CampaignError):  # bad input: stop, keep the store
            _cancel_unfinished(futures)
            raise CampaignError(f"run {spec.run_id}: {outcome}") from outcome
        if isinstance(outcome, dict):
            record = {**base, **outcome}
        else:  # a unit that cannot start, a lost worker or a crash becomes a failed run
            exc = outcome
            reason = (
                str(exc)
                if isinstance(exc, KitecosimError)
                else f"worker failed: {type(exc).__name__}: {exc}"
            )
            record = {
                **base,
                "status": "error",
                "end_time_s": math.nan,
                "reason": reason,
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

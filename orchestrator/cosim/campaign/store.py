"""The SQLite store of a campaign: one durable record per finished run, and the job it holds.

Every finished run is written at once, in its own transaction; a rerun with the same store
skips what is done, so an interrupted campaign resumes where it stopped and never
duplicates a run.

A store knows its job: the first call writes a job description into it (a JSON dict: the
scenario document, the overrides, the master seed, the metrics function, the sha256 of the
files the runs read; see :func:`campaign_job`), and a later call with another job is
refused with one line naming the differences, before any run; ``force_new`` discards the
old store instead. A store without a job record but with runs (made by an earlier
kitecosim) is refused as well. The run count is not part of a campaign's job (the seeds of
N runs are the first N of any longer campaign, see
:func:`~orchestrator.cosim.campaign.runs.draw_seeds`).
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from orchestrator.errors import CampaignError

#: per-run record columns always present (metrics add their own)
BASE_COLUMNS = ("run_id", "seed", "status", "end_time_s", "reason", "wall_time_s")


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
        The seed the run seeds are drawn from
        (:func:`~orchestrator.cosim.campaign.runs.draw_seeds`).
    metrics : str
        ``module:function`` of the per-run metrics.
    files : dict, optional
        ``{relative path: sha256}`` of the files the runs read (system, FMUs, data).

    The run count is not part of it: the seeds of N runs are the first N of any longer
    campaign (:func:`~orchestrator.cosim.campaign.runs.draw_seeds` is prefix-consistent).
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

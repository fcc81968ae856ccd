"""Admissible turbulence μ† of a dive (Table 1's last two columns).

μ† is the highest intensity factor μ of eq. (12), in 1 % steps, for which ``runs``
(20) seeded maneuvers complete with at most ``max_failures`` (1) failure of the
stop conditions (13); ‖W̄_t‖ is the largest turbulence norm seen in the completed
runs of that level. That is the paper's criterion: a completion flagged for its
tracking or its input limits (``completed_untracked``, ``completed_limited``,
:mod:`orchestrator.dive.outcome`) counts as completed, and each level reports how many
of its runs were flagged (``flagged``). A failed run has no cycle power (NaN), so the
level's figures never average one in.

Search: bisection between a passing and a failing level, assuming that passing is
monotone in μ (more turbulence never helps on average), and ending only when the
two levels that decide the answer, μ† (passes) and μ† + 1 (fails), have both been
run in full. A level stops early as soon as it has more failures than allowed
(its outcome is then decided), so failing levels cost few runs. Every run is
stored (one SQLite store per row), so a rerun resumes and a finished search
costs nothing (no cluster is started). Seeds: one family per level, drawn from
the master seed.

The store knows its job (:func:`robustness_job`: the dive scenario document, the
runs per level, the failures allowed, the master seed and the metrics): a search
of another row, or with other settings, on the same folder is refused before
anything runs or is written (the folder's ``scenario.toml`` included), unless
``force_new`` discards the old store. ``μ_max`` is not part of the job: a level's
outcome does not depend on it.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from orchestrator.cosim.bundle import bundle_scenario, describe_bundle
from orchestrator.cosim.campaign import (
    RunSpec,
    RunStore,
    close_client,
    draw_seeds,
    run_campaign,
    start_client,
)
from orchestrator.dive.outcome import COMPLETED_STATUSES
from orchestrator.errors import CampaignError

METRICS = "orchestrator.dive.scenarios:dive_metrics"
#: failures a turbulence level may have in its runs (the paper's 1 in 20)
MAX_FAILURES = 1


@dataclass(frozen=True)
class LevelResult:
    """One turbulence level: how many runs, how many failed, did it pass, and how many
    completed flagged (off their reference, or long on an input limit)."""

    mu_pct: int
    runs: int
    failures: int
    passed: bool
    turbulence_max_mps: float  # over the completed runs [m/s]
    flagged: int = 0


def _failed(status: object) -> bool:
    """A failure of eq. (13) (or an error): the run did not complete its maneuver."""
    return status not in COMPLETED_STATUSES


@dataclass
class AdmissibleTurbulence:
    """μ† [%] (None if even μ = 0 fails; ``capped`` if μ_max itself passes) and ‖W̄_t‖."""

    mu_dagger_pct: int | None
    wt_max_mps: float
    capped: bool
    levels: list[LevelResult] = field(default_factory=list)

    def levels_frame(self) -> pd.DataFrame:
        return pd.DataFrame([lv.__dict__ for lv in sorted(self.levels, key=lambda lv: lv.mu_pct)])


def robustness_job(
    scenario: dict,
    runs: int,
    max_failures: int,
    master_seed: int,
    metrics: str = METRICS,
) -> dict[str, object]:
    """The job description of a μ† search's store (see
    :class:`~orchestrator.cosim.campaign.RunStore`).

    Parameters
    ----------
    scenario : dict
        The dive scenario document (its wind intensity is set per level); the job holds
        it as its store folder does (relative paths, :mod:`orchestrator.cosim.bundle`) and the
        sha256 of every file it reads.
    runs, max_failures : int
        Maneuvers per level and failures allowed: they decide a level's outcome.
    master_seed : int
        The seed every level's seeds derive from.
    metrics : str
        ``module:function`` of the per-run metrics.
    """
    bundle = describe_bundle(scenario, None)
    return {
        "command": "robustness",
        "scenario": bundle.document,
        "runs": int(runs),
        "max_failures": int(max_failures),
        "seed": int(master_seed),
        "metrics": metrics,
        "files": bundle.files,
    }


def claim_store(store_dir: Path, job: dict[str, object], force_new: bool = False) -> int:
    """Check (or write) the job of the store in ``store_dir`` and return its stored runs.

    Raises
    ------
    CampaignError
        The folder cannot hold a store, or its store holds another job (one line naming
        the store and the differences).
    """
    store = RunStore(Path(store_dir) / "runs.sqlite", job=job, force_new=force_new)
    try:
        return len(store.done())
    finally:
        store.close()


def _stored(store: Path, mu_pct: int) -> pd.DataFrame:
    if not store.exists():
        return pd.DataFrame()
    records = RunStore(store)
    try:
        frame = records.records()
    finally:
        records.close()
    return frame[frame["mu_pct"] == mu_pct] if len(frame) else frame


def admissible_turbulence(
    scenario: dict,
    store_dir: Path,
    runs: int = 20,
    max_failures: int = MAX_FAILURES,
    mu_max_pct: int = 30,
    master_seed: int = 0,
    workers: int = 2,
    scheduler: str | None = None,
    client: object | None = None,
    progress: bool | None = None,
    force_new: bool = False,
) -> AdmissibleTurbulence:
    """Search μ† for one dive scenario (a scenario document, see
    :mod:`orchestrator.dive.scenarios`).

    Parameters
    ----------
    scenario : dict
        The dive scenario document; its wind intensity is overridden per level.
    store_dir : Path
        Folder of the run store and the scenario file (reused to resume).
    runs, max_failures : int
        Maneuvers per level and failures a level may have (20 and 1 in the paper).
    mu_max_pct : int
        Highest level searched [%].
    master_seed : int
        Seeds of every level derive from it.
    workers, scheduler, client
        Where the runs execute (see :func:`orchestrator.cosim.campaign.run_campaign`).
    progress : bool, optional
        Progress line on stderr (default: when stderr is a terminal).
    force_new : bool
        Discard the folder's store first (else a store of another job is refused).

    Raises
    ------
    CampaignError
        The folder holds the store of another job (before anything runs or is written).
    """
    store_dir = Path(store_dir)
    if store_dir.exists() and not store_dir.is_dir():
        raise CampaignError(f"{store_dir}: is a file, not a store folder")
    job = robustness_job(scenario, runs, max_failures, master_seed)
    stored = claim_store(store_dir, job, force_new)  # first: refuse another job's folder
    if stored:
        print(f"resuming: {stored} runs done in {store_dir / 'runs.sqlite'}", file=sys.stderr)
    # the folder holds the dive's scenario and every file its runs read, once
    scenario_file = bundle_scenario(scenario, None, store_dir).scenario_file
    store = store_dir / "runs.sqlite"
    results: dict[int, LevelResult] = {}
    started: list[object] = []  # the cluster of every level, started when a run is due

    def get_client() -> object:
        if client is not None:
            return client
        if not started:
            started.append(start_client(workers, scheduler))
        return started[0]

    try:
        return _search(
            scenario_file,
            store,
            results,
            runs,
            max_failures,
            mu_max_pct,
            master_seed,
            get_client,
            progress,
            job,
        )
    finally:
        for own in started:
            close_client(own)


def _search(
    scenario_file: Path,
    store: Path,
    results: dict[int, LevelResult],
    runs: int,
    max_failures: int,
    mu_max_pct: int,
    master_seed: int,
    get_client: Callable[[], object],
    progress: bool | None,
    job: dict[str, object],
) -> AdmissibleTurbulence:

    def level(mu_pct: int) -> LevelResult:
        if mu_pct in results:
            return results[mu_pct]
        count = 1 if mu_pct == 0 else runs  # without turbulence every run is the same
        seeds = draw_seeds(master_seed, count, stream=f"mu{mu_pct}")
        specs = [
            RunSpec(
                f"mu{mu_pct:03d}-{i:03d}",
                seed,
                {"units.wind.parameters.intensity_factor": mu_pct / 100.0},
                {"mu_pct": mu_pct},
            )
            for i, seed in enumerate(seeds)
        ]
        allowed = 0 if mu_pct == 0 else max_failures
        stored = _stored(store, mu_pct)
        failed_before = int(stored["status"].map(_failed).sum()) if len(stored) else 0

        def decided(finished: list[dict]) -> bool:
            failed_now = sum(_failed(r["status"]) for r in finished)
            return failed_before + failed_now > allowed

        complete = len(stored) > 0 and {s.run_id for s in specs} <= set(stored["run_id"])
        if failed_before > allowed or complete:  # decided, or run in full, by an earlier search
            records = stored
        else:
            records = run_campaign(
                scenario_file,
                specs,
                store,
                metrics=METRICS,
                progress=progress,
                client=get_client(),
                stop_when=decided,
                job=job,
                say_resuming=False,  # said once for the search
            )
        mine = records[records["mu_pct"] == mu_pct] if len(records) else records
        failures = int(mine["status"].map(_failed).sum()) if len(mine) else 0
        completed = mine[~mine["status"].map(_failed)] if len(mine) else mine
        wt = float(completed["turbulence_max_mps"].max()) if len(completed) else math.nan
        flagged = int((completed["status"] != COMPLETED_STATUSES[0]).sum()) if len(mine) else 0
        result = LevelResult(mu_pct, int(len(mine)), failures, failures <= allowed, wt, flagged)
        results[mu_pct] = result
        return result

    if not level(0).passed:
        return AdmissibleTurbulence(None, math.nan, False, list(results.values()))
    if level(mu_max_pct).passed:
        top = results[mu_max_pct]
        return AdmissibleTurbulence(
            mu_max_pct, top.turbulence_max_mps, True, list(results.values())
        )
    lo, hi = 0, mu_max_pct  # lo passes, hi fails
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if level(mid).passed:
            lo = mid
        else:
            hi = mid
    best = results[lo]
    return AdmissibleTurbulence(lo, best.turbulence_max_mps, False, list(results.values()))

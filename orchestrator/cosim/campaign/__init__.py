"""Monte-Carlo campaigns: many seeded runs of one scenario, on Dask, durable and resumable.

A campaign is a list of :class:`RunSpec` (a run id, a seed and scenario overrides such as
``{"units.wind.parameters.intensity_factor": 0.08}``); :func:`run_campaign` runs those not
yet in its SQLite store on a Dask cluster and returns their records. The parts:

- :mod:`~orchestrator.cosim.campaign.runs`: the specs, the seeds from one master seed,
  the overrides;
- :mod:`~orchestrator.cosim.campaign.store`: the store, one transaction per finished run,
  and the job it holds (a store of another job is refused before any run);
- :mod:`~orchestrator.cosim.campaign.member`: one run on a worker (FMUs instantiated once,
  reset between runs), its metrics, its record;
- :mod:`~orchestrator.cosim.campaign.cluster`: the Dask client and local cluster (workers
  that do not see Ctrl-C);
- :mod:`~orchestrator.cosim.campaign.driver`: :func:`run_campaign`, which dispatches the
  runs and stores each as it ends.

Every name is importable from here (each submodule imported on first use). Without
``metrics`` a record holds its own columns only (:func:`no_metrics`); the kite plant's
metrics, the default of ``kitecosim campaign``, are
:func:`orchestrator.kite.metrics.plant_metrics`.
"""

import importlib

#: each name -> the submodule that defines it, imported when the name is first used: a
#: command that needs only the overrides (``dive --set``) does not import Dask and pandas
_HOMES = {
    "close_client": "cluster",
    "start_client": "cluster",
    "CampaignProgress": "driver",
    "run_campaign": "driver",
    "NO_METRICS": "member",
    "check_scenario": "member",
    "execute_run": "member",
    "no_metrics": "member",
    "resolve_metrics": "member",
    "run_on_worker": "member",
    "RunSpec": "runs",
    "apply_overrides": "runs",
    "draw_seeds": "runs",
    "BASE_COLUMNS": "store",
    "RunStore": "store",
    "campaign_job": "store",
    "job_differences": "store",
    "remove_store": "store",
}


def __getattr__(name: str) -> object:
    if name == "CampaignError":
        from orchestrator.errors import CampaignError

        return CampaignError
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


__all__ = [
    "BASE_COLUMNS",
    "NO_METRICS",
    "CampaignError",
    "CampaignProgress",
    "RunSpec",
    "RunStore",
    "apply_overrides",
    "campaign_job",
    "check_scenario",
    "close_client",
    "no_metrics",
    "draw_seeds",
    "execute_run",
    "job_differences",
    "remove_store",
    "resolve_metrics",
    "run_campaign",
    "run_on_worker",
    "start_client",
]

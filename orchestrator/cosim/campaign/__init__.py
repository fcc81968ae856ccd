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

Every name is importable from here. Without ``metrics`` a record holds its own columns
only (:func:`no_metrics`); the kite plant's metrics, the default of ``kitecosim campaign``,
are :func:`orchestrator.kite.metrics.plant_metrics`.
"""

from orchestrator.cosim.campaign.cluster import close_client, start_client
from orchestrator.cosim.campaign.driver import CampaignProgress, run_campaign
from orchestrator.cosim.campaign.member import (
    NO_METRICS,
    check_scenario,
    execute_run,
    no_metrics,
    resolve_metrics,
    run_on_worker,
)
from orchestrator.cosim.campaign.runs import RunSpec, apply_overrides, draw_seeds
from orchestrator.cosim.campaign.store import (
    BASE_COLUMNS,
    RunStore,
    campaign_job,
    job_differences,
    remove_store,
)
from orchestrator.errors import CampaignError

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

"""Per-run metrics of the kite plant's runs, for campaigns (``--metrics``).

:func:`plant_metrics` is the default of ``kitecosim campaign``; the dive's own metrics are
:func:`orchestrator.dive.scenarios.dive_metrics`.
"""

from __future__ import annotations

#: the name a campaign's ``--metrics`` gives :func:`plant_metrics` by
PLANT_METRICS = "orchestrator.kite.metrics:plant_metrics"


def plant_metrics(result: object) -> dict[str, float]:
    """Metrics of any plant run: tension minimum, turbulence maximum, final tether length.

    Parameters
    ----------
    result : RunResult
        A finished run; the signals it did not record are left out.

    Returns
    -------
    dict
        ``tension_min_N`` [N], ``turbulence_max_mps`` [m/s], ``tether_length_end_m`` [m].
    """
    # imported here: the CLI imports this module for PLANT_METRICS at every start, and
    # cosim.results imports pandas (0.4 s)
    from orchestrator.cosim.results import skipna_max, skipna_min

    data = result.columns  # type: ignore[attr-defined]
    metrics: dict[str, float] = {}
    if "kite.tension" in data:
        metrics["tension_min_N"] = skipna_min(data["kite.tension"])
    if "wind.turbulence_norm" in data:
        metrics["turbulence_max_mps"] = skipna_max(data["wind.turbulence_norm"])
    if "winch.tether_length" in data:
        metrics["tether_length_end_m"] = float(data["winch.tether_length"][-1])
    return metrics

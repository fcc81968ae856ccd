"""One member of a campaign, run where Dask puts it: a worker process, or this one.

Each worker process instantiates the FMUs once (per thread) and resets them between runs.
A run whose unit fails, or whose metrics function raises, becomes a record with status
``error`` and its reason. Bad input found on a worker (a
:class:`~orchestrator.errors.ScenarioError`) comes back from :func:`run_on_worker` as a
value, so Dask neither retries nor logs it; the driver stops the campaign on it.
"""

from __future__ import annotations

import atexit
import threading
import time as wallclock
import tomllib
from collections.abc import Callable
from pathlib import Path

from orchestrator.compat import import_named_module, moved_name
from orchestrator.cosim.campaign.runs import apply_overrides
from orchestrator.cosim.scenario import ERROR
from orchestrator.errors import CampaignError, KitecosimError

_UNIT_CACHE: dict[tuple[int, str, str], object] = {}


def _close_cache() -> None:
    for unit in _UNIT_CACHE.values():
        unit.close()  # type: ignore[attr-defined]
    _UNIT_CACHE.clear()


atexit.register(_close_cache)


def _cached_units(scenario: object) -> dict[str, object]:
    """FMU units of this worker thread, instantiated once, reset for each run (per
    thread: a worker with several threads runs several maneuvers at once)."""
    from orchestrator.cosim.fmu import open_fmu
    from orchestrator.cosim.ssp import read_ssd

    system = read_ssd(scenario.system)  # type: ignore[attr-defined]
    units = {}
    for name, path in system.components.items():
        override = scenario.units.get(name)  # type: ignore[attr-defined]
        fmu = str(override.fmu if override and override.fmu else path)
        key = (threading.get_ident(), name, fmu)
        unit = _UNIT_CACHE.get(key)
        if unit is None:
            unit = open_fmu(name, Path(fmu), strict=scenario.run.strict)  # type: ignore[attr-defined]
            _UNIT_CACHE[key] = unit
        else:
            unit.reset()  # type: ignore[attr-defined]
        units[name] = unit
    return units


#: the metrics of a campaign that names none: the record's own columns only
NO_METRICS = "orchestrator.cosim.campaign:no_metrics"


def no_metrics(result: object) -> dict[str, float]:
    """No metrics beyond the record's status, end time and reason (the generic default;
    the kite plant's are :func:`orchestrator.kite.metrics.plant_metrics`)."""
    return {}


def resolve_metrics(spec: str, option: str = "--metrics") -> Callable[[object], dict[str, float]]:
    """The metrics function named by ``module:function``.

    Raises
    ------
    CampaignError
        Naming ``option`` and ``spec`` when the text is not ``module:function``, the
        module cannot be imported or has no such function.
    """
    module, sep, name = moved_name(spec).partition(":")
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
        record.update(status=ERROR, reason=f"metrics {metrics}: {type(exc).__name__}: {detail}")
    else:
        record.update(values)
    return record


def run_on_worker(
    scenario_file: str, overrides: dict[str, object], seed: int, metrics: str
) -> dict[str, object] | KitecosimError:
    """:func:`execute_run` as Dask calls it: bad input comes back as a value (the
    driver stops the campaign on it), so Dask neither logs it nor retries it."""
    try:
        return execute_run(scenario_file, overrides, seed, metrics)
    except KitecosimError as exc:
        return exc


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

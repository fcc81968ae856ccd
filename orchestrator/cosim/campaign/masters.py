"""The masters a campaign worker keeps between runs: built once, restarted for each run.

A run of a campaign differs from the scenario of its job by its overrides. Those that set
an FMU's parameter (``units.<name>.parameters.<key>``) and the run seed are *run values*:
a master built once for the job takes them through :meth:`Master.restart
<orchestrator.cosim.master.Master.restart>` (the FMUs reset, the parameters set again),
without parsing the scenario or building the master again. Every other override (a run
setting, a Python unit's parameter or option) is part of the key of the master, built for
it the first time it is seen. A master whose run failed (status ``error``) is closed, not
reused. Each worker thread keeps its own masters (a thread runs one member at a time, and
never closes another thread's), at most :data:`KEPT_MASTERS` of them, the least recently
used closed first.
"""

from __future__ import annotations

import atexit
import copy
import dataclasses
import json
import threading
from collections import OrderedDict
from pathlib import Path

from orchestrator.cosim.campaign.runs import apply_overrides
from orchestrator.cosim.scenario import Scenario, UnitOverride

#: masters kept per worker thread (a campaign uses one; a search of several jobs a few)
KEPT_MASTERS = 4

#: thread id -> the masters that thread keeps, by (job key, overrides that are not run values)
_MASTERS: dict[int, OrderedDict[tuple[str, str], object]] = {}


def kept_masters() -> list[object]:
    """Every master kept by any thread of this process."""
    return [m for kept in list(_MASTERS.values()) for m in list(kept.values())]


def close_masters() -> None:
    """Close every kept master (at exit; tests)."""
    for kept in list(_MASTERS.values()):
        while kept:
            _, master = kept.popitem()
            master.close()  # type: ignore[attr-defined]


atexit.register(close_masters)


def run_value_key(dotted: str) -> tuple[str, str] | None:
    """(unit, parameter) of an override ``units.<unit>.parameters.<key>``, else None."""
    parts = dotted.split(".")
    if len(parts) >= 4 and parts[0] == "units" and parts[-2] == "parameters":
        return ".".join(parts[1:-2]), parts[-1]
    return None


def _is_run_value(dotted: str, value: object) -> bool:
    """A number set as an FMU parameter: taken by a restart (a text may be a path the
    parser resolves, an array is checked by it: those build their own master)."""
    return run_value_key(dotted) is not None and isinstance(value, int | float)


def master_for_run(
    job_key: str, document: dict, path: Path, overrides: dict[str, object], seed: int
) -> object:
    """A master ready to run the job's scenario with ``overrides`` and ``seed``: a kept
    one restarted with the run's values, or a new one (then kept).

    Parameters
    ----------
    job_key : str
        Names the job (its digest): masters of different jobs never mix.
    document : dict
        The job's scenario document (not modified).
    path : Path
        Its scenario file (relative paths resolve against its folder).
    overrides : dict
        The run's dotted overrides.
    seed : int
        The run's master seed.
    """
    from orchestrator.cosim.master import Master
    from orchestrator.cosim.scenario import parse_scenario

    fixed = {k: v for k, v in overrides.items() if not _is_run_value(k, v)}
    kept = _MASTERS.setdefault(threading.get_ident(), OrderedDict())
    key = (job_key, json.dumps(fixed, sort_keys=True, default=str))
    master = kept.get(key)
    if master is not None:
        values = {k: v for k, v in overrides.items() if k not in fixed}
        if _takes_values(master, values):
            kept.move_to_end(key)
            try:
                master.restart(_with_run_values(master.base, values, seed))  # type: ignore[attr-defined]
                return master
            except Exception:  # noqa: BLE001 - an error is told by a new master below
                drop_master(master)
    data = apply_overrides(document, {**overrides, "run.seed": seed}, str(path))
    master = Master(parse_scenario(data, path))
    if master.can_restart:
        # the scenario without the run values: the base of every restart
        master.base = parse_scenario(apply_overrides(document, fixed, str(path)), path)  # type: ignore[attr-defined]
        kept[key] = master
        while len(kept) > KEPT_MASTERS:
            _, old = kept.popitem(last=False)
            old.close()  # type: ignore[attr-defined]
    return master


def drop_master(master: object) -> None:
    """Close ``master`` and forget it (its run failed: its units may be unusable)."""
    kept = _MASTERS.get(threading.get_ident(), OrderedDict())
    for key, other in list(kept.items()):
        if other is master:
            del kept[key]
    master.close()  # type: ignore[attr-defined]


def release_master(master: object) -> None:
    """After a run: a master that is not kept is closed."""
    if not any(m is master for m in _MASTERS.get(threading.get_ident(), {}).values()):
        master.close()  # type: ignore[attr-defined]


def _takes_values(master: object, values: dict[str, object]) -> bool:
    """Whether every run value sets a parameter of an FMU of ``master`` (a unit that
    resets) that is not structural (an FMI 3 structural parameter changes the arrays)."""
    units = master.units  # type: ignore[attr-defined]
    for dotted in values:
        unit_name, parameter = run_value_key(dotted)  # type: ignore[misc]
        unit = units.get(unit_name)
        if unit is None or not hasattr(unit, "reset"):
            return False
        variable = unit.interface.variables.get(parameter)
        if variable is not None and variable.causality == "structuralParameter":
            return False
    return True


def _with_run_values(base: Scenario, values: dict[str, object], seed: int) -> Scenario:
    """``base`` with the run's parameter values and seed, as parsing the document with them
    would give it: a value set replaces the one the system binds."""
    units = dict(base.units)
    for dotted, value in values.items():
        unit_name, parameter = run_value_key(dotted)  # type: ignore[misc]
        old = units.get(unit_name, UnitOverride())
        origins = {k: v for k, v in old.origins.items() if k != parameter}
        overridden = dict(old.overridden)
        bound_units = dict(old.bound_units)
        parameters = {**old.parameters, parameter: copy.deepcopy(value)}
        # a value in degrees replaces the bound value of its angle in rad
        for bound in {parameter, parameter.removesuffix("_deg")} & set(old.origins):
            overridden[parameter] = old.origins[bound]
            origins.pop(bound, None)
            bound_units.pop(bound, None)
            if bound != parameter:
                parameters.pop(bound, None)
        units[unit_name] = dataclasses.replace(
            old,
            parameters=parameters,
            origins=origins,
            overridden=overridden,
            bound_units=bound_units,
        )
    return dataclasses.replace(base, run=dataclasses.replace(base.run, seed=seed), units=units)

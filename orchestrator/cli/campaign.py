"""The verb ``campaign``: many seeded runs of any scenario on Dask, in a durable store.

Also the options every verb that runs a stored campaign shares (``--workers``,
``--scheduler``, ``--out``, ``--force-new``): :func:`add_store_options`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orchestrator.errors import UsageError
from orchestrator.kite.metrics import PLANT_METRICS

#: ``--force-new`` of a verb with one store in ``--out``
FORCE_NEW_HELP = "discard the store in --out (else a store of another job is refused)"


def add_store_options(
    p: argparse.ArgumentParser,
    out: dict[str, object],
    force_new_help: str = FORCE_NEW_HELP,
    workers_help: str = "local Dask workers (default 2)",
) -> None:
    """Add ``--workers``, ``--scheduler``, ``--out`` and ``--force-new`` to a verb that runs
    a stored campaign.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The verb's parser.
    out : dict
        Keyword arguments of ``--out`` (its default or ``required``, and its help).
    force_new_help, workers_help : str
        The help of ``--force-new`` and ``--workers``.
    """
    p.add_argument("--workers", type=int, default=2, help=workers_help)
    p.add_argument("--scheduler", help="address of an existing Dask scheduler")
    p.add_argument("--out", **out)  # type: ignore[arg-type]
    p.add_argument("--force-new", action="store_true", help=force_new_help)


def check_runs(runs: int) -> None:
    """``--runs`` must be at least 1."""
    if runs < 1:
        raise UsageError("--runs", f"--runs {runs} must be >= 1", runs)


def parse_assignment(text: str) -> tuple[str, object]:
    """``--set KEY=VALUE`` -> (dotted key, value): the value is read as TOML, a bare word
    as a string."""
    import tomllib

    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise UsageError("--set", f"--set {text!r}: expected KEY=VALUE (a TOML value)", text)
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()  # a bare word is a string
    return key.strip(), parsed


def parse_overrides(texts: list[str] | None) -> dict[str, object]:
    """Every ``--set`` of a verb, as dotted scenario keys (the last of a key wins)."""
    return dict(parse_assignment(text) for text in texts or [])


def add_set_option(p: argparse.ArgumentParser, help_text: str) -> None:
    """Add the repeatable ``--set KEY=VALUE`` (read by :func:`parse_overrides`) to a verb."""
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help=help_text)


def complete_if_dive(data: dict, path: Path | None) -> dict:
    """A dive scenario with what it derives from the kite's parameters (the controller's
    model, the start state: :func:`orchestrator.dive.scenarios.complete_dive_scenario`);
    any other scenario as it is."""
    from orchestrator.dive.scenarios import complete_dive_scenario, is_dive_scenario

    return complete_dive_scenario(data, path).document if is_dive_scenario(data) else data


def _cmd_campaign(args: argparse.Namespace) -> int:
    from orchestrator.cli.run import ensure_used_fmus
    from orchestrator.cosim.bundle import bundle_scenario, describe_bundle
    from orchestrator.cosim.campaign import (
        RunSpec,
        RunStore,
        apply_overrides,
        campaign_job,
        check_scenario,
        draw_seeds,
        resolve_metrics,
        run_campaign,
    )
    from orchestrator.cosim.results import write_table
    from orchestrator.cosim.scenario import parse_scenario, read_scenario_document
    from orchestrator.dive.scenarios import is_dive_scenario

    check_runs(args.runs)
    base, scenario_file = read_scenario_document(args.scenario)
    checked = parse_scenario(base, scenario_file)  # checked once, here, with file-and-key messages
    overrides = parse_overrides(args.set)
    resolve_metrics(args.metrics)  # a bad --metrics: one line before any cluster starts
    ensure_used_fmus(checked, base if is_dive_scenario(base) else None)
    ran = apply_overrides(base, overrides, str(scenario_file))  # what every run starts from
    ran = complete_if_dive(ran, scenario_file)  # a dive's kite reaches its controller, start
    check_scenario(ran, scenario_file)  # a --set typo: one line here, not on workers
    out = Path(args.out)
    job = campaign_job(
        describe_bundle(base, scenario_file).document,
        overrides,
        args.seed,
        args.metrics,
        files=describe_bundle(ran, scenario_file).files,
    )
    store = out / "runs.sqlite"
    RunStore(store, job=job, force_new=args.force_new).close()  # another job: refused here
    # the store holds its scenario (overrides applied) and every file the runs read, once
    bundle = bundle_scenario(ran, scenario_file, out)
    seeds = draw_seeds(args.seed, args.runs)
    specs = [RunSpec(f"run{i:05d}", seed) for i, seed in enumerate(seeds)]
    records = run_campaign(
        bundle.scenario_file,
        specs,
        store,
        workers=args.workers,
        scheduler=args.scheduler,
        metrics=args.metrics,
        job=job,
    )
    write_table(records, out / "records.csv")
    counts = records["status"].value_counts().to_dict()
    print(
        f"{len(records)} runs in {out / 'runs.sqlite'}: "
        + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    )
    print(f"  wrote {out / 'records.csv'}")
    errors = records[records["status"] == "error"]
    if len(errors):  # a unit or the metrics failed (slack, ground... are outcomes, not errors)
        first = errors.iloc[0]
        print(
            f"kitecosim campaign: {len(errors)} of {len(records)} runs ended in error; "
            f"first, {first['run_id']}: {' '.join(str(first['reason']).split())}",
            file=sys.stderr,
        )
        return 1
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the verb ``campaign`` to ``sub``."""
    p = sub.add_parser(
        "campaign", help="many seeded runs of a scenario on Dask (durable, resumable)"
    )
    p.add_argument("scenario", help="scenario TOML")
    p.add_argument("--runs", type=int, required=True, help="number of runs")
    p.add_argument("--seed", type=int, default=0, help="master seed of the run seeds (default 0)")
    add_set_option(
        p,
        "override a scenario key for every run, e.g. "
        "units.wind.parameters.intensity_factor=0.1 (repeatable)",
    )
    p.add_argument(
        "--metrics",
        default=PLANT_METRICS,
        help="module:function giving per-run metrics from a RunResult "
        "(orchestrator.dive.scenarios:dive_metrics for dives)",
    )
    add_store_options(p, {"required": True, "help": "store folder (reused to resume)"})
    p.set_defaults(func=_cmd_campaign)

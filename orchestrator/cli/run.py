"""The verbs ``build`` (compile the plant and block FMUs), ``validate`` (check FMUs and scenarios)
and ``run`` (one scenario: results, summary, plots in a self-contained folder)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orchestrator.errors import ResultWriteError, UsageError

#: the help of ``--strict`` (run, validate, describe)
STRICT_HELP = (
    "refuse an FMU whose modelDescription.xml fails fmpy's validation "
    "(default: one warning naming the problem, and the run goes on)"
)


def _cmd_build(args: argparse.Namespace) -> int:
    from orchestrator.dive import block_fmus as build

    argv = []
    if args.sanitize:
        argv.append("--sanitize")
    if args.clean:
        argv.append("--clean")
    if args.verbose:
        argv.append("--verbose")
    return build.main(argv)


def used_fmus(scenario: object) -> list[Path]:
    """The FMU files a checked scenario runs: its system's components, with the
    scenario's swaps (``[units.<name>] fmu``)."""
    from orchestrator.cosim.ssp import read_ssd

    paths = []
    for name, path in read_ssd(scenario.system).components.items():  # type: ignore[attr-defined]
        override = scenario.units.get(name)  # type: ignore[attr-defined]
        paths.append(override.fmu if override is not None and override.fmu else path)
    return paths


def ensure_used_fmus(scenario: object, dive: object | None) -> None:
    """Build kitecosim's own FMUs if the scenario runs one of them (or is a dive); a
    scenario of other FMUs runs without a build (and without CMake)."""
    from orchestrator.dive.block_fmus import ensure_fmus
    from orchestrator.kite.fmus import FMU_DIR

    ours = FMU_DIR.resolve()
    if dive is not None or any(p.resolve().parent == ours for p in used_fmus(scenario)):
        ensure_fmus()


def _checked_scenario(scenario_path: str, strict: bool) -> tuple[object, object, dict, Path]:
    """(scenario, dive setup or None, document, path) of a scenario file, ``strict``
    validation of its FMUs' modelDescriptions if asked; our FMUs built if it uses them."""
    from orchestrator.cosim.scenario import parse_scenario, read_scenario_document

    data, path = read_scenario_document(scenario_path)
    if strict:
        data.setdefault("run", {})["strict"] = True
    checked = parse_scenario(data, path)  # the file's own keys first
    ensure_used_fmus(checked, data if _is_dive(data) else None)
    dive = _dive_setup(data, path)  # a dive's start must exist for its kite
    scenario = parse_scenario(data if dive is None else dive.document, path)  # type: ignore[attr-defined]
    return scenario, dive, data, path


def _cmd_validate(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    from orchestrator.dive.block_fmus import ensure_fmus

    scenarios = [(s, *_checked_scenario(s, args.strict)) for s in args.scenario or []]
    if args.fmus:
        paths = [Path(p) for p in args.fmus]
    elif scenarios:  # the FMUs the scenarios run, each once
        paths = list(dict.fromkeys(p for _, sc, *_ in scenarios for p in used_fmus(sc)))
    else:
        paths = list(ensure_fmus().values())
    failures = 0
    for path in paths:
        if not path.exists():
            raise UsageError("fmus", f"{path}: no such file", str(path))
        if path.suffix != ".fmu":
            raise UsageError("fmus", f"{path}: not an .fmu file", str(path))
        problems = validate_fmu(str(path))
        status = "ok" if not problems else f"{len(problems)} problem(s)"
        print(f"{path}: {status}")
        for problem in problems:
            print(f"  {problem}")
        failures += bool(problems)
    for scenario_path, scenario, *_ in scenarios:
        from orchestrator.cosim.master import Master

        with Master(scenario) as master:  # type: ignore[arg-type]
            groups = ", ".join(
                "(" + " <-> ".join(g.units) + ")" if g.loop else g.units[0] for g in master.groups
            )
            print(
                f"{scenario_path}: ok ({len(master.units)} units, "
                f"{len(master.connections)} connections; evaluation order {groups})"
            )
        from orchestrator.cli.describe import provenance_lines

        for line in provenance_lines(Path(scenario_path), args.strict):
            print(f"  {line}")
    return 1 if failures else 0


def _cmd_run(args: argparse.Namespace) -> int:
    from orchestrator.cosim.bundle import bundle_scenario
    from orchestrator.cosim.master import Master
    from orchestrator.cosim.results import CSV_FILE, SUMMARY_FILE, parquet_engine_problem
    from orchestrator.cosim.scenario import parse_scenario, read_scenario_document

    if args.parquet and (problem := parquet_engine_problem()):
        raise UsageError("--parquet", f"--parquet: {problem}")
    data, path = read_scenario_document(args.scenario)
    checked = parse_scenario(data, path)  # every key checked before anything is written
    run = data.setdefault("run", {})
    if args.stop_time is not None:
        if args.stop_time <= checked.run.start_time:
            raise UsageError(
                "--stop-time",
                f"--stop-time {args.stop_time} must be after the start time "
                f"{checked.run.start_time}",
                args.stop_time,
            )
        run["stop_time"] = float(args.stop_time)
    if args.seed is not None:
        run["seed"] = args.seed
    if args.strict:
        run["strict"] = True
    ensure_used_fmus(checked, data if _is_dive(data) else None)
    dive = _dive_setup(data, path)  # a dive: its kite reaches the controller and the start
    scenario = parse_scenario(data if dive is None else dive.document, path)
    with Master(scenario) as master:  # set-up errors name the user's file and key
        result = master.run(progress=None if not args.quiet else False)
    out = Path(args.out)
    metrics = None
    if dive is not None:
        from orchestrator.cli.dive_setup import finish_dive_result, setup_definition

        definition = setup_definition(dive, str(path))
        metrics = finish_dive_result(result, definition, None)
    # the run folder holds what ran: its scenario, system, FMUs and data files
    result.metadata["files"] = bundle_scenario(data, path, out).files
    write_error = None
    try:
        written = result.write(out, parquet=args.parquet)
    except ResultWriteError as exc:  # the table went to CSV instead: report, exit 1
        written, write_error = [out / CSV_FILE, out / SUMMARY_FILE], exc
    if args.plot:
        from orchestrator.cli.plots.run import plot_run

        written += plot_run(result, out, name=scenario.name)
        if dive is not None:
            from orchestrator.cli.dive_setup import describe_dive
            from orchestrator.cli.plots.dive import plot_dive

            written += plot_dive(result, out, definition, describe_dive(definition))
    # an error's text goes to stderr, once, below
    reason = "" if result.status == "error" else f" ({result.reason})"
    print(f"{scenario.name}: {result.status} at t = {result.end_time:.3f} s{reason}")
    meta = result.metadata
    print(
        f"  {meta['steps_done']} steps of {meta['step']} s in {meta['wall_time_s']:.2f} s wall"
        f" ({meta['steps_done'] * meta['step'] / max(meta['wall_time_s'], 1e-9):.0f}x real time)"
    )
    if metrics is not None:
        from orchestrator.cli.dive_setup import print_dive_metrics

        print_dive_metrics(metrics, None, dive.notes)  # type: ignore[union-attr]
    for name in args.show or []:
        if name in result.end_values:
            print(f"  {name} = {result.end_values[name]:.6g}")
    for path in written:
        print(f"  wrote {path}")
    if result.status == "error":
        print(f"kitecosim run: {result.error}", file=sys.stderr)
        return 1
    if write_error is not None:
        print(f"kitecosim run: {write_error}", file=sys.stderr)
        return 1
    return 0


def _is_dive(data: dict) -> bool:
    from orchestrator.dive.scenarios import is_dive_scenario

    return is_dive_scenario(data)


def _dive_setup(data: dict, path: Path) -> object | None:
    """The completed dive (:class:`~orchestrator.dive.scenarios.DiveSetup`) of a dive
    scenario, None for any other: ``run`` prints and plots a dive as ``dive`` does."""
    from orchestrator.dive.scenarios import complete_dive_scenario, is_dive_scenario

    return complete_dive_scenario(data, path) if is_dive_scenario(data) else None


def register(sub: argparse._SubParsersAction) -> None:
    """Add the verbs ``build``, ``validate`` and ``run`` to ``sub``."""
    p = sub.add_parser("build", help="compile the plant and block FMUs into fmus/")
    p.add_argument("--sanitize", action="store_true", help="ASan + UBSan build")
    p.add_argument("--clean", action="store_true", help="remove the build folder first")
    p.add_argument("--verbose", action="store_true", help="show compiler output")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("validate", help="validate FMUs (fmpy) and check scenarios without running")
    p.add_argument(
        "fmus",
        nargs="*",
        help="FMU files (default: the FMUs of the --scenario files; without any, kitecosim's own)",
    )
    p.add_argument(
        "--scenario", action="append", metavar="TOML", help="also check this scenario (repeatable)"
    )
    p.add_argument("--strict", action="store_true", help=STRICT_HELP)
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser(
        "run",
        help="run a scenario: CSV, JSON summary and plots in --out (a dive scenario: the "
        "dive's metrics too, and dive.png with --plot)",
    )
    p.add_argument("scenario", help="scenario TOML file (see scenarios/)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--parquet", action="store_true", help="write results.parquet, not CSV")
    p.add_argument("--plot", action="store_true", help="write PNG plots")
    p.add_argument("--stop-time", type=float, help="override run.stop_time [s]")
    p.add_argument("--seed", type=int, help="override run.seed (master seed)")
    p.add_argument("--show", nargs="*", metavar="SIGNAL", help="print these end values")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument("--strict", action="store_true", help=STRICT_HELP)
    p.set_defaults(func=_cmd_run)

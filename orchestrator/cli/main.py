"""The ``kitecosim`` command line.

Verbs: ``build`` (compile the plant FMUs), ``validate`` (check every FMU with
fmpy's validator), ``demo`` (the main job: run each unit and print a summary,
with plots). Errors print one line and exit with status 2 for bad input, 1 for
failures.
"""

from __future__ import annotations

import _thread
import argparse
import sys
from pathlib import Path

from orchestrator.cli import analysis as cli_analysis
from orchestrator.cli import dive as cli_dive
from orchestrator.errors import KitecosimError


class UsageError(KitecosimError, ValueError):
    """A command-line option or argument is invalid."""


def _cmd_build(args: argparse.Namespace) -> int:
    from orchestrator.kite import fmus as build

    argv = []
    if args.sanitize:
        argv.append("--sanitize")
    if args.clean:
        argv.append("--clean")
    if args.verbose:
        argv.append("--verbose")
    return build.main(argv)


def _cmd_validate(args: argparse.Namespace) -> int:
    from fmpy.validation import validate_fmu

    from orchestrator.kite.fmus import ensure_fmus

    paths = [Path(p) for p in args.fmus] if args.fmus else list(ensure_fmus().values())
    failures = 0
    for path in paths:
        if not path.exists():
            raise UsageError(f"{path}: no such file")
        if path.suffix != ".fmu":
            raise UsageError(f"{path}: not an .fmu file")
        problems = validate_fmu(str(path))
        status = "ok" if not problems else f"{len(problems)} problem(s)"
        print(f"{path}: {status}")
        for problem in problems:
            print(f"  {problem}")
        failures += bool(problems)
    for scenario_path in args.scenario or []:
        from orchestrator.cosim.master import Master
        from orchestrator.cosim.scenario import load_scenario

        scenario = load_scenario(scenario_path)
        with Master(scenario) as master:
            groups = ", ".join(
                "(" + " <-> ".join(g.units) + ")" if g.loop else g.units[0] for g in master.groups
            )
            print(
                f"{scenario_path}: ok ({len(master.units)} units, "
                f"{len(master.connections)} connections; evaluation order {groups})"
            )
    return 1 if failures else 0


def _cmd_run(args: argparse.Namespace) -> int:
    from orchestrator.cosim.bundle import bundle_scenario
    from orchestrator.cosim.master import Master
    from orchestrator.cosim.results import (
        CSV_FILE,
        SUMMARY_FILE,
        ResultWriteError,
        parquet_engine_problem,
    )
    from orchestrator.cosim.scenario import parse_scenario, read_scenario_document
    from orchestrator.kite.fmus import ensure_fmus

    if args.parquet and (problem := parquet_engine_problem()):
        raise UsageError(f"--parquet: {problem}")
    data, path = read_scenario_document(args.scenario)
    checked = parse_scenario(data, path)  # every key checked before anything is written
    run = data.setdefault("run", {})
    if args.stop_time is not None:
        if args.stop_time <= checked.run.start_time:
            raise UsageError(
                f"--stop-time {args.stop_time} must be after the start time "
                f"{checked.run.start_time}"
            )
        run["stop_time"] = float(args.stop_time)
    if args.seed is not None:
        run["seed"] = args.seed
    ensure_fmus()
    scenario = parse_scenario(data, path)
    with Master(scenario) as master:  # set-up errors name the user's file and key
        result = master.run(progress=None if not args.quiet else False)
    out = Path(args.out)
    # the run folder holds what ran: its scenario, system, FMUs and data files
    result.metadata["files"] = bundle_scenario(data, path, out).files
    write_error = None
    try:
        written = result.write(out, parquet=args.parquet)
    except ResultWriteError as exc:  # the table went to CSV instead: report, exit 1
        written, write_error = [out / CSV_FILE, out / SUMMARY_FILE], exc
    if args.plot:
        from orchestrator.cli.plots import plot_run

        written += plot_run(result, out, name=scenario.name)
    # an error's text goes to stderr, once, below
    reason = "" if result.status == "error" else f" ({result.reason})"
    print(f"{scenario.name}: {result.status} at t = {result.end_time:.3f} s{reason}")
    meta = result.metadata
    print(
        f"  {meta['steps_done']} steps of {meta['step']} s in {meta['wall_time_s']:.2f} s wall"
        f" ({meta['steps_done'] * meta['step'] / max(meta['wall_time_s'], 1e-9):.0f}x real time)"
    )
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


def _cmd_demo(args: argparse.Namespace) -> int:
    from orchestrator.cli.demo import run_unit_demo

    run_unit_demo(Path(args.out), plot=not args.no_plot)
    return 0


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``kitecosim`` (also used for the README's verb list)."""
    parser = argparse.ArgumentParser(
        prog="kitecosim",
        description="Co-simulation of the passive phase of a pumping kite wind generator.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="compile the plant FMUs into fmus/")
    p.add_argument("--sanitize", action="store_true", help="ASan + UBSan build")
    p.add_argument("--clean", action="store_true", help="remove the build folder first")
    p.add_argument("--verbose", action="store_true", help="show compiler output")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("validate", help="validate FMUs (fmpy) and check scenarios without running")
    p.add_argument("fmus", nargs="*", help="FMU files (default: the three plant FMUs)")
    p.add_argument(
        "--scenario", action="append", metavar="TOML", help="also check this scenario (repeatable)"
    )
    p.set_defaults(func=_cmd_validate)

    p = sub.add_parser("run", help="run a scenario: CSV, JSON summary and plots in --out")
    p.add_argument("scenario", help="scenario TOML file (see scenarios/)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--parquet", action="store_true", help="write results.parquet, not CSV")
    p.add_argument("--plot", action="store_true", help="write PNG plots")
    p.add_argument("--stop-time", type=float, help="override run.stop_time [s]")
    p.add_argument("--seed", type=int, help="override run.seed (master seed)")
    p.add_argument("--show", nargs="*", metavar="SIGNAL", help="print these end values")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=_cmd_run)

    # verbs of other modules register themselves here (one line each)
    cli_analysis.register(sub)
    cli_dive.register(sub)
    cli_dive.register_campaign(sub)
    # -- end of registered verbs

    p = sub.add_parser("demo", help="run each plant unit alone; print a summary, write plots")
    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=_cmd_demo)
    return parser


def _single_value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string, of the parser and its verbs, that takes exactly one value."""
    found: set[str] = set()
    for action in parser._actions:  # argparse keeps no public list of them
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= _single_value_options(sub)
        elif action.option_strings and action.nargs is None:
            found.update(s for s in action.option_strings if s.startswith("--"))
    return found


def join_dash_values(argv: list[str], parser: argparse.ArgumentParser) -> list[str]:
    """``--rows -2:6,-3:1`` -> ``--rows=-2:6,-3:1``: argparse takes a value that starts
    with ``-`` (and is not a plain negative number) for an option and fails with
    "expected one argument"; an option that takes one value takes the next word."""
    options = _single_value_options(parser)
    out: list[str] = []
    words = iter(argv)
    for word in words:
        if word in options:
            value = next(words, None)
            if value is None:
                out.append(word)
            elif value.startswith("-") and value != "--" and value not in options:
                out.append(f"{word}={value}")
            else:
                out += [word, value]
        else:
            out.append(word)
    return out


def _check_out_option(args: argparse.Namespace) -> None:
    """``--out`` must be a folder or a path where one can be made (checked before a run)."""
    out = getattr(args, "out", None)
    if out is None:
        return
    path = Path(out)
    for candidate in (path, *path.parents):
        if candidate.exists():
            if not candidate.is_dir():
                what = "is a file" if candidate == path else f"lies under the file {candidate}"
                raise UsageError(f"--out {out}: {what}, not a folder")
            break


class _CtrlC:
    """A Ctrl-C that lands in a finaliser is not lost, nor printed as a traceback.

    Python raises KeyboardInterrupt wherever the main thread is, and one raised inside a
    ``__del__`` (Dask's futures release themselves there) is "ignored": a traceback on
    stderr, and the command goes on to the end with status 0. While a verb runs, such an
    interrupt is noted, not printed, and raised again at the next instruction.
    """

    def __init__(self) -> None:
        self.seen = False
        self._previous = sys.unraisablehook

    def __enter__(self) -> _CtrlC:
        self._previous = sys.unraisablehook
        sys.unraisablehook = self._hook
        return self

    def __exit__(self, *exc: object) -> None:
        sys.unraisablehook = self._previous

    def _hook(self, unraisable: object) -> None:
        if isinstance(getattr(unraisable, "exc_value", None), KeyboardInterrupt):
            self.seen = True
            _thread.interrupt_main()  # the main thread raises it again, outside the finaliser
            return
        self._previous(unraisable)  # type: ignore[arg-type]


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``kitecosim`` console script."""
    parser = make_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(join_dash_values(argv, parser))
    try:
        _check_out_option(args)
        with _CtrlC() as ctrl_c:
            code = int(args.func(args))
        if ctrl_c.seen:  # interrupted where it could not be raised again in time
            raise KeyboardInterrupt
        return code
    except KitecosimError as exc:
        print(f"kitecosim {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"kitecosim {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())

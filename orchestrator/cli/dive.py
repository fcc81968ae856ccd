"""Verbs of the closed-loop dive: ``dive``, ``robustness``, ``figure 6`` and ``figure 7``.

A bad option raises :class:`~orchestrator.errors.UsageError` naming it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from orchestrator.cli.campaign import add_store_options, check_runs
from orchestrator.errors import KitecosimError, UsageError

#: the row of the main job and of every dive verb without options [deg]
DEFAULT_ROW_DEG = (-2.0, 6.0)
OMEGA_KEYS = ("gamma_theta_degps", "mu_theta_per_s", "gamma_r_mps", "mu_r_mps_per_deg")


def reference_for(
    alpha_crit_deg: float | None,
    sigma_ref_deg: float | None,
    reference_json: str | None,
    reel_speed_scale: float = 1.0,
) -> tuple[object, dict[str, float]]:
    """The eq. (10) reference of a row: from an ``optimize --json`` file or solved now.

    Parameters
    ----------
    alpha_crit_deg, sigma_ref_deg : float or None
        The row [deg] as given on the command line; None where not given. A reference
        file names its own row (``alpha_crit_deg``, ``sigma_ref_deg``): an option that
        contradicts it is an error; without a file, a missing option takes
        :data:`DEFAULT_ROW_DEG`.
    reference_json : str or None
        A file of ``kitecosim optimize --json``.
    reel_speed_scale : float
        Reel in this many times faster than optimised.

    Returns
    -------
    tuple
        The :class:`~orchestrator.dive.control.Reference` and the optimiser's JSON dict, with
        ``alpha_crit_deg`` and ``sigma_ref_deg`` of the row (``sigma_ref_deg`` None when a
        file of an older kitecosim does not say and no option gives it).
    """
    from orchestrator.dive.control import Reference

    if reel_speed_scale <= 0:
        raise UsageError(
            "--reel-speed-scale",
            f"--reel-speed-scale {reel_speed_scale} must be positive",
            reel_speed_scale,
        )
    if reference_json:
        path = Path(reference_json)
        try:
            values = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            problem = f"cannot read a JSON object ({exc})"
            raise UsageError("--reference", f"--reference {path}: {problem}", path) from exc
        if not isinstance(values, dict):
            raise UsageError("--reference", f"--reference {path}: not a JSON object", path)
        missing = [k for k in OMEGA_KEYS if k not in values]
        if missing:
            problem = f"missing keys {', '.join(missing)}"
            raise UsageError("--reference", f"--reference {path}: {problem}", path)
        values = dict(values)
        for key, given, default in (
            ("alpha_crit_deg", alpha_crit_deg, DEFAULT_ROW_DEG[0]),
            ("sigma_ref_deg", sigma_ref_deg, None),
        ):
            stored = values.get(key)
            option = "--" + key.replace("_", "-")
            if stored is not None and given is not None and float(stored) != given:
                raise UsageError(
                    option,
                    f"{option} {given:g} contradicts {key} = {stored:g} in --reference {path}",
                    given,
                )
            values[key] = float(stored) if stored is not None else given
            if values[key] is None:
                values[key] = default
    else:
        from orchestrator.dive.optimizer import optimize

        alpha = DEFAULT_ROW_DEG[0] if alpha_crit_deg is None else alpha_crit_deg
        sigma = DEFAULT_ROW_DEG[1] if sigma_ref_deg is None else sigma_ref_deg
        values = optimize(math.radians(alpha), math.radians(sigma)).to_reference_json()
    return Reference.from_paper_units(values, reel_speed_scale=reel_speed_scale), values


def _check_mu(mu_pct: float) -> None:
    if not 0.0 <= mu_pct <= 100.0:
        raise UsageError("--mu-pct", f"--mu-pct {mu_pct} must be within [0, 100]", mu_pct)


def dive_definition(
    optimised: dict[str, float], mu_pct: float, seed: int, reel_speed_scale: float, source: str
) -> dict[str, object]:
    """What defines a dive, for its summary and plot titles: the row (α∘, σ_ref) [deg],
    μ [%], the master seed, Ω (paper units) and where the reference came from."""
    return {
        "alpha_crit_deg": optimised["alpha_crit_deg"],
        "sigma_ref_deg": optimised["sigma_ref_deg"],
        "mu_pct": mu_pct,
        "seed": seed,
        "omega": {k: optimised[k] for k in OMEGA_KEYS},
        "reel_speed_scale": reel_speed_scale,
        "reference": source,
    }


def describe_dive(definition: dict[str, object]) -> str:
    """One line naming a dive: ``(α∘, σ_ref) = (-2°, 6°), μ = 11 %, seed 1``."""
    sigma = definition["sigma_ref_deg"]
    sigma_text = "?" if sigma is None else f"{sigma:g}°"
    text = (
        f"(α∘, σ_ref) = ({definition['alpha_crit_deg']:g}°, {sigma_text}), "
        f"μ = {definition['mu_pct']:g} %, seed {definition['seed']}"
    )
    if definition.get("reel_speed_scale", 1.0) != 1.0:
        text += f", reel speed ×{definition['reel_speed_scale']:g}"
    return text


def run_dive(
    alpha_crit_deg: float | None,
    sigma_ref_deg: float | None,
    out: Path,
    mu_pct: float = 0.0,
    seed: int = 0,
    reference_json: str | None = None,
    plot: bool = True,
    reel_speed_scale: float = 1.0,
    quiet: bool = False,
) -> dict[str, float]:
    """One closed-loop dive: run it, write results, plots and a summary; return its metrics.

    The run folder is self-contained (:mod:`orchestrator.cosim.bundle`): ``kitecosim run
    OUT/scenario.toml --out OTHER`` repeats the dive bit for bit.
    """
    from orchestrator.cosim.bundle import bundle_scenario
    from orchestrator.cosim.master import Master
    from orchestrator.cosim.scenario import parse_scenario
    from orchestrator.dive.scenarios import dive_metrics, dive_scenario_dict
    from orchestrator.kite.fmus import ensure_fmus

    _check_mu(mu_pct)
    ensure_fmus()
    reference, optimised = reference_for(
        alpha_crit_deg, sigma_ref_deg, reference_json, reel_speed_scale
    )
    alpha_crit_deg = float(optimised["alpha_crit_deg"])
    definition = dive_definition(
        optimised, mu_pct, seed, reel_speed_scale, reference_json or "optimiser"
    )
    doc = dive_scenario_dict(
        reference, math.radians(alpha_crit_deg), intensity_factor=mu_pct / 100.0, seed=seed
    )
    with Master(parse_scenario(doc)) as master:
        result = master.run(progress=None if not quiet else False)
    metrics = dive_metrics(result)
    result.metadata["dive"] = definition
    result.metadata["optimizer"] = optimised
    result.metadata["dive_metrics"] = metrics
    result.metadata["files"] = bundle_scenario(doc, None, out).files
    written = result.write(out)
    if plot:
        from orchestrator.cli.plots.dive import plot_dive

        written += plot_dive(result, out, definition, describe_dive(definition))
    reason = "" if result.status == "error" else f" ({result.reason})"  # errors: stderr, once
    print(f"dive {describe_dive(definition)}: {result.status}{reason}")
    rows = [
        ("P_cyc [kW]", metrics["P_cyc_kW"], optimised.get("P_cyc_kW")),
        ("dt_p [s]", metrics["dt_p_s"], optimised.get("dt_p_s")),
        ("theta_end [deg]", metrics["theta_end_deg"], optimised.get("theta_end_deg")),
        ("sigma_min [deg]", metrics["sigma_min_deg"], optimised.get("sigma_min_deg")),
    ]
    print(f"  {'':18s} {'closed loop':>12s} {'optimiser':>10s}")
    for label, value, planned in rows:
        planned_text = f"{planned:10.3f}" if planned is not None else f"{'-':>10s}"
        print(f"  {label:18s} {value:12.3f} {planned_text}")
    print(
        f"  max |dtheta - dtheta_ref| = {metrics['dtheta_error_max_degps']:.3f} deg/s, "
        f"max |dr - dr_ref| = {metrics['dr_error_max_mps']:.3f} m/s, "
        f"max |W_t| = {metrics['turbulence_max_mps']:.2f} m/s"
    )
    meta = result.metadata
    print(
        f"  {meta['steps_done']} steps in {meta['wall_time_s']:.2f} s wall "
        f"({meta['steps_done'] * meta['step'] / max(meta['wall_time_s'], 1e-9):.0f}x real time)"
    )
    for path in written:
        print(f"  wrote {path}")
    if result.status == "error":
        print(f"kitecosim dive: {result.error}", file=sys.stderr)
    return metrics


def _cmd_dive(args: argparse.Namespace) -> int:
    metrics = run_dive(
        args.alpha_crit_deg,
        args.sigma_ref_deg,
        Path(args.out),
        args.mu_pct,
        args.seed,
        args.reference,
        not args.no_plot,
        args.reel_speed_scale,
        args.quiet,
    )
    return 0 if math.isfinite(metrics["P_cyc_kW"]) else 1


def _cmd_robustness(args: argparse.Namespace) -> int:
    from orchestrator.dive.robustness import MAX_FAILURES, admissible_turbulence
    from orchestrator.dive.scenarios import dive_scenario_dict
    from orchestrator.kite.fmus import ensure_fmus

    check_runs(args.runs)
    if not 1 <= args.mu_max_pct <= 100:
        problem = f"--mu-max-pct {args.mu_max_pct} must be within [1, 100]"
        raise UsageError("--mu-max-pct", problem, args.mu_max_pct)
    ensure_fmus()
    reference, optimised = reference_for(
        args.alpha_crit_deg, args.sigma_ref_deg, args.reference, args.reel_speed_scale
    )
    doc = dive_scenario_dict(reference, math.radians(optimised["alpha_crit_deg"]))
    out = Path(args.out)
    result = admissible_turbulence(
        doc,
        out,
        runs=args.runs,
        max_failures=MAX_FAILURES if args.max_failures is None else args.max_failures,
        mu_max_pct=args.mu_max_pct,
        master_seed=args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        force_new=args.force_new,
    )
    frame = result.levels_frame()
    from orchestrator.cosim.results import write_table

    write_table(frame, out / "levels.csv")
    if result.mu_dagger_pct is None:
        print("mu_dagger: the dive fails without turbulence")
        return 1
    bound = ">= " if result.capped else ""
    print(
        f"mu_dagger = {bound}{result.mu_dagger_pct} %, |W_t|max = {result.wt_max_mps:.2f} m/s "
        f"({int(frame['runs'].sum())} runs; levels in {out / 'levels.csv'})"
    )
    return 0


def _cmd_figure(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if args.number == 6:
        run_dive(
            -2.0,
            6.0,
            out,
            mu_pct=args.mu_pct,
            seed=args.seed,
            reference_json=None,
            plot=True,
            quiet=True,
        )
        return 0
    if args.number == 7:
        from orchestrator.cli.plots.dive import plot_paths

        results = {}
        for sigma in args.sigma_ref_deg:
            try:
                results[sigma] = _dive_result(-2.0, sigma)
            except KitecosimError as exc:
                print(f"  sigma_ref = {sigma:g} deg: {exc}", file=sys.stderr)
        if not results:
            problem = "no sigma_ref of --sigma-ref-deg gave a maneuver"
            raise UsageError("--sigma-ref-deg", problem, args.sigma_ref_deg)
        path = plot_paths(results, out)
        print(f"wrote {path}")
        return 0
    raise UsageError(
        "number",
        f"figure {args.number}: only 6 and 7 are dive figures "
        "(4 and 5: kitecosim equilibria / maps)",
        args.number,
    )


def _dive_result(alpha_crit_deg: float, sigma_ref_deg: float) -> object:
    from orchestrator.cosim.master import Master
    from orchestrator.dive.scenarios import dive_scenario

    reference, _ = reference_for(alpha_crit_deg, sigma_ref_deg, None)
    with Master(dive_scenario(reference, math.radians(alpha_crit_deg))) as master:
        return master.run(progress=False)


def _add_row(p: argparse.ArgumentParser) -> None:
    # None where not given: a --reference file names its own row (DEFAULT_ROW_DEG otherwise)
    p.add_argument("--alpha-crit-deg", type=float, help="α∘ [deg] (default -2)")
    p.add_argument("--sigma-ref-deg", type=float, help="σ_ref [deg] (default 6)")
    p.add_argument(
        "--reference",
        metavar="JSON",
        help="reference from `kitecosim optimize --json` (default: solve it now)",
    )
    p.add_argument(
        "--reel-speed-scale",
        type=float,
        default=1.0,
        help="reel in this many times faster than optimised (paper's workaround)",
    )


def _add_turbulence(
    p: argparse.ArgumentParser, mu_pct: tuple[float, str], seed: tuple[int, str]
) -> None:
    """``--mu-pct`` and ``--seed`` of a turbulent dive, each as (default, help)."""
    p.add_argument("--mu-pct", type=float, default=mu_pct[0], help=mu_pct[1])
    p.add_argument("--seed", type=int, default=seed[0], help=seed[1])


def register(sub: argparse._SubParsersAction) -> None:
    """Add the verbs ``dive``, ``robustness`` and ``figure`` to ``sub``."""
    p = sub.add_parser("dive", help="one closed-loop dive maneuver (summary, CSV, plots)")
    _add_row(p)
    _add_turbulence(
        p,
        (0.0, "turbulence intensity factor μ of eq. (12) [%%] (default 0)"),
        (0, "master seed (default 0)"),
    )
    p.add_argument("--out", default="results/dive", help="output folder")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=_cmd_dive)

    p = sub.add_parser("robustness", help="admissible turbulence μ† of one row (Monte Carlo)")
    _add_row(p)
    p.add_argument("--runs", type=int, default=20, help="maneuvers per level (default 20)")
    # default: robustness.MAX_FAILURES (not imported here: it would load pandas at every start)
    p.add_argument("--max-failures", type=int, help="allowed failures (default 1)")
    p.add_argument("--mu-max-pct", type=int, default=30, help="highest level [%%] (default 30)")
    p.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    add_store_options(p, {"default": "results/robustness", "help": "store and output folder"})
    p.set_defaults(func=_cmd_robustness)

    p = sub.add_parser("figure", help="paper figures 6 (one turbulent dive) and 7 (paths)")
    p.add_argument("number", type=int, help="6 or 7")
    _add_turbulence(
        p,
        (11.0, "figure 6: turbulence μ [%%] (default 11, Table 1's μ† of the row)"),
        (1, "figure 6: master seed (default 1)"),
    )
    p.add_argument(
        "--sigma-ref-deg",
        type=float,
        nargs="+",
        default=[1, 2, 3, 4, 5, 6],
        help="figure 7: σ_ref values [deg] (default 1..6)",
    )
    p.add_argument("--out", default="results/figures", help="output folder")
    p.set_defaults(func=_cmd_figure)

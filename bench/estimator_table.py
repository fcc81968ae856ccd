"""μ† of Table 1 rows with the wind estimator beside μ† with perfect knowledge of the wind.

    python bench/estimator_table.py [--rows=-2:6,-2:3,-3:3,-3:5 | --rows all] [--runs 20]
                                    [--mu-max 30]
                                    [--seed 0] [--workers 2] [--out DIR]

Every row is optimised once (as ``kitecosim table1``), then its Monte-Carlo columns
(the closed loop without turbulence and the μ† search of ``kitecosim robustness``)
are run twice in this process: the controller reading the wind unit
(``wind_source = "true"``) and reading the wind estimator (``"estimate"``,
``docs/estimator.md``), on the same seeds. Prints one markdown table (written into
``docs/estimator.md``) with the campaigns' times and their ratio, measured in turn in
the same run: the machine may be shared, so read the ratio, not the seconds. The row
stores are ``DIR/<source>/campaigns/`` (default ``results/estimator_table``): a rerun
with the same options reads them instead of flying again.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from orchestrator.dive.block_fmus import ensure_fmus  # noqa: E402
from orchestrator.dive.table1 import PAPER_TABLE1, paper_row, solve_table1  # noqa: E402
from orchestrator.dive.table1_campaign import campaign_columns, parse_rows  # noqa: E402
from orchestrator.dive.wind_source import WIND_SOURCES  # noqa: E402

DEFAULT_ROWS = "-2:6,-2:3,-3:3,-3:5"


def _cell(value: float, capped: bool = False, digits: int = 0) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{'≥ ' if capped else ''}{value:.{digits}f}"


def markdown(frames: dict[str, object], runs: int) -> str:
    """The table: one line per row, true and estimate side by side."""
    true, est = frames["true"], frames["estimate"]  # type: ignore[index]
    lines = [
        "| α∘ [°] | σ_ref [°] | μ† paper [%] | μ† true wind [%] | μ† estimate [%] "
        "| ‖W̄_t‖ true [m/s] | ‖W̄_t‖ estimate [m/s] | closed loop (true / estimate) "
        "| maneuvers (true / estimate) | campaign time estimate / true |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (_, a), (_, b) in zip(true.iterrows(), est.iterrows(), strict=True):  # type: ignore[attr-defined]
        ratio = b["campaign_time_s"] / a["campaign_time_s"]
        lines.append(
            f"| {a['alpha_crit_deg']:g} | {a['sigma_ref_deg']:g} | {a['mu_dagger_pct_paper']:g} "
            f"| {_cell(a['mu_dagger_pct'], bool(a['mu_capped']))} "
            f"| {_cell(b['mu_dagger_pct'], bool(b['mu_capped']))} "
            f"| {_cell(a['Wt_max_mps'], digits=2)} | {_cell(b['Wt_max_mps'], digits=2)} "
            f"| {a['closed_loop_status']} / {b['closed_loop_status']} "
            f"| {int(a['campaign_runs'])} / {int(b['campaign_runs'])} | {ratio:.2f} |"
        )
    lines.append("")
    lines.append(
        f"{runs} maneuvers per turbulence level, at most 1 failure (the paper's criterion); "
        "the same seeds for both wind sources."
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--rows", default=DEFAULT_ROWS, help=f"rows, or all (default {DEFAULT_ROWS})"
    )
    parser.add_argument("--runs", type=int, default=20, help="maneuvers per level (20)")
    parser.add_argument("--mu-max", type=int, default=30, help="highest level [%%] (30)")
    parser.add_argument("--seed", type=int, default=0, help="master seed (0)")
    parser.add_argument("--workers", type=int, default=2, help="local Dask workers (2)")
    parser.add_argument("--out", default="results/estimator_table", help="row stores")
    args = parser.parse_args(argv)
    ensure_fmus()
    keys = [(r.alpha_crit_deg, r.sigma_ref_deg) for r in PAPER_TABLE1]
    rows = tuple(
        paper_row(a, s) for a, s in (keys if args.rows == "all" else parse_rows(args.rows))
    )
    solved = solve_table1(rows)
    frames = {}
    for source in WIND_SOURCES:
        print(f"wind_source = {source}:", flush=True)
        frames[source] = campaign_columns(
            solved,
            Path(args.out) / source,
            runs=args.runs,
            mu_max_pct=args.mu_max,
            master_seed=args.seed,
            workers=args.workers,
            progress=False,
            wind_source=source,
        )
    print()
    print(markdown(frames, args.runs))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

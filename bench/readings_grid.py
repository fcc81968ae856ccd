"""Which reading of the paper's turbulence and controller its μ† and ‖W̄_t‖ of Table 1 support.

    python bench/readings_grid.py [--rows all | --rows=-2:6,-3:3] [--runs 20] [--mu-max 30]
                                  [--seed 0] [--workers 2] [--out DIR] [--table-only]

The readings are the grid of the unknowns ``docs/robustness.md`` names, each a set of
``kitecosim table1 --set`` overrides of the dive scenario:

- the gust filters at t = 0: at rest (``units.wind.parameters.initial_state = 1``, the
  default) or a stationary draw (``0``);
- V of the gust filters: the nominal wind W_n (``airspeed_source = 0``, the default) or the
  kite's airspeed (``1``);
- the bandwidth of the tracking controller's θ̇ loop: ω = 2 rad/s (the default) or 1 rad/s
  (``python_units.controller.options.omega``).

Actuator lag on u_α and u_e is not in the grid: neither the KitePlant's pitch actuator
(dα0/dt = k_α u_α) nor the WinchMotor (torque k_m u_e) has one, and no option adds it.

Every row is optimised once (as ``kitecosim table1``), then each reading's Monte-Carlo
columns are run in this process (``campaign_columns`` with the reading's overrides, the
same seeds). Prints one markdown table (written into ``docs/robustness.md``): per reading,
the rows whose μ† is within 2 points of the paper's, the mean |Δμ†|, and ‖W̄_t‖ against
the paper's per α∘ block. The row stores are ``DIR/<reading>/campaigns/`` (default
``results/readings_grid``): a rerun with the same options reads them instead of flying
again. ``DIR/readings.csv`` holds every row of every reading; ``--table-only`` prints the
table of it again without flying.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
import pandas as pd  # noqa: E402

#: μ† within this many points of the paper's counts as agreeing (issue 16 item 5)
WITHIN_PTS = 2.0

#: the grid's axes: (label of the axis, dotted key, [(label, value)]); the first value of
#: each axis is the default reading
AXES = (
    ("filters at t = 0", "units.wind.parameters.initial_state", (("rest", 1), ("stationary", 0))),
    ("V", "units.wind.parameters.airspeed_source", (("W_n", 0), ("airspeed", 1))),
    ("ω [rad/s]", "python_units.controller.options.omega", (("2", 2.0), ("1", 1.0))),
)


def axes(omegas: Sequence[float] | None = None) -> tuple:
    """:data:`AXES`, the ω axis replaced by ``omegas`` [rad/s] when given (2 first keeps
    the default reading first)."""
    if omegas is None:
        return AXES
    label, key, _ = AXES[-1]
    return (*AXES[:-1], (label, key, tuple((f"{w:g}", float(w)) for w in omegas)))


def readings(omegas: Sequence[float] | None = None) -> dict[str, dict[str, object]]:
    """Every reading of the grid (:func:`axes`): its name (``rest-W_n-2``) -> its ``--set``
    overrides (the default reading first, with none)."""
    grid = axes(omegas)
    out: dict[str, dict[str, object]] = {}
    for choice in itertools.product(*(values for _, _, values in grid)):
        name = "-".join(label for label, _ in choice)
        out[name] = {  # a key is set where its value is not the default (AXES' first)
            key: value
            for (_, key, values), (_, value) in zip(AXES, choice, strict=True)
            if value != values[0][1]
        }
    return out


def summary(frame: pd.DataFrame) -> dict[str, float]:
    """The figures of one reading's rows (records of ``campaign_columns``): rows within
    :data:`WITHIN_PTS` of the paper's μ† (all, and per α∘ block), mean |Δμ†| [points], and
    per block the mean of ‖W̄_t‖ ours / paper − 1 [%] and of |‖W̄_t‖ ours − paper| [m/s]."""
    dev = frame.mu_dagger_pct - frame.mu_dagger_pct_paper
    out: dict[str, float] = {
        "rows": float(len(frame)),
        "within": float((dev.abs() <= WITHIN_PTS).sum()),
        "mu_abs_dev": float(dev.abs().mean()),
    }
    for ac, block in frame.groupby("alpha_crit_deg"):
        key = f"{ac:g}"
        bdev = block.mu_dagger_pct - block.mu_dagger_pct_paper
        out[f"within_{key}"] = float((bdev.abs() <= WITHIN_PTS).sum())
        out[f"rows_{key}"] = float(len(block))
        ratio = block.Wt_max_mps / block.Wt_max_mps_paper - 1.0
        out[f"wt_rel_{key}"] = float(ratio.mean() * 100.0)
        out[f"wt_abs_{key}"] = float((block.Wt_max_mps - block.Wt_max_mps_paper).abs().mean())
    return out


def _fmt(value: float, digits: int, signed: bool = False) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"


def markdown(frames: dict[str, pd.DataFrame]) -> str:
    """The table: one line per reading (its axes' values, then :func:`summary`'s figures)."""
    blocks = list(dict.fromkeys(f"{ac:g}" for f in frames.values() for ac in f.alpha_crit_deg))
    header = [label for label, _, _ in AXES]
    header += ["μ† within 2 pts", *(f"within, α∘ = {b}°" for b in blocks), "mean abs Δμ† [pts]"]
    header += [f"‖W̄_t‖ ours/paper − 1, α∘ = {b}° [%]" for b in blocks]
    header += [f"mean abs Δ‖W̄_t‖, α∘ = {b}° [m/s]" for b in blocks]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, frame in frames.items():
        s = summary(frame)
        cells = name.split("-")
        cells.append(f"{s['within']:.0f}/{s['rows']:.0f}")
        cells += [f"{s[f'within_{b}']:.0f}/{s[f'rows_{b}']:.0f}" for b in blocks]
        cells.append(_fmt(s["mu_abs_dev"], 1))
        cells += [_fmt(s[f"wt_rel_{b}"], 0, signed=True) for b in blocks]
        cells += [_fmt(s[f"wt_abs_{b}"], 2) for b in blocks]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", default="all", help='"all" or e.g. "-2:6,-3:3" (α∘:σ_ref, deg)')
    p.add_argument("--runs", type=int, default=20, help="maneuvers per level (20)")
    p.add_argument("--mu-max", type=int, default=30, help="highest level searched [%%] (30)")
    p.add_argument("--seed", type=int, default=0, help="master seed (0)")
    p.add_argument("--workers", type=int, default=2, help="local Dask workers (2)")
    p.add_argument("--out", default=str(ROOT / "results" / "readings_grid"), help="folder")
    p.add_argument(
        "--omega",
        type=float,
        nargs="+",
        default=None,
        metavar="RAD_PER_S",
        help="the values of the omega axis [rad/s] (default 2 1)",
    )
    p.add_argument(
        "--table-only",
        action="store_true",
        help="only print the table of DIR/readings.csv (a grid run before)",
    )
    return p.parse_args()


def frames_of_csv(path: Path, omegas: Sequence[float] | None = None) -> dict[str, pd.DataFrame]:
    """The records of ``readings.csv`` per reading, in the order of :func:`readings`."""
    table = pd.read_csv(path)
    return {
        name: table[table.reading == name].reset_index(drop=True)
        for name in readings(omegas)
        if (table.reading == name).any()
    }


def main() -> int:
    from orchestrator.dive.block_fmus import ensure_fmus
    from orchestrator.dive.table1 import PAPER_TABLE1, paper_row, solve_table1
    from orchestrator.dive.table1_campaign import campaign_columns, parse_rows

    args = _parse()
    out = Path(args.out)
    if args.table_only:
        print(markdown(frames_of_csv(out / "readings.csv", args.omega)))
        return 0
    keys = None if args.rows == "all" else parse_rows(args.rows)
    rows = PAPER_TABLE1 if keys is None else tuple(paper_row(a, s) for a, s in keys)
    ensure_fmus()
    solved = solve_table1(rows)
    frames: dict[str, pd.DataFrame] = {}
    for name, overrides in readings(args.omega).items():
        started = time.perf_counter()
        print(f"reading {name}: --set {overrides or '(none)'}", flush=True)
        frames[name] = campaign_columns(
            solved,
            out / name,
            runs=args.runs,
            mu_max_pct=args.mu_max,
            master_seed=args.seed,
            workers=args.workers,
            progress=False,
            overrides=overrides,
        )
        print(f"reading {name}: {time.perf_counter() - started:.0f} s", flush=True)
    pd.concat([f.assign(reading=n) for n, f in frames.items()]).to_csv(
        out / "readings.csv", index=False, float_format="%.6g"
    )
    table = markdown(frames)
    (out / "readings.md").write_text(table, encoding="utf-8")
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

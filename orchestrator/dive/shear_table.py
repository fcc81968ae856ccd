"""How the Table 1 optimum and μ† move under wind shear: constant wind against a log profile.

The log profile has the roughness length z0 (0.1 m) and is scaled so that W_n at the
passive phase's start height r̄ cos θ̄ = 500 m · cos 70° = 171.0 m is the constant case's
10 m/s (W_n(10 m) = 6.19 m/s): the kite starts in the same wind, and meets more of it as it
climbs over the zenith (θ = 0 at z = r ≈ 420–500 m, W_n ≈ 11.2–11.5 m/s) and less if it
ends low. Every Table 1 row is optimised under both winds (the optimiser columns), and
the Monte-Carlo search of μ† (:mod:`orchestrator.dive.table1_campaign`) flies each row's
own optimum under its own wind, for the rows asked.

Under shear the DrydenWind unit follows MIL-F-8785C: σ_w = μ·W20, W20 the profile's wind
at 20 ft (``models/dryden_wind/readme.md``, "Wind shear"), 5.52 m/s here. So the same μ is a
weaker turbulence than under the constant 10 m/s; the table gives μ† and also
``μ† W20 / W_n(z_start)``, the same σ_w relative to the wind where the dive starts.

Command line::

    python -m orchestrator.dive.shear_table --out DIR [--runs 20] [--mu-rows all]

writes ``DIR/shear_table.md`` and ``DIR/shear_table.csv`` (and the row stores of the
campaigns under ``DIR/constant/`` and ``DIR/log/``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.dive.optimizer import OptimizerResult, PassivePhaseSpec
from orchestrator.dive.robustness import MAX_FAILURES
from orchestrator.dive.table1 import PAPER_TABLE1, PaperRow, solve_table1
from orchestrator.dive.table1_campaign import campaign_columns, parse_rows
from orchestrator.errors import KitecosimError
from orchestrator.kite.wind_profile import W20_HEIGHT, WindProfile, kite_height

__all__ = ["OPTIMIZER_COLUMNS", "log_profile_at_start", "main", "shear_frame", "shear_markdown"]

#: optimiser columns compared (the Table 1 keys) and their headers
OPTIMIZER_COLUMNS = {
    "gamma_theta_degps": "γ_θ [deg/s]",
    "mu_theta_per_s": "μ_θ [1/s]",
    "gamma_r_mps": "γ_r [m/s]",
    "mu_r_mps_per_deg": "μ_r [m/(s·deg)]",
    "P_cyc_kW": "P_cyc [kW]",
    "dt_p_s": "Δt_p [s]",
    "theta_end_deg": "θ̲ [deg]",
}


def log_profile_at_start(
    spec: PassivePhaseSpec, roughness_length: float = 0.1, speed: float = 10.0
) -> WindProfile:
    """The log profile (z0, z_ref = 10 m) with W_n(r̄ cos θ̄) = ``speed`` [m/s]."""
    start = float(kite_height(spec.theta_start, spec.tether_start))
    return WindProfile(kind="log", roughness_length=roughness_length).scaled_to(start, speed)


def _optimizer_records(solved: Sequence[tuple[PaperRow, object, float]]) -> pd.DataFrame:
    records = []
    for row, res, _seconds in solved:
        rec: dict[str, object] = {"alpha_crit_deg": row.alpha_crit_deg}
        rec["sigma_ref_deg"] = row.sigma_ref_deg
        values = res.to_json_dict() if isinstance(res, OptimizerResult) else {}
        rec.update({k: float(values.get(k, math.nan)) for k in OPTIMIZER_COLUMNS})
        rec["status"] = "optimal" if values else type(res).__name__
        records.append(rec)
    return pd.DataFrame.from_records(records)


def shear_frame(
    out: Path,
    rows: Sequence[PaperRow] = PAPER_TABLE1,
    mu_rows: Sequence[tuple[float, float]] | None = None,
    roughness_length: float = 0.1,
    **campaign: object,
) -> tuple[pd.DataFrame, WindProfile]:
    """The optimiser columns of ``rows`` and μ† of ``mu_rows`` under both winds.

    Parameters
    ----------
    out : Path
        Folder of the campaigns' row stores (``constant/``, ``log/``).
    rows : sequence of PaperRow
        Rows optimised (default all 15).
    mu_rows : sequence of (α∘, σ_ref) [deg], optional
        Rows whose μ† is searched (default none; an empty campaign is skipped).
    roughness_length : float
        z0 [m] of the log profile.
    **campaign
        ``runs``, ``mu_max_pct``, ``master_seed``, ``workers`` of
        :func:`~orchestrator.dive.table1_campaign.campaign_columns`.

    Returns
    -------
    (pandas.DataFrame, WindProfile)
        One record per row: ``<key>_constant`` and ``<key>_log`` for the optimiser
        columns, ``mu_dagger_pct_<wind>``, ``Wt_max_mps_<wind>``, ``mu_capped_<wind>``;
        and the log profile.
    """
    spec = PassivePhaseSpec()
    profile = log_profile_at_start(spec, roughness_length)
    winds = {"constant": (spec, None), "log": (spec.with_wind_profile(profile), profile)}
    merged: pd.DataFrame | None = None
    keys = ["alpha_crit_deg", "sigma_ref_deg"]
    for name, (wind_spec, wind_profile) in winds.items():
        solved = solve_table1(rows, spec=wind_spec)
        frame = _optimizer_records(solved)
        chosen = [s for s in solved if (s[0].alpha_crit_deg, s[0].sigma_ref_deg) in (mu_rows or [])]
        if chosen:
            sim = campaign_columns(chosen, out / name, wind_profile=wind_profile, **campaign)  # type: ignore[arg-type]
            frame = frame.merge(
                sim[[*keys, "mu_dagger_pct", "Wt_max_mps", "mu_capped"]], on=keys, how="left"
            )
        frame = frame.set_index(keys).add_suffix(f"_{name}").reset_index()
        merged = frame if merged is None else merged.merge(frame, on=keys)
    assert merged is not None
    return merged, profile


def _cell(value: object, digits: int) -> str:
    return "-" if not isinstance(value, float) or math.isnan(value) else f"{value:.{digits}f}"


def _mu_cell(frame_row: pd.Series, wind: str, scale: float = 1.0) -> str:
    value = frame_row.get(f"mu_dagger_pct_{wind}", math.nan)
    text = _cell(
        float(value) * scale if isinstance(value, float) else value, 0 if scale == 1 else 1
    )
    capped = frame_row.get(f"mu_capped_{wind}")
    return f"≥ {text}" if isinstance(capped, bool | np.bool_) and capped else text


def shear_markdown(frame: pd.DataFrame, profile: WindProfile, note: str = "") -> str:
    """The table as markdown: per row the optimum under both winds, ΔP_cyc, and μ†."""
    start = float(kite_height(PassivePhaseSpec().theta_start, PassivePhaseSpec().tether_start))
    w20 = profile.speed(W20_HEIGHT)
    scale = w20 / profile.speed(start)
    head = " | ".join(f"{h} const / log" for h in OPTIMIZER_COLUMNS.values())
    lines = [
        f"Log profile: {profile.describe()}, z_start = r̄ cos θ̄ = {start:.2f} m, "
        f"W_n(z_start) = {profile.speed(start):.3f} m/s, W20 = {w20:.3f} m/s "
        f"(σ_w = μ W20 under shear; μ†·W20/W_n(z_start) = μ† × {scale:.3f} is the "
        "same σ_w relative to the wind at the start). Constant: W_n = 10 m/s everywhere.",
        "",
        f"| α∘ [deg] | σ_ref [deg] | {head} | ΔP_cyc [%] | μ† [%] const / log "
        "| log μ† × W20/W_n(z_start) [%] | ‖W̄_t‖ [m/s] const / log |",
        "|---|---|" + "---|" * (len(OPTIMIZER_COLUMNS) + 4),
    ]
    digits = {"mu_theta_per_s": 4, "mu_r_mps_per_deg": 4, "P_cyc_kW": 2, "dt_p_s": 1}
    for _, r in frame.iterrows():
        cells = [
            " / ".join(_cell(r[f"{k}_{w}"], digits.get(k, 2)) for w in ("constant", "log"))
            for k in OPTIMIZER_COLUMNS
        ]
        change = 100.0 * (r["P_cyc_kW_log"] / r["P_cyc_kW_constant"] - 1.0)
        wt = " / ".join(_cell(r.get(f"Wt_max_mps_{w}", math.nan), 2) for w in ("constant", "log"))
        lines.append(
            f"| {r['alpha_crit_deg']:g} | {r['sigma_ref_deg']:g} | {' | '.join(cells)} | "
            f"{_cell(change, 1)} | {_mu_cell(r, 'constant')} / {_mu_cell(r, 'log')} | "
            f"{_mu_cell(r, 'log', scale)} | {wt} |"
        )
    return "\n".join(lines) + ("\n\n" + note if note else "") + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write ``shear_table.md`` and ``shear_table.csv`` under ``--out``."""
    parser = argparse.ArgumentParser(
        prog="python -m orchestrator.dive.shear_table", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--out", default="results/shear", help="output folder")
    parser.add_argument("--roughness-length", type=float, default=0.1, help="z0 [m] (0.1)")
    parser.add_argument(
        "--mu-rows", default="all", help='rows with μ†: "all", "none" or "-2:6,-3:1" (all)'
    )
    parser.add_argument("--runs", type=int, default=20, help="maneuvers per level (20)")
    parser.add_argument("--mu-max-pct", type=int, default=30, help="highest level [%%] (30)")
    parser.add_argument("--seed", type=int, default=0, help="master seed (0)")
    parser.add_argument("--workers", type=int, default=2, help="local Dask workers (2)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs {args.runs}: must be >= 1")
    if not (math.isfinite(args.roughness_length) and 0.0 < args.roughness_length < W20_HEIGHT):
        parser.error(f"--roughness-length {args.roughness_length}: must lie in (0, 6.096) m")
    all_keys = [(r.alpha_crit_deg, r.sigma_ref_deg) for r in PAPER_TABLE1]
    try:
        named = {"all": all_keys, "none": []}
        mu_rows = named[args.mu_rows] if args.mu_rows in named else parse_rows(args.mu_rows)
    except (ValueError, KitecosimError) as exc:
        parser.error(f"--mu-rows {args.mu_rows!r}: {exc}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    frame, profile = shear_frame(
        out,
        mu_rows=mu_rows,
        roughness_length=args.roughness_length,
        runs=args.runs,
        mu_max_pct=args.mu_max_pct,
        master_seed=args.seed,
        workers=args.workers,
    )
    frame.to_csv(out / "shear_table.csv", index=False, float_format="%.6g")
    note = (
        f"μ† from {args.runs} maneuvers per level, at most {MAX_FAILURES} failure(s), levels "
        f"up to {args.mu_max_pct} % (seed {args.seed}); {len(mu_rows or [])} of {len(frame)} "
        f"rows searched; {time.perf_counter() - started:.0f} s (runs already in the stores "
        f"under --out are not rerun). Regenerate: `python -m orchestrator.dive.shear_table "
        f"--out DIR --runs {args.runs} --mu-rows {args.mu_rows} --mu-max-pct {args.mu_max_pct}`."
    )
    text = shear_markdown(frame, profile, note)
    (out / "shear_table.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Table 1 of the paper (dive maneuver optimisation): the printed values and our rows.

:data:`PAPER_TABLE1` holds the 15 printed rows (paper units: deg, kW, deg/s,
m/s, s, %). :func:`solve_table1` runs :func:`orchestrator.dive.optimizer.optimize`
on every row and :func:`table1_frame` puts ours beside the paper's with the
deviation of each column; :func:`write_table1` writes ``table1.csv`` and
``table1.md``. The simulation columns (μ†, ‖W̄_t‖) need the tracking
controller and the turbulence campaign (a later issue): they are listed from
the paper only.

The polar's attached-flow parameters are calibrated on :data:`CALIBRATION_ROWS`
(P_cyc only, :mod:`orchestrator.dive.polar_calibration`); every other row is a
validation row, marked ``held_out`` in the output.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from orchestrator.constants import DEG
from orchestrator.cosim.results import write_table
from orchestrator.dive.optimizer import (
    JSON_KEYS,
    InfeasibleError,
    OptimizerResult,
    PassivePhaseSpec,
    SolverError,
    get_optimizer,
)
from orchestrator.errors import Table1Error
from orchestrator.kite.aero.polar import Polar
from orchestrator.kite.model import KiteParameters

#: What one row's solve gives: the optimum, or why there is none.
RowOutcome = OptimizerResult | InfeasibleError | SolverError

__all__ = [
    "CALIBRATION_ROWS",
    "FIDELITY_GOALS",
    "PAPER_COLUMN",
    "PAPER_TABLE1",
    "PaperRow",
    "RowOutcome",
    "Table1Error",
    "fidelity_summary",
    "markdown_table",
    "paper_row",
    "solve_table1",
    "table1_frame",
    "write_table1",
]


@dataclass(frozen=True)
class PaperRow:
    """One printed row of Table 1 (paper units).

    Attributes
    ----------
    alpha_crit_deg, sigma_ref_deg : float
        α∘ and σ_ref [deg].
    p_cyc_kw : float
        P_cyc [kW].
    dtheta_start_degps, dtheta_end_degps : float
        θ̇_ref at start and end [deg/s] (printed as −(start, end), note 9).
    dr_start_mps, dr_end_mps : float
        ṙ_ref at start and end [m/s].
    theta_end_deg : float
        θ̲ [deg].
    dt_p_s : float
        Δt_p [s].
    mu_dagger_pct : float
        μ† [%] (simulation column).
    wt_max_mps : float
        ‖W̄_t‖ [m/s] (simulation column).
    """

    alpha_crit_deg: float
    sigma_ref_deg: float
    p_cyc_kw: float
    dtheta_start_degps: float
    dtheta_end_degps: float
    dr_start_mps: float
    dr_end_mps: float
    theta_end_deg: float
    dt_p_s: float
    mu_dagger_pct: float
    wt_max_mps: float

    @property
    def key(self) -> tuple[float, float]:
        """(α∘, σ_ref) [deg]."""
        return (self.alpha_crit_deg, self.sigma_ref_deg)


def _row(
    a: float,
    s: float,
    p: float,
    th: tuple[float, float],
    dr: tuple[float, float],
    th_end: float,
    dt: float,
    mu: float,
    wt: float,
) -> PaperRow:
    return PaperRow(a, s, p, -th[0], -th[1], -dr[0], -dr[1], th_end, dt, mu, wt)


#: Table 1 as printed (signs of the −(start, end) columns applied).
PAPER_TABLE1: tuple[PaperRow, ...] = (
    _row(-3, 1, 10.9, (0.4, 0.4), (6.0, 6.0), 64, 17, 3, 1.1),
    _row(-3, 2, 10.5, (1.2, 1.2), (6.0, 6.0), 50, 17, 6, 1.9),
    _row(-3, 3, 10.0, (1.8, 1.7), (6.0, 6.0), 41, 17, 8, 3.2),
    _row(-3, 4, 9.4, (2.3, 2.1), (6.0, 6.0), 34, 17, 10, 3.8),
    _row(-3, 5, 8.7, (2.7, 2.4), (6.0, 6.0), 28, 17, 12, 4.7),
    _row(-3, 6, 8.0, (3.1, 2.6), (6.0, 6.0), 22, 17, 12, 5.9),
    _row(-3, 7, 7.2, (3.3, 2.7), (5.0, 6.0), 15, 18, 14, 6.0),
    _row(-3, 8, 6.5, (3.5, 2.6), (3.9, 5.7), 7, 21, 16, 7.8),
    _row(-3, 9, 5.8, (3.5, 2.1), (2.0, 5.1), -6, 28, 20, 6.4),
    _row(-2, 1, 9.5, (2.0, 2.0), (5.6, 6.0), 35, 17, 2, 1.1),
    _row(-2, 2, 8.8, (2.7, 2.2), (5.6, 6.0), 28, 17, 5, 2.7),
    _row(-2, 3, 7.9, (2.9, 2.4), (4.2, 6.0), 18, 20, 6, 3.0),
    _row(-2, 4, 7.1, (3.1, 2.1), (3.0, 5.3), 7, 24, 8, 4.5),
    _row(-2, 5, 6.4, (3.3, 1.7), (1.8, 4.7), -3, 30, 9, 5.3),
    _row(-2, 6, 5.9, (3.4, 1.3), (0.5, 4.4), -11, 37, 11, 6.1),
)

#: The rows the polar's attached-flow parameters are calibrated on (P_cyc only).
CALIBRATION_ROWS: tuple[tuple[float, float], ...] = ((-3.0, 3.0), (-3.0, 8.0), (-2.0, 4.0))

#: Issue 4's fidelity goals on the held-out rows: (column, kind, tolerance).
FIDELITY_GOALS: tuple[tuple[str, str, float], ...] = (
    ("P_cyc_kW", "relative", 0.03),
    ("dt_p_s", "relative", 0.10),
    ("theta_end_deg", "absolute", 5.0),
    ("dtheta_ref_start_degps", "absolute", 0.3),
    ("dtheta_ref_end_degps", "absolute", 0.3),
    ("dr_ref_start_mps", "absolute", 0.5),
    ("dr_ref_end_mps", "absolute", 0.5),
)

#: Our JSON key -> the paper column it is compared with.
PAPER_COLUMN = {
    "P_cyc_kW": "p_cyc_kw",
    "dtheta_ref_start_degps": "dtheta_start_degps",
    "dtheta_ref_end_degps": "dtheta_end_degps",
    "dr_ref_start_mps": "dr_start_mps",
    "dr_ref_end_mps": "dr_end_mps",
    "theta_end_deg": "theta_end_deg",
    "dt_p_s": "dt_p_s",
}


def paper_row(alpha_crit_deg: float, sigma_ref_deg: float) -> PaperRow:
    """The printed row for (α∘, σ_ref) [deg].

    Raises
    ------
    Table1Error
        If Table 1 has no such row.
    """
    for row in PAPER_TABLE1:
        if row.key == (alpha_crit_deg, sigma_ref_deg):
            return row
    raise Table1Error(
        f"Table 1 has no row alpha_crit = {alpha_crit_deg} deg, sigma_ref = {sigma_ref_deg} deg"
    )


def solve_table1(
    rows: Sequence[PaperRow] = PAPER_TABLE1,
    *,
    polar: Polar | str | Path | None = None,
    spec: PassivePhaseSpec | None = None,
    params: KiteParameters | None = None,
) -> list[tuple[PaperRow, RowOutcome, float]]:
    """Optimise every row.

    Parameters
    ----------
    rows : sequence of PaperRow, optional
        Rows to solve (default all 15).
    polar, spec, params : optional
        As :func:`orchestrator.dive.optimizer.optimize`.

    Returns
    -------
    list of (PaperRow, OptimizerResult or InfeasibleError, seconds)
        An infeasible row carries its :class:`InfeasibleError` (with the best
        σ reachable) instead of a result, a failed one its :class:`SolverError`.
    """
    opt = get_optimizer(polar, spec, params)
    out: list[tuple[PaperRow, RowOutcome, float]] = []
    for row in rows:
        t0 = time.perf_counter()
        try:
            res: RowOutcome = opt.optimize(row.alpha_crit_deg * DEG, row.sigma_ref_deg * DEG)
        except (InfeasibleError, SolverError) as exc:
            res = exc
        out.append((row, res, time.perf_counter() - t0))
    return out


def table1_frame(
    solved: Sequence[tuple[PaperRow, RowOutcome, float]],
) -> pd.DataFrame:
    """Our columns, the paper's, and the deviations, one row per Table 1 row.

    Columns: ``alpha_crit_deg, sigma_ref_deg``, the JSON keys of
    :data:`orchestrator.dive.optimizer.JSON_KEYS`, then for each compared column
    ``<key>_paper`` and ``<key>_dev`` (ours − paper), then ``held_out``,
    ``n_slots``, ``tension_min_N``, ``status`` and ``time_s``.
    """
    records: list[dict[str, Any]] = []
    for row, res, seconds in solved:
        rec: dict[str, Any] = {
            "alpha_crit_deg": row.alpha_crit_deg,
            "sigma_ref_deg": row.sigma_ref_deg,
        }
        if isinstance(res, OptimizerResult):
            rec.update(res.to_json_dict())
            status = "optimal"
            n_slots, t_min = res.n_slots, res.tension_min
        elif isinstance(res, InfeasibleError):
            rec.update({k: math.nan for k in JSON_KEYS})
            rec["sigma_min_deg"] = res.best_sigma / DEG
            status = "infeasible"
            n_slots, t_min = 0, math.nan
        else:
            rec.update({k: math.nan for k in JSON_KEYS})
            status = "solver failed"
            n_slots, t_min = 0, math.nan
        for key, col in PAPER_COLUMN.items():
            paper = float(getattr(row, col))
            rec[f"{key}_paper"] = paper
            rec[f"{key}_dev"] = rec[key] - paper
        rec["held_out"] = row.key not in CALIBRATION_ROWS
        rec["n_slots"] = n_slots
        rec["tension_min_N"] = t_min
        rec["status"] = status
        rec["time_s"] = seconds
        records.append(rec)
    return pd.DataFrame.from_records(records)


def _within(frame: pd.DataFrame, key: str, kind: str, tol: float) -> pd.Series:
    dev = frame[f"{key}_dev"]
    if kind == "relative":
        dev = dev / frame[f"{key}_paper"]
    return dev.abs() <= tol


def fidelity_summary(frame: pd.DataFrame) -> pd.DataFrame:
    """Per goal: how many held-out rows meet it, and the largest miss.

    Returns
    -------
    pandas.DataFrame
        Columns ``column, kind, tolerance, rows_within, rows_held_out,
        worst_deviation`` (relative deviations as fractions).
    """
    held = frame[frame["held_out"]]
    out = []
    for key, kind, tol in FIDELITY_GOALS:
        dev = held[f"{key}_dev"]
        if kind == "relative":
            dev = dev / held[f"{key}_paper"]
        worst = float(dev.abs().max()) if len(dev) else math.nan
        out.append(
            {
                "column": key,
                "kind": kind,
                "tolerance": tol,
                "rows_within": int(_within(held, key, kind, tol).sum()),
                "rows_held_out": len(held),
                "worst_deviation": worst,
            }
        )
    return pd.DataFrame(out)


def markdown_table(frame: pd.DataFrame) -> str:
    """Ours beside the paper's, as a Markdown table (ours / paper per cell).

    Returns
    -------
    str
        The table plus a fidelity summary of the held-out rows.
    """
    head = (
        "| α∘ [deg] | σ_ref [deg] | P_cyc [kW] | θ̇_ref start, end [deg/s] | "
        "ṙ_ref start, end [m/s] | θ̲ [deg] | Δt_p [s] | σ_min [deg] | role |"
    )
    lines = [head, "|" + "---|" * 9]
    for _, r in frame.iterrows():
        if r["status"] != "optimal":
            what = (
                f"infeasible (best σ {r.sigma_min_deg:.2f} deg)"
                if r["status"] == "infeasible"
                else str(r["status"])
            )
            lines.append(
                f"| {r.alpha_crit_deg:g} | {r.sigma_ref_deg:g} | {what} / {r.P_cyc_kW_paper:g} "
                f"| | | | | | {'held out' if r.held_out else 'calibration'} |"
            )
            continue
        lines.append(
            f"| {r.alpha_crit_deg:g} | {r.sigma_ref_deg:g} "
            f"| {r.P_cyc_kW:.2f} / {r.P_cyc_kW_paper:g} "
            f"| ({r.dtheta_ref_start_degps:.2f}, {r.dtheta_ref_end_degps:.2f}) / "
            f"({r.dtheta_ref_start_degps_paper:g}, {r.dtheta_ref_end_degps_paper:g}) "
            f"| ({r.dr_ref_start_mps:.2f}, {r.dr_ref_end_mps:.2f}) / "
            f"({r.dr_ref_start_mps_paper:g}, {r.dr_ref_end_mps_paper:g}) "
            f"| {r.theta_end_deg:.1f} / {r.theta_end_deg_paper:g} "
            f"| {r.dt_p_s:.1f} / {r.dt_p_s_paper:g} "
            f"| {r.sigma_min_deg:.3f} "
            f"| {'held out' if r.held_out else 'calibration'} |"
        )
    summary = fidelity_summary(frame)
    lines += [
        "",
        "Held-out rows within the issue's goals:",
        "",
        "| column | goal | rows within | worst deviation |",
        "|---|---|---|---|",
    ]
    for _, s in summary.iterrows():
        goal = f"{s.tolerance:.0%}" if s.kind == "relative" else f"±{s.tolerance:g}"
        worst = f"{s.worst_deviation:.1%}" if s.kind == "relative" else f"{s.worst_deviation:.2f}"
        lines.append(f"| {s.column} | {goal} | {s.rows_within}/{s.rows_held_out} | {worst} |")
    return "\n".join(lines) + "\n"


def write_table1(
    out_dir: Path,
    solved: Sequence[tuple[PaperRow, RowOutcome, float]],
) -> pd.DataFrame:
    """Write ``table1.csv`` and ``table1.md`` into ``out_dir``.

    Parameters
    ----------
    out_dir : pathlib.Path
        Output folder (created).
    solved : sequence
        From :func:`solve_table1`.

    Returns
    -------
    pandas.DataFrame
        The table written.

    Raises
    ------
    Table1Error
        If the folder cannot be created.
    """
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise Table1Error(f"--out {out_dir}: cannot create folder ({exc})") from exc
    frame = table1_frame(solved)
    write_table(frame, out_dir / "table1.csv")
    total = sum(s for _, _, s in solved)
    text = (
        "# Table 1, optimiser columns: ours / paper\n\n"
        f"{len(solved)} rows solved in {total:.2f} s. Calibration rows (P_cyc only): "
        + ", ".join(f"({a:g}, {s:g})" for a, s in CALIBRATION_ROWS)
        + " deg.\n\n"
        + markdown_table(frame)
    )
    (out_dir / "table1.md").write_text(text, encoding="utf-8")
    return frame

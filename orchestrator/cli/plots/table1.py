"""Figures of Table 1 beside the paper: the optimiser columns and the admissible
turbulence of the Monte Carlo columns."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from orchestrator.cli.plots import finish_figure, pyplot, save_figure


def plot_table1(frame: pd.DataFrame, path: Path) -> None:
    """P_cyc, θ̲ and Δt_p against σ_ref, ours and the paper's, one line per α∘.

    Parameters
    ----------
    frame : pandas.DataFrame
        From :func:`orchestrator.dive.table1.write_table1`.
    path : Path
        PNG file.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for a, marker in ((-3.0, "o"), (-2.0, "s")):
        sub = frame[frame["alpha_crit_deg"] == a]
        for ax, key, label in zip(
            axes,
            ("P_cyc_kW", "theta_end_deg", "dt_p_s"),
            ("P_cyc [kW]", "θ̲ [deg]", "Δt_p [s]"),
            strict=True,
        ):
            ax.plot(sub["sigma_ref_deg"], sub[key], marker + "-", label=f"ours α∘ = {a:g}°")
            ax.plot(
                sub["sigma_ref_deg"],
                sub[f"{key}_paper"],
                marker + "--",
                mfc="none",
                label=f"paper α∘ = {a:g}°",
            )
            ax.set_xlabel("σ_ref [deg]")
            ax.set_ylabel(label)
            ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7)
    finish_figure(fig, "Table 1, optimiser columns: ours vs paper", path)


def plot_table1_campaign(frame: pd.DataFrame, path: Path) -> None:
    """μ† and ‖W̄_t‖ against σ_ref, ours and the paper's, one line per α∘.

    Parameters
    ----------
    frame : pandas.DataFrame
        The full table, from :func:`orchestrator.dive.table1_campaign.write_full_table1`.
    path : Path
        PNG file.
    """
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for ac, group in frame.groupby("alpha_crit_deg"):
        for ax, key, label in (
            (axes[0], "mu_dagger_pct", "μ† [%]"),
            (axes[1], "Wt_max_mps", "‖W̄_t‖ [m/s]"),
        ):
            (line,) = ax.plot(group["sigma_ref_deg"], group[key], "o-", label=f"ours, α∘ = {ac:g}°")
            ax.plot(
                group["sigma_ref_deg"],
                group[f"{key}_paper"],
                "s--",
                color=line.get_color(),
                alpha=0.6,
                label=f"paper, α∘ = {ac:g}°",
            )
            ax.set(xlabel="σ_ref [deg]", ylabel=label)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Table 1, admissible turbulence: ours vs the paper", fontsize=10)
    save_figure(fig, path, dpi=110)

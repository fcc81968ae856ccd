"""Figures of the equilibrium analysis: θ-equilibria by stability with the MSNS (paper
Fig. 4) and the quasi-steady tension and robustness index maps (Fig. 5)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from orchestrator.cli.plots import finish_figure, pyplot
from orchestrator.constants import DEG
from orchestrator.kite.equilibria import (
    SADDLE,
    STABLE_FOCUS,
    STABLE_NODE,
    UNSTABLE,
    EquilibriumSet,
)

#: the colour of each kind of equilibrium
STABILITY_COLOURS = {
    STABLE_NODE: "tab:blue",
    STABLE_FOCUS: "tab:green",
    SADDLE: "tab:red",
    UNSTABLE: "tab:orange",
}


def plot_equilibria(sets: Sequence[EquilibriumSet], path: Path) -> None:
    """Fig. 4-like figure: θ̂ vs α0 by stability (top), α̂, σ, T̂ on the MSNS (bottom).

    Parameters
    ----------
    sets : sequence of EquilibriumSet
        One column of panels per reel speed.
    path : pathlib.Path
        PNG file.
    """
    plt = pyplot()
    fig, axes = plt.subplots(2, len(sets), figsize=(4.6 * len(sets), 7.5), squeeze=False)
    for col, es in enumerate(sets):
        ax = axes[0, col]
        for kind, colour in STABILITY_COLOURS.items():
            part = es.table[es.table["stability"] == kind]
            ax.plot(part["alpha0_deg"], part["theta_deg"], ".", ms=1.5, color=colour, label=kind)
        m = es.msns
        ax.plot(m["alpha0_deg"], m["theta_deg"], "-", color="k", lw=1.2, label="MSNS")
        if math.isfinite(es.theta_edge):
            ax.axhline(
                es.theta_edge / DEG,
                color="grey",
                ls="--",
                lw=0.8,
                label=f"θ† = {es.theta_edge / DEG:.2f}°",
            )
        ax.set_title(f"ṙ = {es.reel_speed:g} m/s")
        ax.set_xlabel("α0 [deg]")
        ax.set_ylabel("θ̂ [deg]")
        lo = (es.theta_edge / DEG if math.isfinite(es.theta_edge) else -30.0) - 10.0
        ax.set_ylim(lo, 90)
        shown = es.table[es.table["theta_deg"] >= lo]
        if not shown.empty:
            ax.set_xlim(shown["alpha0_deg"].min() - 5.0, shown["alpha0_deg"].max() + 5.0)
        ax.grid(True, lw=0.3)
        if col == 0:
            ax.legend(fontsize=7, markerscale=6, loc="lower left")
        ax2 = axes[1, col]
        ax2.plot(m["theta_deg"], m["alpha_deg"], label="α̂ [deg]")
        ax2.plot(m["theta_deg"], m["sigma_deg"], label=f"σ [deg] (α∘ = {es.alpha_crit / DEG:g}°)")
        ax2.set_xlabel("θ̂ on the MSNS [deg]")
        ax2.set_ylabel("angle [deg]")
        ax2.grid(True, lw=0.3)
        ax3 = ax2.twinx()
        ax3.plot(m["theta_deg"], m["tension_N"], color="tab:red", label="T̂ [N]")
        ax3.set_ylabel("T̂ [N]", color="tab:red")
        lines = ax2.get_lines() + ax3.get_lines()
        ax2.legend(lines, [ln.get_label() for ln in lines], fontsize=7)
    finish_figure(fig, "θ-equilibria (θ̇ = 0) as a function of α0 and ṙ (paper Fig. 4)", path)


def plot_maps(frame: pd.DataFrame, path: Path) -> None:
    """Fig. 5-like figure: T (solid) and σ (dashed) vs θ, one panel per ṙ.

    Parameters
    ----------
    frame : pandas.DataFrame
        From :func:`orchestrator.kite.equilibria.quasi_steady_map`.
    path : pathlib.Path
        PNG file.
    """
    plt = pyplot()
    speeds = list(dict.fromkeys(frame["reel_speed_mps"]))
    fig, axes = plt.subplots(1, len(speeds), figsize=(5.0 * len(speeds), 4.2), squeeze=False)
    for col, dr in enumerate(speeds):
        ax = axes[0, col]
        ax_s = ax.twinx()
        sub = frame[frame["reel_speed_mps"] == dr]
        for k, (dth, g) in enumerate(sub.groupby("dtheta_degps", sort=False)):
            c = f"C{k}"
            ax.plot(g["theta_deg"], g["tension_N"], "-", color=c, label=f"θ̇ = {dth:g}°/s")
            ax_s.plot(g["theta_deg"], g["sigma_deg"], "--", color=c)
        ax.set_title(f"ṙ = {dr:g} m/s  (T solid, σ dashed)")
        ax.set_xlabel("θ [deg]")
        ax.set_ylabel("T [N]")
        ax_s.set_ylabel("σ [deg]")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    finish_figure(fig, "Quasi-steady tension and robustness index (paper Fig. 5)", path)

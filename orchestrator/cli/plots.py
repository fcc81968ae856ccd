"""PNG plots of a run (matplotlib, Agg backend): angles in degrees at this edge."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.cosim.results import RunResult

# panels: title, y label, [(column, label, to_degrees)]
PANELS = [
    (
        "Kite angles",
        "[deg]",
        [("kite.theta", "θ", True), ("kite.alpha", "α", True), ("kite.alpha0", "α0", True)],
    ),
    ("Tether tension", "T [N]", [("kite.tension", "T", False)]),
    ("Tether", "r [m]", [("winch.tether_length", "r", False)]),
    ("Reel speed", "ṙ [m/s]", [("winch.reel_speed", "ṙ", False)]),
    ("Power", "P [kW]", [("winch.power_electric", "P_e", False)]),
    (
        "Wind",
        "[m/s]",
        [
            ("wind.turbulence_x", "W_t,x", False),
            ("wind.turbulence_y", "W_t,y", False),
            ("wind.turbulence_z", "W_t,z", False),
        ],
    ),
]


def plot_run(result: RunResult, out_dir: Path, name: str = "run") -> list[Path]:
    """Write ``<name>_timeseries.png`` (and ``<name>_path.png`` with kite x, z).

    Parameters
    ----------
    result : RunResult
        The run to plot; panels whose signals were not recorded are left out.
    out_dir : Path
        Folder for the PNG files.
    name : str
        File name prefix.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = result.data
    out_dir.mkdir(parents=True, exist_ok=True)
    panels = [p for p in PANELS if any(col in data for col, _, _ in p[2])]
    if not panels:  # an unfamiliar system: plot the first recorded signals
        panels = [(c, c, [(c, c, False)]) for c in list(data.columns)[1:7]]
    written = []
    fig, axes = plt.subplots(
        len(panels),
        1,
        figsize=(8, 2.2 * len(panels)),
        sharex=True,
        constrained_layout=True,
        squeeze=False,
    )
    time = data["time"].to_numpy()
    for ax, (title, ylabel, lines) in zip(axes[:, 0], panels, strict=True):
        for col, label, degrees in lines:
            if col not in data:
                continue
            y = data[col].to_numpy(dtype=float)
            if col == "winch.power_electric":
                y = y / 1000.0
            ax.plot(time, np.degrees(y) if degrees else y, label=label, lw=1)
        ax.set(title=title, ylabel=ylabel)
        ax.grid(alpha=0.3)
        if len(lines) > 1:
            ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(
        f"{result.metadata.get('scenario', name)}, seed {result.metadata.get('master_seed', '?')}: "
        f"{result.status} ({result.reason})",
        fontsize=9,
    )
    path = out_dir / f"{name}_timeseries.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    if "kite.x" in data and "kite.z" in data:
        fig, ax = plt.subplots(figsize=(6, 5), constrained_layout=True)
        ax.plot(data["kite.x"], data["kite.z"], lw=1.2)
        ax.plot([0], [0], "ks")
        ax.set(
            xlabel="x [m] (downwind)",
            ylabel="z [m]",
            title="Kite path in the x-z plane",
            aspect="equal",
        )
        ax.grid(alpha=0.3)
        path = out_dir / f"{name}_path.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def plot_dive(result: RunResult, out_dir: Path, definition: dict, description: str) -> list[Path]:
    """The paper's Fig. 6 layout for one dive: θ, r, α with α∘, σ with σ_ref, T, power, W_t.

    Parameters
    ----------
    definition : dict
        What defines the dive (``alpha_crit_deg``, ``sigma_ref_deg`` [deg] or None, ``omega``),
        see :func:`orchestrator.cli.dive.dive_definition`.
    description : str
        The dive's one-line name for the title (row, μ, seed).
    """
    alpha_crit_deg = definition["alpha_crit_deg"]
    sigma_ref_deg = definition["sigma_ref_deg"]
    omega = definition["omega"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = result.data
    t = d["time"].to_numpy()
    fig, axes = plt.subplots(4, 2, figsize=(11, 10), sharex=True, constrained_layout=True)
    ax = axes.ravel()
    ax[0].plot(t, np.degrees(d["kite.theta"]), label="θ")
    ax[0].set(ylabel="θ [deg]", title="complementary elevation")
    ax[1].plot(t, d["winch.tether_length"])
    ax[1].set(ylabel="r [m]", title="tether length")
    ax[2].plot(t, np.degrees(d["kite.alpha"]), label="α")
    ax[2].axhline(alpha_crit_deg, color="r", ls="--", label="α∘")
    ax[2].set(ylabel="[deg]", title="angle of attack")
    ax[2].legend(fontsize=8)
    ax[3].plot(t, np.degrees(d["monitor.sigma"]), label="σ")
    if sigma_ref_deg is not None:
        ax[3].axhline(sigma_ref_deg, color="r", ls="--", label="σ_ref")
    ax[3].set(ylabel="[deg]", title="robustness index (eq. 6)")
    ax[3].legend(fontsize=8)
    ax[4].plot(t, d["kite.tension"])
    ax[4].set(ylabel="T [N]", title="tether tension")
    ax[5].plot(t, d["winch.power_electric"] / 1e3)
    ax[5].set(ylabel="P_e [kW]", title="electric power (negative: drawn)")
    ax[6].plot(t, np.degrees(d["kite.dtheta"]), label="θ̇")
    ax[6].plot(t, np.degrees(d["reference.dtheta_ref"]), "--", label="θ̇_ref")
    ax[6].set(ylabel="[deg/s]", title="tracking")
    ax[6].legend(fontsize=8)
    for col, label in [
        ("wind.turbulence_x", "W_t,x"),
        ("wind.turbulence_y", "W_t,y"),
        ("wind.turbulence_z", "W_t,z"),
    ]:
        ax[7].plot(t, d[col], lw=0.6, label=label)
    ax[7].set(ylabel="[m/s]", title="turbulence")
    ax[7].legend(fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    metrics = result.metadata.get("dive_metrics", {})
    fig.suptitle(
        f"Dive {description}: {result.status}; "
        f"P_cyc = {metrics.get('P_cyc_kW', float('nan')):.2f} kW, "
        f"Δt_p = {metrics.get('dt_p_s', float('nan')):.1f} s\n"
        f"Ω = (γ_θ {omega['gamma_theta_degps']:.4g} °/s, μ_θ {omega['mu_theta_per_s']:.4g} 1/s, "
        f"γ_r {omega['gamma_r_mps']:.4g} m/s, μ_r {omega['mu_r_mps_per_deg']:.4g} m/s/°)",
        fontsize=10,
    )
    path = out_dir / "dive.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def plot_paths(results: dict[float, RunResult], out_dir: Path) -> Path:
    """The paper's Fig. 7: kite paths in the x-z plane for several σ_ref (no turbulence)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 6), constrained_layout=True)
    for sigma, result in sorted(results.items()):
        d = result.data
        ax.plot(d["kite.x"], d["kite.z"], label=f"σ_ref = {sigma:g}° ({result.status})")
    ax.plot([0], [0], "ks")
    ax.set(
        xlabel="x [m] (downwind)",
        ylabel="z [m]",
        aspect="equal",
        title="Dive maneuver paths, α∘ = −2°, W_t = 0",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path = out_dir / "figure7_paths.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

"""Figures of a run: its time series and kite path (``kitecosim run --plot``, the demo),
and the demo's three units alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.cli.plots import kite_path_axes, pyplot, save_figure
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

    Returns
    -------
    list of Path
        The files written.
    """
    plt = pyplot()
    data = result.data
    out_dir.mkdir(parents=True, exist_ok=True)
    panels = [p for p in PANELS if any(col in data for col, _, _ in p[2])]
    if not panels:  # an unfamiliar system: plot the first recorded numeric signals
        numeric = [
            c for c in list(data.columns)[1:] if pd.api.types.is_numeric_dtype(data[c].dtype)
        ]
        panels = [(c, c, [(c, c, False)]) for c in numeric[:6]]
    if not panels:  # nothing numeric recorded: no plot
        return []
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
    written = [save_figure(fig, out_dir / f"{name}_timeseries.png", dpi=110)]
    if "kite.x" in data and "kite.z" in data:
        fig, ax = plt.subplots(figsize=(6, 5), constrained_layout=True)
        ax.plot(data["kite.x"], data["kite.z"], lw=1.2)
        kite_path_axes(ax, "Kite path in the x-z plane")
        written.append(save_figure(fig, out_dir / f"{name}_path.png", dpi=110))
    return written


def plot_units(winch: np.ndarray, kite: np.ndarray, dryden: np.ndarray, path: Path) -> Path:
    """The demo's units alone, one panel each: tether length, θ and α, turbulence.

    Parameters
    ----------
    winch, kite, dryden : numpy.ndarray
        fmpy results (structured arrays with ``time``) of WinchMotor, KitePlant and
        DrydenWind simulated alone.
    path : Path
        PNG file.
    """
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), constrained_layout=True)
    axes[0].plot(winch["time"], winch["tether_length"])
    axes[0].set(xlabel="t [s]", ylabel="tether length [m]", title="WinchMotor alone")
    axes[1].plot(kite["time"], np.degrees(kite["theta"]), label="θ")
    axes[1].plot(kite["time"], np.degrees(kite["alpha"]), label="α")
    axes[1].set(xlabel="t [s]", ylabel="[deg]", title="KitePlant on a fixed 500 m tether")
    axes[1].legend()
    for name, label in [("turbulence_x", "u"), ("turbulence_y", "v"), ("turbulence_z", "w")]:
        axes[2].plot(dryden["time"], dryden[name], lw=0.5, label=label)
    axes[2].set(xlabel="t [s]", ylabel="W_t [m/s]", title="DrydenWind, μ = 0.1, z = 171 m")
    axes[2].legend()
    return save_figure(fig, path, dpi=110)

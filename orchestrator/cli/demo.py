"""``kitecosim demo``: run each plant FMU alone, then the coupled plant, and summarise.

A quick end-to-end check that the FMUs build, load and behave: the winch reels
in at constant tension and voltage, the kite is released at θ = 70° on a fixed
tether, the Dryden unit produces ten minutes of turbulence whose spread is
compared with eq. (12); then the master runs ``scenarios/open_loop_turbulence.toml``
(kite + winch + Dryden, open-loop voltages) and plots it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from orchestrator.kite.fmus import ensure_fmus

FEET = 0.3048  # [m]


def dryden_sigmas(
    intensity_factor: float, wind_nominal: float, altitude: float
) -> tuple[float, float]:
    """MIL-F-8785C low-altitude intensities (σ_u = σ_v, σ_w) [m/s], eq. (12)."""
    h_ft = altitude / FEET
    sigma_w = intensity_factor * wind_nominal
    return sigma_w / (0.177 + 0.000823 * h_ft) ** 0.4, sigma_w


def run_unit_demo(out_dir: Path, plot: bool = True) -> dict[str, dict[str, float]]:
    """Run the three FMUs one by one; print and return a summary.

    Parameters
    ----------
    out_dir : Path
        Folder for the PNG plots (created).
    plot : bool
        Write one PNG per unit.

    Returns
    -------
    dict
        Per unit, the summary figures printed.
    """
    paths = ensure_fmus()
    out_dir.mkdir(parents=True, exist_ok=True)
    summary: dict[str, dict[str, float]] = {}

    winch = simulate_fmu(
        str(paths["WinchMotor"]),
        start_values={"speed_start": -6.0, "tension": 600.0, "u_e": 90.0},  # T = k_m u_e / r_d
        stop_time=10.0,
        output_interval=0.01,
        output=["tether_length", "reel_speed", "power_electric"],
    )
    summary["WinchMotor"] = {
        "tether_length_end_m": float(winch["tether_length"][-1]),
        "reel_speed_end_mps": float(winch["reel_speed"][-1]),
        "power_electric_end_W": float(winch["power_electric"][-1]),
    }

    kite = simulate_fmu(
        str(paths["KitePlant"]),
        stop_time=10.0,
        output_interval=0.01,
        output=["theta", "alpha", "tension", "airspeed", "x", "z"],
    )
    summary["KitePlant"] = {
        "theta_end_deg": math.degrees(float(kite["theta"][-1])),
        "alpha_end_deg": math.degrees(float(kite["alpha"][-1])),
        "tension_end_N": float(kite["tension"][-1]),
        "airspeed_end_mps": float(kite["airspeed"][-1]),
    }

    altitude, mu, wind = 171.0, 0.1, 10.0
    dryden = simulate_fmu(
        str(paths["DrydenWind"]),
        start_values={"intensity_factor": mu, "wind_nominal": wind, "altitude": altitude},
        stop_time=600.0,
        output_interval=0.01,
        output=["turbulence_x", "turbulence_y", "turbulence_z", "turbulence_norm"],
    )
    sigma_u, sigma_w = dryden_sigmas(mu, wind, altitude)
    summary["DrydenWind"] = {
        "std_u_mps": float(np.std(dryden["turbulence_x"])),
        "sigma_u_mps": sigma_u,
        "std_v_mps": float(np.std(dryden["turbulence_y"])),
        "std_w_mps": float(np.std(dryden["turbulence_z"])),
        "sigma_w_mps": sigma_w,
        "max_norm_mps": float(np.max(dryden["turbulence_norm"])),
    }

    from orchestrator.cli.plots import plot_run
    from orchestrator.cosim.master import run
    from orchestrator.paths import REPO_ROOT

    scenario_path = REPO_ROOT / "scenarios" / "open_loop_turbulence.toml"
    result = run(scenario_path, progress=False)
    result.write(out_dir / "open_loop_turbulence")
    if plot:
        plot_run(result, out_dir / "open_loop_turbulence", name="open_loop_turbulence")
    ends = result.end_values
    summary["master: open_loop_turbulence"] = {
        "end_time_s": result.end_time,
        "theta_end_deg": math.degrees(ends["kite.theta"]),
        "tether_length_end_m": ends["winch.tether_length"],
        "tension_min_N": float(result.data["kite.tension"].min()),
        "turbulence_max_mps": float(result.data["wind.turbulence_norm"].max()),
        "wall_time_s": result.metadata["wall_time_s"],
    }
    print(f"open_loop_turbulence: {result.status} ({result.reason})")

    for unit, figures in summary.items():
        print(unit)
        for key, value in figures.items():
            print(f"  {key:24s} {value:12.4f}")

    if plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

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
        fig.savefig(out_dir / "units.png", dpi=110)
        plt.close(fig)
        print(f"plots: {out_dir / 'units.png'}")
    return summary

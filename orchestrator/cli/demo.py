"""``kitecosim demo``: run each plant FMU alone, then the coupled plant, and summarise.

A quick end-to-end check that the FMUs build, load and behave: the winch reels
in at constant tension and voltage, the kite is released at θ = 70° on a fixed
tether, the Dryden unit produces ten minutes of turbulence whose spread is
compared with eq. (12); then the master runs ``scenarios/open_loop_turbulence.toml``
(kite + winch + Dryden, open-loop voltages) and plots it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy and fmpy load when the demo runs, not at every start
    import numpy as np

FEET = 0.3048  # [m]
#: the Dryden unit's run: altitude [m], intensity factor μ [-], nominal wind [m/s]
DRYDEN_ALTITUDE, DRYDEN_MU, DRYDEN_WIND = 171.0, 0.1, 10.0


def dryden_sigmas(
    intensity_factor: float, wind_nominal: float, altitude: float
) -> tuple[float, float]:
    """MIL-F-8785C low-altitude intensities (σ_u = σ_v, σ_w) [m/s], eq. (12)."""
    h_ft = altitude / FEET
    sigma_w = intensity_factor * wind_nominal
    return sigma_w / (0.177 + 0.000823 * h_ft) ** 0.4, sigma_w


def run_unit_demo(out_dir: Path, plot: bool = True) -> dict[str, dict[str, float]]:
    """Run the three FMUs one by one, then the coupled plant; print and return a summary.

    Parameters
    ----------
    out_dir : Path
        Folder for the results and PNG plots (created).
    plot : bool
        Write the plots (the units alone, the coupled plant).

    Returns
    -------
    dict
        Per unit, the summary figures printed.
    """
    from orchestrator.dive.block_fmus import ensure_fmus

    paths = ensure_fmus()
    out_dir.mkdir(parents=True, exist_ok=True)
    winch, winch_figures = _winch_alone(paths["WinchMotor"])
    kite, kite_figures = _kite_alone(paths["KitePlant"])
    dryden, dryden_figures = _dryden_alone(paths["DrydenWind"])
    summary = {
        "WinchMotor": winch_figures,
        "KitePlant": kite_figures,
        "DrydenWind": dryden_figures,
        "master: open_loop_turbulence": _open_loop_plant(out_dir, plot),
    }
    for unit, figures in summary.items():
        print(unit)
        for key, value in figures.items():
            print(f"  {key:24s} {value:12.4f}")
    if plot:
        from orchestrator.cli.plots.run import plot_units

        path = plot_units(winch, kite, dryden, out_dir / "units.png")
        print(f"plots: {path}")
    return summary


def _winch_alone(fmu: Path) -> tuple[np.ndarray, dict[str, float]]:
    """Reel in at constant tension and voltage for 10 s: the trace and its end values."""
    from fmpy import simulate_fmu

    winch = simulate_fmu(
        str(fmu),
        start_values={"speed_start": -6.0, "tension": 600.0, "u_e": 90.0},  # T = k_m u_e / r_d
        stop_time=10.0,
        output_interval=0.01,
        output=["tether_length", "reel_speed", "power_electric"],
    )
    return winch, {
        "tether_length_end_m": float(winch["tether_length"][-1]),
        "reel_speed_end_mps": float(winch["reel_speed"][-1]),
        "power_electric_end_W": float(winch["power_electric"][-1]),
    }


def _kite_alone(fmu: Path) -> tuple[np.ndarray, dict[str, float]]:
    """The kite released on its fixed tether for 10 s: the trace and its end values."""
    from fmpy import simulate_fmu

    kite = simulate_fmu(
        str(fmu),
        stop_time=10.0,
        output_interval=0.01,
        output=["theta", "alpha", "tension", "airspeed", "x", "z"],
    )
    return kite, {
        "theta_end_deg": math.degrees(float(kite["theta"][-1])),
        "alpha_end_deg": math.degrees(float(kite["alpha"][-1])),
        "tension_end_N": float(kite["tension"][-1]),
        "airspeed_end_mps": float(kite["airspeed"][-1]),
    }


def _dryden_alone(fmu: Path) -> tuple[np.ndarray, dict[str, float]]:
    """Ten minutes of turbulence: the trace, its spread and eq. (12)'s intensities."""
    import numpy as np
    from fmpy import simulate_fmu

    dryden = simulate_fmu(
        str(fmu),
        start_values={
            "intensity_factor": DRYDEN_MU,
            "wind_nominal": DRYDEN_WIND,
            "altitude": DRYDEN_ALTITUDE,
        },
        stop_time=600.0,
        output_interval=0.01,
        output=["turbulence_x", "turbulence_y", "turbulence_z", "turbulence_norm"],
    )
    sigma_u, sigma_w = dryden_sigmas(DRYDEN_MU, DRYDEN_WIND, DRYDEN_ALTITUDE)
    return dryden, {
        "std_u_mps": float(np.std(dryden["turbulence_x"])),
        "sigma_u_mps": sigma_u,
        "std_v_mps": float(np.std(dryden["turbulence_y"])),
        "std_w_mps": float(np.std(dryden["turbulence_z"])),
        "sigma_w_mps": sigma_w,
        "max_norm_mps": float(np.max(dryden["turbulence_norm"])),
    }


def _open_loop_plant(out_dir: Path, plot: bool) -> dict[str, float]:
    """Run ``scenarios/open_loop_turbulence.toml`` into ``out_dir``: its summary figures."""
    from orchestrator.cosim.master import run
    from orchestrator.paths import REPO_ROOT

    scenario_path = REPO_ROOT / "scenarios" / "open_loop_turbulence.toml"
    result = run(scenario_path, progress=False)
    result.write(out_dir / "open_loop_turbulence")
    if plot:
        from orchestrator.cli.plots.run import plot_run

        plot_run(result, out_dir / "open_loop_turbulence", name="open_loop_turbulence")
    ends = result.end_values
    print(f"open_loop_turbulence: {result.status} ({result.reason})")
    return {
        "end_time_s": result.end_time,
        "theta_end_deg": math.degrees(ends["kite.theta"]),
        "tether_length_end_m": ends["winch.tether_length"],
        "tension_min_N": float(result.data["kite.tension"].min()),
        "turbulence_max_mps": float(result.data["wind.turbulence_norm"].max()),
        "wall_time_s": result.metadata["wall_time_s"],
    }


def _cmd_demo(args: argparse.Namespace) -> int:
    run_unit_demo(Path(args.out), plot=not args.no_plot)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the verb ``demo`` to ``sub``."""
    p = sub.add_parser("demo", help="run each plant unit alone; print a summary, write plots")
    p.add_argument("--out", default="results/demo", help="output folder (default results/demo)")
    p.add_argument("--no-plot", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=_cmd_demo)

"""The closed-loop dive maneuver: scenario builder and per-run metrics.

A dive starts on its reference at θ̄ (θ̇ = θ̇_ref(θ̄), ṙ = ṙ_ref(θ̄), α0 holding θ̈ = 0)
on r̄ = 500 m and ends when Δr = 100 m are reeled in (``completed``), or earlier by
a stop condition of eq. (13): α ≤ α∘ (``collapsed``), T ≤ 0 (``slack``), θ ≥ 90°
(``ground``). The cycle power follows eq. (7) with the traction phase of the paper
(E_t = P̃_t·Δt_t = 750 kJ, Δt_t = 50 s) and the electric energy the winch draws.
"""

from __future__ import annotations

import math

import numpy as np

from orchestrator.constants import DEG
from orchestrator.cosim.scenario import Scenario, parse_scenario
from orchestrator.dive.control import Reference, quasi_steady_alpha0
from orchestrator.kite.aero.polar import DEFAULT_POLAR
from orchestrator.paths import REPO_ROOT

SYSTEM = REPO_ROOT / "systems" / "kite_plant"
TRACTION_ENERGY = 750e3  # [J] P̃_t·Δt_t = 15 kW · 50 s
TRACTION_TIME = 50.0  # [s] Δr_a / ṙ_a,p = 100 m / 2 m/s
TETHER_START = 500.0  # [m]
TETHER_END = 400.0  # [m]

RECORD = [
    "kite.theta",
    "kite.dtheta",
    "kite.alpha",
    "kite.alpha0",
    "kite.airspeed",
    "kite.tension",
    "kite.x",
    "kite.z",
    "winch.tether_length",
    "winch.reel_speed",
    "winch.power_electric",
    "wind.turbulence_x",
    "wind.turbulence_y",
    "wind.turbulence_z",
    "wind.turbulence_norm",
    "reference.dtheta_ref",
    "reference.dr_ref",
    "controller.u_alpha",
    "controller.u_e",
    "controller.dtheta_error",
    "controller.dr_error",
    "controller.guard",
    "monitor.sigma",
]


def dive_scenario_dict(
    reference: Reference,
    alpha_crit: float,
    intensity_factor: float = 0.0,
    seed: int = 0,
    step: float = 0.01,
    stop_time: float = 200.0,
    controller: dict[str, float] | None = None,
) -> dict:
    """The dive as a scenario document (the TOML structure, SI except *_deg keys)."""
    alpha0 = quasi_steady_alpha0(reference, TETHER_START)
    dtheta0, _, dr0, _ = reference.evaluate(reference.theta_start)
    paper = {
        "gamma_theta_degps": reference.gamma_theta / DEG,
        "mu_theta_per_s": reference.mu_theta,
        "gamma_r_mps": reference.gamma_r,
        "mu_r_mps_per_deg": reference.mu_r * DEG,
        "theta_start_deg": reference.theta_start / DEG,
        "reel_speed_scale": reference.reel_speed_scale,
    }
    links = [("kite.theta", "reference.theta")]
    for var in ("theta", "dtheta", "alpha0"):
        links.append((f"kite.{var}", f"controller.{var}"))
    links += [
        ("winch.tether_length", "controller.tether_length"),
        ("winch.reel_speed", "controller.reel_speed"),
    ]
    links += [(f"wind.wind_{c}", f"controller.wind_{c}") for c in "xyz"]
    links += [
        (f"reference.{v}", f"controller.{v}")
        for v in ("dtheta_ref", "dtheta_ref_slope", "dr_ref", "dr_ref_slope")
    ]
    links += [
        ("controller.u_alpha", "kite.u_alpha"),
        ("controller.u_e", "winch.u_e"),
        ("kite.alpha", "monitor.alpha"),
        ("kite.airspeed", "monitor.airspeed"),
    ]
    return {
        "name": "dive",
        "system": str(SYSTEM),
        # no step retries: what a unit rejects in a dive (alpha beyond the polar, an empty
        # drum) is a domain failure that halving the step cannot cure, and saving every
        # unit's state at every step costs 12 % of the run
        "run": {"stop_time": stop_time, "step": step, "seed": seed, "max_step_retries": 0},
        "units": {
            "kite": {
                "parameters": {
                    "theta_start": reference.theta_start,
                    "dtheta_start": dtheta0,
                    "alpha0_start": alpha0,
                    "tether_length": TETHER_START,
                }
            },
            "winch": {"parameters": {"length_start": TETHER_START, "speed_start": dr0}},
            # the turbulence filters start at rest, as the paper's Simulink filters do:
            # the kite starts in the steady flight its alpha0 was computed for, and the
            # gusts build up over L/V (a stationary draw at t = 0 would end many runs at
            # t = 0, before the controller acts)
            "wind": {"parameters": {"intensity_factor": intensity_factor, "initial_state": 1}},
        },
        "python_units": {
            "reference": {
                "class": "orchestrator.dive.control:DiveReference",
                "options": paper,
            },
            "controller": {
                "class": "orchestrator.dive.control:TrackingController",
                # the polar named, so that a run folder carries its copy (orchestrator.cosim.bundle)
                "options": {"polar_file": str(DEFAULT_POLAR), **(controller or {})},
            },
            "monitor": {
                "class": "orchestrator.dive.control:RobustnessMonitor",
                "options": {"alpha_crit_deg": alpha_crit / DEG},
            },
        },
        "connections": [{"from": a, "to": b} for a, b in links],
        "stop": [
            {"signal": "kite.alpha", "below": alpha_crit, "status": "collapsed"},
            {"signal": "kite.tension", "below": 0.0, "status": "slack"},
            {"signal": "kite.theta", "above": math.pi / 2, "status": "ground"},
            {"signal": "winch.tether_length", "below": TETHER_END, "status": "completed"},
        ],
        "record": {"signals": list(RECORD)},  # a copy: callers may edit the document
    }


def dive_scenario(reference: Reference, alpha_crit: float, **kwargs: object) -> Scenario:
    """:func:`dive_scenario_dict`, parsed and checked."""
    return parse_scenario(dive_scenario_dict(reference, alpha_crit, **kwargs))  # type: ignore[arg-type]


def dive_metrics(result: object) -> dict[str, float]:
    """Per-run figures of a dive: P_cyc, Δt_p, θ̲, σ_min, T_min, tracking errors, ‖W_t‖max."""
    d = result.data  # type: ignore[attr-defined]
    t = d["time"].to_numpy()
    power = d["winch.power_electric"].to_numpy()
    energy = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
    duration = float(t[-1] - t[0])
    return {
        "P_cyc_kW": (TRACTION_ENERGY + energy) / (TRACTION_TIME + duration) / 1e3,
        "dt_p_s": duration,
        "theta_end_deg": math.degrees(float(d["kite.theta"].iloc[-1])),
        "sigma_min_deg": math.degrees(float(d["monitor.sigma"].min())),
        "tension_min_N": float(d["kite.tension"].min()),
        "alpha_min_deg": math.degrees(float(d["kite.alpha"].min())),
        "dtheta_error_max_degps": math.degrees(float(d["controller.dtheta_error"].abs().max())),
        "dr_error_max_mps": float(d["controller.dr_error"].abs().max()),
        "turbulence_max_mps": float(d["wind.turbulence_norm"].max()),
        "guard_fraction": float(d["controller.guard"].mean()),
    }

"""Plant states and what the estimator's sensors read there, with the true wind and α.

The measurements are computed by the controller-side model
(:func:`orchestrator.kite.model.force_balance`, the KitePlant FMU's physics in vector
form) with the project's polar: θ̈ = F_θ/(m r) and T = F_r − m r̈, as the plant FMU
reports them, at random dive-like states and in-plane winds.
"""

from __future__ import annotations

import math

import numpy as np

from orchestrator.constants import DEG
from orchestrator.dive.estimator import ESTIMATOR_INPUTS
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar
from orchestrator.kite.model import KiteParameters, force_balance

POLAR = read_polar(DEFAULT_POLAR)


def measured_states(
    rng: np.random.Generator,
    n: int,
    params: KiteParameters | None = None,
    alpha_range_deg: tuple[float, float] = (-2.0, 12.0),
    wind_range: tuple[float, float] = (4.0, 16.0),
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``n`` rows of the estimator's inputs (:data:`ESTIMATOR_INPUTS`) and the truth
    there (``wind_x``, ``wind_z``, ``alpha``, ``airspeed``), W_x in ``wind_range``
    [m/s] with W_z within ±3 m/s, W_y = 0, taut tether,
    W_eθ > 0 and the total α within ``alpha_range_deg``."""
    params = params or KiteParameters()
    rows: list[list[float]] = []
    truth: dict[str, list[float]] = {"wind_x": [], "wind_z": [], "alpha": [], "airspeed": []}
    lo, hi = (a * DEG for a in alpha_range_deg)
    while len(rows) < n:
        theta = rng.uniform(15.0, 89.0) * DEG
        dtheta = rng.uniform(-12.0, 2.0) * DEG
        r, dr, ddr = rng.uniform(380.0, 520.0), rng.uniform(-6.0, 0.5), rng.uniform(-1.0, 1.0)
        wind = (rng.uniform(*wind_range), 0.0, rng.uniform(-3.0, 3.0))
        alpha = rng.uniform(lo, hi)
        fb = force_balance(
            params, lambda a: (POLAR.cl(a), POLAR.cd(a)), theta, dtheta, r, dr, wind, alpha=alpha
        )
        tension = float(fb.f_r) - params.mass * ddr
        if not (fb.we_theta > 0.0 and tension > 0.0):
            continue
        values = {
            "theta": theta,
            "dtheta": dtheta,
            "ddtheta": float(fb.f_theta) / (params.mass * r),
            "tether_length": r,
            "reel_speed": dr,
            "reel_acceleration": ddr,
            "tension": tension,
            "alpha0": float(fb.alpha0),
        }
        rows.append([values[name] for name in ESTIMATOR_INPUTS])
        for key, value in zip(truth, (wind[0], wind[2], fb.alpha, fb.airspeed), strict=True):
            truth[key].append(float(value))
    assert all(math.isfinite(v) for row in rows for v in row)
    return np.array(rows), {k: np.array(v) for k, v in truth.items()}

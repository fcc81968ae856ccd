"""The dive reference the tests fly: an optimiser-like Ω for (α_crit, σ_ref) = (-2, 2) deg."""

from __future__ import annotations

# the four parameters of eq. (10) in the paper's units (deg/s, 1/s, m/s, m/s per deg)
OMEGA: dict[str, float] = {
    "gamma_theta_degps": -5.8,
    "mu_theta_per_s": 0.067,
    "gamma_r_mps": -0.1,
    "mu_r_mps_per_deg": -0.035,
}

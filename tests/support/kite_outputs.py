"""The KitePlant FMU's outputs of the force balance: compared with the Python reference
of eq. (1)-(3) (tests/fmus/test_kite_plant.py) and with the casadi model
(tests/kite/test_kite_model.py)."""

from __future__ import annotations

FORCE_BALANCE_OUTPUTS: tuple[str, ...] = (
    "alpha",
    "delta_alpha",
    "airspeed",
    "lift",
    "drag",
    "tension",
    "ddtheta",
    "cl",
    "cd",
    "mass_cable",
)

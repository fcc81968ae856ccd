"""The dive's blocks as defined once (orchestrator.dive.blocks): eq. (10), eq. (6), eq. (13)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from orchestrator.constants import DEG
from orchestrator.dive.blocks import (
    DIVE_STATUS,
    OUT_OF_POLAR,
    controller_block,
    default_polar_table,
    monitor_block,
)
from orchestrator.dive.control import Reference
from orchestrator.dive.scenarios import dive_stop_conditions

REFERENCE = Reference(
    gamma_theta=-2.0 * DEG, mu_theta=0.05, gamma_r=-3.0, mu_r=-4.0, reel_speed_scale=1.5
)


@pytest.mark.parametrize("theta_deg", [150.0, 75.0, 70.0, 65.0, 50.0, 20.0, 0.0, -10.0])
def test_reference_is_eq_10_with_its_bounds(theta_deg: float) -> None:
    theta = theta_deg * DEG
    r = REFERENCE
    span = r.theta_start - theta
    dtheta = r.gamma_theta + r.mu_theta * span
    dr = r.reel_speed_scale * (r.gamma_r + r.mu_r * span)
    expected_dtheta = min(dtheta, r.dtheta_max)
    expected_dr = min(max(dr, r.reel_speed_min), r.reel_speed_max)
    got = r.evaluate(theta)
    # the same operations in the same order: equal to the last bit
    assert got[0] == expected_dtheta
    assert got[1] == (0.0 if dtheta > r.dtheta_max else -r.mu_theta)
    assert got[2] == expected_dr
    assert got[3] == (0.0 if expected_dr != dr else -r.reel_speed_scale * r.mu_r)


def test_the_reference_covers_each_bound() -> None:
    # 150°: ṙ above its upper bound, 50°: below its lower bound, 0°: θ̇ above its cap
    values = [REFERENCE.evaluate(t * DEG) for t in (150.0, 50.0, 0.0)]
    assert values[2][0] == REFERENCE.dtheta_max
    assert {v[2] for v in values} >= {REFERENCE.reel_speed_max, REFERENCE.reel_speed_min}


def test_monitor_sigma_is_eq_6() -> None:
    block = monitor_block()
    p = block.default_parameters()
    alpha, airspeed = 5.0 * DEG, 23.0
    y = block.evaluate([alpha, airspeed, 1000.0, 1.2, 450.0], p)
    alpha_crit, wind_nominal = p[0], p[1]
    assert y[0] == pytest.approx(airspeed / wind_nominal * (alpha - alpha_crit), rel=1e-15)
    assert y[1] == 0.0


@pytest.mark.parametrize(
    ("alpha_deg", "tension", "theta_deg", "length", "label"),
    [
        (-3.0, -1.0, 95.0, 390.0, "collapsed"),  # all four hold: eq. (13)'s first wins
        (1.0, -1.0, 95.0, 390.0, "slack"),
        (1.0, 10.0, 95.0, 390.0, "ground"),
        (1.0, 10.0, 80.0, 390.0, "completed"),
        (1.0, 10.0, 80.0, 410.0, None),
    ],
)
def test_dive_status_follows_eq_13_in_order(
    alpha_deg: float, tension: float, theta_deg: float, length: float, label: str | None
) -> None:
    block = monitor_block()
    status = block.evaluate([alpha_deg * DEG, 20.0, tension, theta_deg * DEG, length])[1]
    assert DIVE_STATUS.get(int(status)) == label
    # the master's stop conditions on the status name the same label
    fired = [c["status"] for c in dive_stop_conditions() if status > c["above"]]
    assert (fired[0] if fired else None) == label


def test_controller_reports_alpha_beyond_its_polar() -> None:
    block = controller_block()
    knots = default_polar_table()[: default_polar_table().size // 5]
    # α0 one radian beyond the last knot puts the model's α = α0 + Δα beyond it too
    u = np.array([70 * DEG, 0.0, 500.0, -2.0, knots[-1] + 1.0, 10.0, 0.0, 0.0, 0.0, 0.0, -2.0, 0.0])
    y = block.evaluate(u)
    failure = block.failure(u, y)
    assert failure is not None and failure[0] == OUT_OF_POLAR
    alpha = y[block.outputs.index("alpha_model")]
    assert alpha > knots[-1]
    assert failure[1] == f"alpha_model = {alpha:.17g} rad is outside the controller's polar"


def test_controller_limits_are_flagged() -> None:
    block = controller_block()
    p = block.default_parameters()
    names = block.parameter_names
    # a tiny u_e range makes any reel-speed error saturate u_e
    p[names.index("u_e_min")], p[names.index("u_e_max")] = -1.0, 1.0
    u = np.array([70 * DEG, -1 * DEG, 500.0, -2.0, 0.05, 10.0, 0.0, 0.0, -1 * DEG, 0.0, -1.0, 0.0])
    y = block.evaluate(u, p)
    assert abs(y[1]) == 1.0
    assert y[block.outputs.index("limited")] == 1.0
    assert math.isfinite(y[0])

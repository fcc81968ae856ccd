"""θ-equilibria (Fig. 4) and quasi-steady maps (Fig. 5): orchestrator/kite/equilibria.py.

Checked against their definitions (F_θ = 0 at θ̇ = 0, eigenvalues of the
linearised θ-dynamics from finite differences) and against the behaviour the
paper describes in Section 3.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support.cli_process import run_cli

from orchestrator.constants import DEG
from orchestrator.kite.equilibria import (
    SADDLE,
    STABLE_FOCUS,
    STABLE_NODE,
    EquilibriaError,
    EquilibriumSet,
    find_equilibria,
    quasi_steady_map,
)
from orchestrator.kite.model import KiteModel
from orchestrator.kite.wind_profile import WindProfile


@pytest.fixture(scope="module")
def sets(model: KiteModel) -> dict[float, EquilibriumSet]:
    return {dr: find_equilibria(model, dr, theta_step=0.5 * DEG) for dr in (0.0, -2.0, -5.0, -7.0)}


def test_equilibria_solve_the_theta_balance(
    model: KiteModel, sets: dict[float, EquilibriumSet]
) -> None:
    for dr, es in sets.items():
        t = es.table
        assert len(t) > 100
        fb = model.numeric_balance(
            t.theta_deg.to_numpy() * DEG,
            0.0,
            500.0,
            dr,
            (10.0, 0.0, 0.0),
            alpha0=t.alpha0_deg.to_numpy() * DEG,
        )
        # bisection to 60 halvings of a 0.25 deg bracket: |ΔF_θ| << 1e-6 N
        assert np.max(np.abs(fb.f_theta)) < 1e-6
        assert np.allclose(np.asarray(fb.alpha) / DEG, t.alpha_deg, atol=1e-9)


def test_delta_alpha_is_theta_at_rest(sets: dict[float, EquilibriumSet]) -> None:
    """Section 3: for ṙ = 0, Δα̂ = θ̂."""
    t = sets[0.0].table
    assert np.allclose(t.delta_alpha_deg, t.theta_deg, atol=1e-10)


def test_stability_matches_finite_difference_eigenvalues(
    model: KiteModel, sets: dict[float, EquilibriumSet]
) -> None:
    """Eigenvalues of [[0, 1], [∂θ̈/∂θ, ∂θ̈/∂θ̇]] from central differences (h = 1e-6:
    error ~1e-10 of the exact casadi values) classify each point alike."""
    rng = np.random.default_rng(0)
    t = sets[-2.0].table
    for k in rng.choice(len(t), size=25, replace=False):
        row = t.iloc[k]
        th, a0 = row.theta_deg * DEG, row.alpha0_deg * DEG

        def ddtheta(theta: float, dtheta: float, a0: float = a0) -> float:
            fb = model.numeric_balance(theta, dtheta, 500.0, -2.0, (10.0, 0.0, 0.0), alpha0=a0)
            return float(fb.f_theta) / (model.params.mass * 500.0)

        h = 1e-6
        a = (ddtheta(th + h, 0.0) - ddtheta(th - h, 0.0)) / (2 * h)
        b = (ddtheta(th, h) - ddtheta(th, -h)) / (2 * h)
        assert row.a_per_s2 == pytest.approx(a, rel=1e-5, abs=1e-7)
        assert row.b_per_s == pytest.approx(b, rel=1e-5, abs=1e-7)
        eig = np.linalg.eigvals(np.array([[0.0, 1.0], [a, b]]))
        got = sorted(
            [complex(row.eig1_re, row.eig1_im), complex(row.eig2_re, row.eig2_im)],
            key=lambda z: (z.real, z.imag),
        )
        want = sorted(eig, key=lambda z: (z.real, z.imag))
        for g, w in zip(got, want, strict=True):
            assert abs(g - w) < 1e-5 * max(1.0, abs(w))
        if a > 1e-6:
            assert row.stability == SADDLE
        elif a < -1e-6 and b < 0:
            assert row.stability in (STABLE_NODE, STABLE_FOCUS)


def test_msns_reaches_ninety_degrees_and_is_stable(sets: dict[float, EquilibriumSet]) -> None:
    for es in sets.values():
        m = es.msns
        assert m.theta_deg.max() > 89.0
        assert (m.stability == STABLE_NODE).all()
        assert (m.a_per_s2 < 0).all() and (m.b_per_s < 0).all()
        # attached flow near zero lift: small angles of attack at 90 deg
        assert -8.0 < m.alpha_deg.iloc[-1] < 2.0


def test_paper_section_3_trends(sets: dict[float, EquilibriumSet]) -> None:
    """ṙ = 0: along the MSNS α̂, σ and T̂ grow as θ̂ approaches the zenith; there
    are two α̂0 for small equilibria (the fold) a little above θ† > 0.
    ṙ < 0: θ† crosses the zenith and moves upwind with faster reel-in; for ṙ
    "negative enough" α̂, σ and T̂ fall near θ† (with the calibrated polar this
    sets in between −4.5 and −5 m/s, docs/equilibria.md; checked at −5 and −7)."""
    e0, e2, e5, e7 = sets[0.0], sets[-2.0], sets[-5.0], sets[-7.0]
    m0 = e0.msns
    assert m0.alpha_deg.iloc[0] > m0.alpha_deg.iloc[-1]
    assert m0.sigma_deg.iloc[0] > m0.sigma_deg.iloc[-1]
    assert m0.tension_N.iloc[0] > m0.tension_N.iloc[-1]
    assert 0.0 < e0.theta_edge / DEG < 12.0
    near = e0.table[(e0.table.theta_deg > e0.theta_edge / DEG) & (e0.table.theta_deg < 10.0)]
    assert near.groupby("theta_deg").size().max() >= 2  # two α̂0 there
    assert e7.theta_edge < e5.theta_edge < e2.theta_edge < 0.0 < e0.theta_edge
    for es in (e5, e7):
        m = es.msns
        assert m.sigma_deg.iloc[0] < m.sigma_deg.max() - 0.5
        assert m.tension_N.iloc[0] < 0.0 < m.tension_N.max()
    m7 = e7.msns
    assert m7.tension_N.iloc[0] < 0.0 < m7.tension_N.max()  # eq. (5) violated at the edge
    assert m7.alpha_deg.iloc[0] < m7.alpha_deg.max()
    # at -2 m/s the paper's "maintain the trend to increase" toward θ†
    m2 = e2.msns
    assert m2.sigma_deg.iloc[0] == pytest.approx(m2.sigma_deg.max())


def test_edge_is_where_the_main_branch_stops_being_stable(
    model: KiteModel, sets: dict[float, EquilibriumSet]
) -> None:
    es = sets[-2.0]
    main = es.table[es.table.main_branch]
    assert main.theta_deg.min() * DEG >= es.theta_edge - 1e-9
    assert main.theta_deg.min() * DEG - es.theta_edge < 0.5 * DEG + 1e-9


def test_maps_tension_and_sigma_grow_with_faster_pitch(model: KiteModel) -> None:
    """Fig. 5 / Section 3: a more negative θ̇ raises σ, at the price of a higher T."""
    frame = quasi_steady_map(
        model, [-1.0 * DEG, -3.0 * DEG], [-4.0], theta_values=np.radians([60.0, 40.0, 20.0])
    )
    slow = frame[frame.dtheta_degps == -1.0].reset_index()
    fast = frame[frame.dtheta_degps == -3.0].reset_index()
    assert (fast.sigma_deg > slow.sigma_deg).all()
    assert (fast.tension_N > slow.tension_N).all()
    fb = model.numeric_balance(
        fast.theta_deg * DEG, -3.0 * DEG, 500.0, -4.0, (10.0, 0, 0), alpha=fast.alpha_deg * DEG
    )
    assert np.max(np.abs(fb.f_theta)) < 1e-8


def test_bad_arguments_are_named(model: KiteModel) -> None:
    with pytest.raises(EquilibriaError, match="tether_length"):
        find_equilibria(model, 0.0, tether_length=-1.0)
    with pytest.raises(EquilibriaError, match="reel_speed"):
        find_equilibria(model, math.nan)


def test_cli_equilibria_and_maps_write_their_files(tmp_path: Path) -> None:
    out = run_cli(
        "equilibria",
        "--reel-speed",
        "0",
        "-2",
        "-5",
        "--theta-step-deg",
        "0.5",
        "--out",
        str(tmp_path / "eq"),
    )
    assert out.returncode == 0, out.stderr
    for name in ("equilibria.csv", "window_edge.csv", "equilibria.png", "summary.md"):
        assert (tmp_path / "eq" / name).stat().st_size > 0
    edges = pd.read_csv(tmp_path / "eq" / "window_edge.csv")
    assert list(edges.reel_speed_mps) == [0.0, -2.0, -5.0]
    assert "theta_dagger" in out.stdout
    out = run_cli(
        "maps", "--reel-speed", "-3", "--dtheta-degps", "0", "-2", "--out", str(tmp_path / "maps")
    )
    assert out.returncode == 0, out.stderr
    frame = pd.read_csv(tmp_path / "maps" / "maps.csv")
    assert set(frame.dtheta_degps) == {0.0, -2.0}
    assert (tmp_path / "maps" / "maps.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["equilibria", "--reel-speed", "nan"], "--reel-speed"),
        (["equilibria", "--tether-length", "0"], "--tether-length"),
        (["equilibria", "--theta-step-deg", "9"], "--theta-step-deg"),
        (["maps", "--dtheta-degps", "inf"], "--dtheta-degps"),
        (["maps", "--wind-speed", "-1"], "--wind-speed"),
    ],
)
def test_cli_bad_options_name_the_option(args: list[str], option: str, tmp_path: Path) -> None:
    out = run_cli(*args, "--out", str(tmp_path))
    assert out.returncode == 2
    assert option in out.stderr.strip().splitlines()[-1]


# ---- under a wind profile W_n(z) ---------------------------------------------------


def test_flat_power_law_gives_the_constant_wind_bit_for_bit(model: KiteModel) -> None:
    flat = WindProfile(10.0, "power", exponent=0.0)  # (z/z_ref)**0 == 1.0 exactly
    a = find_equilibria(model, -2.0, theta_step=1.0 * DEG)
    b = find_equilibria(model, -2.0, theta_step=1.0 * DEG, wind=flat)
    pd.testing.assert_frame_equal(a.table, b.table, check_exact=True)
    assert a.theta_edge == b.theta_edge
    m_a = quasi_steady_map(model, [-2 * DEG], [-3.0])
    m_b = quasi_steady_map(model, [-2 * DEG], [-3.0], wind=flat)
    pd.testing.assert_frame_equal(m_a, m_b, check_exact=True)


def test_equilibria_under_shear_balance_with_the_wind_at_their_height(model: KiteModel) -> None:
    log = WindProfile(kind="log").scaled_to(171.0, 10.0)
    es = find_equilibria(model, -2.0, theta_step=1.0 * DEG, wind=log)
    t = es.table
    theta = t["theta_deg"].to_numpy() * DEG
    w_n = log.speed(500.0 * np.cos(theta))
    fb = model.numeric_balance(
        theta, 0.0, 500.0, -2.0, (w_n, 0.0, 0.0), alpha=t["alpha_deg"].to_numpy() * DEG
    )
    # bisection to 60 halvings of a knot interval: F_θ = 0 to rounding of forces ~1e3 N
    assert np.max(np.abs(fb.f_theta)) < 1e-6
    sigma = t["airspeed_mps"] / w_n * (t["alpha_deg"] - es.alpha_crit / DEG)
    np.testing.assert_allclose(t["sigma_deg"], sigma, rtol=1e-12)  # σ divides by W_n(z)


def test_map_under_shear_equals_the_constant_map_where_the_profile_is_its_reference(
    model: KiteModel,
) -> None:
    """At r cos θ = z_ref the log profile's W_n is W_ref: the same row as a constant W_ref."""
    log = WindProfile(7.0, "log", reference_height=100.0, roughness_length=0.1)
    theta = np.array([math.acos(100.0 / 500.0)])
    sheared = quasi_steady_map(model, [-2 * DEG], [-3.0], wind=log, theta_values=theta)
    flat = quasi_steady_map(model, [-2 * DEG], [-3.0], wind=7.0, theta_values=theta)
    # 500 cos(acos(0.2)) is 100 to an ulp: W_n to 1e-15, the map to 1e-12 (the root solve)
    pd.testing.assert_frame_equal(sheared, flat, check_exact=False, rtol=1e-12)

"""The offline reference optimiser (orchestrator/dive/optimizer/, eq. 7-11).

The optimum is checked against things it does not use itself: the numpy slot
model with its own root finder (re-evaluation), a grid over Ω (nothing feasible
better by more than 0.5 %), the definitions of eq. (9)-(11) written out here,
and the box and along-trajectory bounds.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from support.cli_process import run_cli

from orchestrator.constants import DEG
from orchestrator.dive.optimizer import (
    JSON_KEYS,
    ROW_KEYS,
    InfeasibleError,
    OptimizerError,
    OptimizerResult,
    PassivePhaseSpec,
    SlotOptimizer,
    coarse_grid,
    evaluate_slots,
    get_optimizer,
    optimize,
)
from orchestrator.kite.wind_profile import WindProfile


@pytest.fixture(scope="module")
def opt() -> SlotOptimizer:
    return get_optimizer()


@pytest.fixture(scope="module")
def row_m2_s6(opt: SlotOptimizer) -> OptimizerResult:
    return opt.optimize(-2 * DEG, 6 * DEG)


@pytest.fixture(scope="module")
def row_m3_s2(opt: SlotOptimizer) -> OptimizerResult:
    return opt.optimize(-3 * DEG, 2 * DEG)


def test_result_reevaluates_with_the_slot_model(
    opt: SlotOptimizer, row_m2_s6: OptimizerResult, row_m3_s2: OptimizerResult
) -> None:
    """The returned Ω, evaluated again by the numpy slot model, gives the same
    P_cyc and σ_min (same model, same Ω: only root-finding rounding differs)."""
    for res in (row_m2_s6, row_m3_s2):
        assert res.feasible
        ev = evaluate_slots(opt.model, opt.spec, res.omega, res.alpha_crit)
        assert float(ev.p_cyc[0]) == pytest.approx(res.p_cyc, rel=1e-12)
        assert float(ev.sigma_min[0]) == pytest.approx(res.sigma_min, abs=1e-12)
        assert res.sigma_min >= res.sigma_ref - 1e-6 * DEG
        assert int(ev.n_slots[0]) == res.n_slots


def test_slot_model_follows_eq_9_to_11(opt: SlotOptimizer, row_m2_s6: OptimizerResult) -> None:
    """Written out: slot starts, durations with |θ̇|, r recursion, the partial
    last slot that ends exactly at r̲ = r̄ − Δr, θ̲, P_cyc with E/η (note 3)."""
    res, spec = row_m2_s6, opt.spec
    ev, n = res.slots, res.n_slots
    theta = spec.theta_start - spec.slot_width * np.arange(n)
    assert np.allclose(ev.theta[0, :n], theta, atol=1e-15)
    dth = res.gamma_theta + res.mu_theta * (spec.theta_start - theta)
    dr = res.gamma_r + res.mu_r * (spec.theta_start - theta)
    assert np.allclose(ev.dtheta[0, :n], dth, rtol=1e-14)
    assert np.allclose(ev.dr[0, :n], dr, rtol=1e-14)
    full = spec.slot_width / np.abs(dth)
    r = spec.tether_start + np.concatenate([[0.0], np.cumsum(dr * full)[:-1]])
    assert np.allclose(ev.r[0, :n], r, rtol=1e-13)
    # eq. (9): every slot but the last is full; the last ends at r̲ exactly
    assert np.all(r[:-1] + dr[:-1] * full[:-1] > spec.tether_end)
    assert not r[-1] + dr[-1] * full[-1] > spec.tether_end
    dt = np.append(full[:-1], (spec.tether_end - r[-1]) / dr[-1])
    assert np.allclose(ev.dt[0, :n], dt, rtol=1e-13)
    assert np.sum(dr * dt) == pytest.approx(-spec.reel_in_length, rel=1e-12)
    assert res.dt_p == pytest.approx(dt.sum(), rel=1e-13)
    assert res.theta_end == pytest.approx(theta[-1] - abs(dth[-1]) * dt[-1], abs=1e-13)
    energy = np.sum(ev.tension[0, :n] * dr * dt) / spec.efficiency
    p_cyc = (spec.traction_energy + energy) / (spec.traction_duration + dt.sum())
    assert res.p_cyc == pytest.approx(p_cyc, rel=1e-12)
    assert 0.0 < res.p_cyc < spec.traction_power_mean


def test_slot_angles_are_quasi_steady(opt: SlotOptimizer, row_m2_s6: OptimizerResult) -> None:
    """α[i] holds θ̈ = 0 (F_θ = 0), T[i] is the radial balance, σ is eq. (6)."""
    res = row_m2_s6
    n, ev = res.n_slots, res.slots
    fb = opt.model.numeric_balance(
        ev.theta[0, :n],
        ev.dtheta[0, :n],
        ev.r[0, :n],
        ev.dr[0, :n],
        (10.0, 0.0, 0.0),
        alpha=ev.alpha[0, :n],
    )
    assert np.max(np.abs(fb.f_theta)) < 1e-8  # N, of forces ~1e3 N
    assert np.allclose(fb.f_r, ev.tension[0, :n], rtol=1e-12)
    sigma = fb.airspeed / 10.0 * (ev.alpha[0, :n] - res.alpha_crit)
    assert np.allclose(sigma, ev.sigma[0, :n], atol=1e-14)


def test_bounds_hold_along_the_trajectory(
    opt: SlotOptimizer, row_m2_s6: OptimizerResult, row_m3_s2: OptimizerResult
) -> None:
    """Ω in the paper's box; ṙ ∈ [−6, −0.1] m/s and θ̇ ≤ −0.1 deg/s in every slot (note 4)."""
    spec = opt.spec
    for res in (row_m2_s6, row_m3_s2):
        om = np.array(res.omega)
        assert np.all(om >= spec.lower_bounds) and np.all(om <= spec.upper_bounds)
        n = res.n_slots
        assert np.all(res.slots.dr[0, :n] >= -6.0 - 1e-9)
        assert np.all(res.slots.dr[0, :n] <= -0.1 + 1e-9)
        assert np.all(res.slots.dtheta[0, :n] <= -0.1 * DEG + 1e-12)


def test_no_feasible_grid_point_is_better(opt: SlotOptimizer, row_m2_s6: OptimizerResult) -> None:
    """Global check: a grid over the whole Ω box (twice as dense per axis as the
    optimiser's own coarse pass: 46 080 points) has no feasible point better
    than the optimum by more than 0.5 %."""
    res = row_m2_s6
    grid = coarse_grid(opt.spec, density=2)
    best = -np.inf
    for chunk in np.array_split(grid, 8):
        ev = evaluate_slots(opt.model, opt.spec, chunk, res.alpha_crit)
        ok = ev.feasible(res.sigma_ref, opt.spec)
        if np.any(ok):
            best = max(best, float(np.max(ev.p_cyc[ok])))
    assert best > 0.0  # the grid does contain feasible points
    assert best <= res.p_cyc * 1.005


def test_local_perturbations_are_not_better(opt: SlotOptimizer, row_m3_s2: OptimizerResult) -> None:
    """Random small moves of Ω inside the box: none feasible and better (a KKT
    point of the slot NLP, not a stalled iterate)."""
    res = row_m3_s2
    rng = np.random.default_rng(11)
    span = opt.spec.upper_bounds - opt.spec.lower_bounds
    moves = np.array(res.omega) + rng.normal(size=(400, 4)) * span * 2e-3
    moves = np.clip(moves, opt.spec.lower_bounds, opt.spec.upper_bounds)
    ev = evaluate_slots(opt.model, opt.spec, moves, res.alpha_crit)
    ok = ev.feasible(res.sigma_ref, opt.spec)
    assert not np.any(ev.p_cyc[ok] > res.p_cyc * (1 + 1e-7))


def test_infeasible_sigma_ref_reports_the_best_sigma(opt: SlotOptimizer) -> None:
    with pytest.raises(InfeasibleError) as info:
        opt.optimize(-2 * DEG, 30 * DEG)
    err = info.value
    assert err.sigma_ref == pytest.approx(30 * DEG)
    assert math.isfinite(err.best_sigma) and err.best_sigma < 30 * DEG
    assert err.best is not None and not err.best.feasible
    assert err.best.sigma_min == pytest.approx(err.best_sigma, abs=1e-12)
    assert "infeasible" in str(err) and "best sigma reachable" in str(err)
    # the best σ is at least what the grid reaches, and a σ_ref just below it is feasible
    ev = evaluate_slots(opt.model, opt.spec, coarse_grid(opt.spec), -2 * DEG)
    ok = ev.ended & ev.has_root & ev.rates_ok
    assert err.best_sigma >= float(np.max(ev.sigma_min[ok])) - 1e-9
    below = opt.optimize(-2 * DEG, err.best_sigma - 0.05 * DEG)
    assert below.feasible


def test_json_dict_has_exactly_the_issue_keys(row_m2_s6: OptimizerResult) -> None:
    d = row_m2_s6.to_json_dict()
    assert tuple(d) == JSON_KEYS
    assert d["P_cyc_kW"] == pytest.approx(row_m2_s6.p_cyc / 1e3)
    assert d["mu_r_mps_per_deg"] == pytest.approx(row_m2_s6.mu_r * DEG)
    assert d["theta_end_deg"] == pytest.approx(row_m2_s6.theta_end / DEG)
    json.dumps(d)


def test_efficiency_mode_multiply_is_eq_11_as_printed() -> None:
    """η multiplying the (negative) passive energy spends less: higher P_cyc."""
    spec = PassivePhaseSpec(efficiency_mode="multiply")
    divide = optimize(-3 * DEG, 4 * DEG)
    multiply = optimize(-3 * DEG, 4 * DEG, spec=spec)
    assert multiply.p_cyc > divide.p_cyc
    assert spec.energy_factor == pytest.approx(0.8)
    assert PassivePhaseSpec().energy_factor == pytest.approx(1.25)


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"efficiency": 1.5}, "efficiency"),
        ({"efficiency_mode": "both"}, "efficiency_mode"),
        ({"slot_width": 0.0}, "slot_width"),
        ({"reel_in_length": 600.0}, "reel_in_length"),
        ({"gamma_theta_bounds": (-8 * DEG, 0.1 * DEG)}, "gamma_theta_bounds"),
        ({"theta_floor": 80 * DEG}, "theta_floor"),
    ],
)
def test_bad_settings_are_named(change: dict, name: str) -> None:
    with pytest.raises(OptimizerError) as info:
        PassivePhaseSpec(**change)
    assert info.value.name == name


def test_bad_arguments_are_named(opt: SlotOptimizer) -> None:
    with pytest.raises(OptimizerError, match="alpha_crit"):
        opt.optimize(math.nan, 1 * DEG)
    with pytest.raises(OptimizerError, match="starts"):
        opt.optimize(-2 * DEG, 1 * DEG, starts=0)
    with pytest.raises(OptimizerError, match="^n = "):
        opt.solve_fixed_n(-2 * DEG, 1 * DEG, 0, opt.spec.lower_bounds)


def test_cli_optimize_json() -> None:
    out = run_cli("optimize", "--alpha-crit-deg", "-2", "--sigma-ref-deg", "6", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout.strip().splitlines()[-1])
    # the row the reference was optimised for leads, so that `dive --reference` can name it
    assert tuple(d) == ROW_KEYS + JSON_KEYS
    assert (d["alpha_crit_deg"], d["sigma_ref_deg"]) == (-2.0, 6.0)
    assert d["sigma_min_deg"] >= 6.0 - 1e-5


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--alpha-crit-deg", "nan", "--sigma-ref-deg", "3"], "--alpha-crit-deg"),
        (["--alpha-crit-deg", "-2", "--sigma-ref-deg", "inf"], "--sigma-ref-deg"),
        (["--alpha-crit-deg", "-2", "--sigma-ref-deg", "3", "--efficiency", "0"], "--efficiency"),
        (
            ["--alpha-crit-deg", "-2", "--sigma-ref-deg", "3", "--polar", "/nonexistent.csv"],
            "--polar",
        ),
        (["--alpha-crit-deg", "-2", "--sigma-ref-deg", "x"], "--sigma-ref-deg"),
    ],
)
def test_cli_bad_options_name_the_option(args: list[str], option: str) -> None:
    out = run_cli("optimize", *args)
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert option in lines[-1]


def test_cli_infeasible_is_one_clear_line() -> None:
    out = run_cli("optimize", "--alpha-crit-deg", "-2", "--sigma-ref-deg", "30")
    assert out.returncode == 2
    last = out.stderr.strip().splitlines()[-1]
    assert "infeasible" in last and "best sigma reachable" in last


# ---- under a wind profile W_n(z) ---------------------------------------------------


def test_flat_power_law_gives_the_constant_optimum_bit_for_bit(
    row_m2_s6: OptimizerResult,
) -> None:
    flat = PassivePhaseSpec().with_wind_profile(WindProfile(10.0, "power", exponent=0.0))
    assert flat.wind_profile is not None  # a power law, not folded into the constant spec
    assert optimize(-2 * DEG, 6 * DEG, spec=flat).to_json_dict() == row_m2_s6.to_json_dict()


def test_optimum_under_shear_reevaluates_with_the_slot_model() -> None:
    """The NLP (casadi) and the numpy slot model build W_n(r cos θ) separately: the log
    profile's optimum, evaluated again by the slot model, gives the same P_cyc and σ_min."""
    log = WindProfile(kind="log", roughness_length=0.1).scaled_to(500.0 * math.cos(70 * DEG), 10)
    opt = get_optimizer(spec=PassivePhaseSpec().with_wind_profile(log))
    res = opt.optimize(-2 * DEG, 6 * DEG)
    assert res.feasible
    ev = evaluate_slots(opt.model, opt.spec, res.omega, res.alpha_crit)
    assert float(ev.p_cyc[0]) == pytest.approx(res.p_cyc, rel=1e-12)  # root-finding rounding
    assert float(ev.sigma_min[0]) == pytest.approx(res.sigma_min, abs=1e-12)
    assert res.sigma_min >= res.sigma_ref - 1e-6 * DEG


def test_profile_and_nominal_wind_must_agree() -> None:
    with pytest.raises(OptimizerError) as info:
        PassivePhaseSpec(wind_profile=WindProfile(7.0, "log"))  # nominal_wind is 10
    assert info.value.name == "wind_profile"
    constant = PassivePhaseSpec().with_wind_profile(WindProfile.constant(8.0))
    assert constant == PassivePhaseSpec(nominal_wind=8.0)  # no profile: today's spec

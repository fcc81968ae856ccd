"""The controller-side casadi model (orchestrator/kite/model.py) against the KitePlant FMU.

Both read the same polar file with the same Bessel-Hermite rule (the casadi side
in per-segment polynomial form, the FMU in Hermite form: equal to rounding), and
evaluate the same force balance in a different operation order. So algebraic
outputs agree to ~1e-13 relative; 1e-9 relative (with an absolute floor of 1e-9
of the largest force for the nearly cancelling tension and θ-force) leaves margin.
One communication step: the casadi right-hand side under the same RK4 with the
same sub-steps as the FMU glue, so the states agree to the rounding of 50 RK4
steps (1e-12 relative; 1e-10 allowed).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from support.fmu_harness import LoadedFmu
from support.kite_outputs import FORCE_BALANCE_OUTPUTS

from orchestrator.constants import DEG
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar
from orchestrator.kite.model import (
    CasadiPolar,
    KiteModel,
    KiteModelError,
    KiteParameters,
    force_balance,
    robustness_index,
)

N_CASES = 60
STEP = 0.05  # communication step [s]
SUB_STEP = 1e-3  # the FMU's solver_step [s]


@pytest.fixture(scope="module")
def polar():
    return read_polar(DEFAULT_POLAR)


def random_case(rng: np.random.Generator, lateral: bool) -> dict[str, float]:
    """A state and inputs with α well inside the polar and away from asin's poles."""
    while True:
        theta = rng.uniform(-30.0, 95.0) * DEG
        r = rng.uniform(150.0, 700.0)
        dtheta = rng.uniform(-10.0, 6.0) / r
        wind = np.array(
            [
                rng.uniform(5.0, 15.0),
                rng.uniform(-3.0, 3.0) if lateral else 0.0,
                rng.uniform(-2.0, 2.0),
            ]
        )
        dr = rng.uniform(-7.0, 3.0)
        ct, st = math.cos(theta), math.sin(theta)
        we = np.array(
            [ct * wind[0] - st * wind[2] - r * dtheta, wind[1], st * wind[0] + ct * wind[2] - dr]
        )
        da = math.asin(we[2] / np.linalg.norm(we))
        if abs(da) < 75.0 * DEG and we[0] > 0.5:
            alpha = rng.uniform(-15.0, 40.0) * DEG
            return {
                "theta": theta,
                "dtheta": dtheta,
                "alpha0": alpha - da,
                "r": r,
                "dr": dr,
                "ddr": rng.uniform(-1.5, 1.5),
                "u_alpha": rng.uniform(-10.0, 10.0),
                "wind_x": wind[0],
                "wind_y": wind[1],
                "wind_z": wind[2],
            }


def init_fmu(kite: LoadedFmu, c: dict[str, float]) -> None:
    kite.slave.reset()
    kite.initialize(
        polar_file=str(DEFAULT_POLAR),
        theta_start=c["theta"],
        dtheta_start=c["dtheta"],
        alpha0_start=c["alpha0"],
        u_alpha=c["u_alpha"],
        wind_x=c["wind_x"],
        wind_y=c["wind_y"],
        wind_z=c["wind_z"],
        tether_length=c["r"],
        reel_speed=c["dr"],
        reel_acceleration=c["ddr"],
        solver_step=SUB_STEP,
    )


def rk4(model: KiteModel, x: np.ndarray, u: np.ndarray, wind: np.ndarray) -> np.ndarray:
    f = model.plant_ode
    n = round(STEP / SUB_STEP)
    for _ in range(n):
        k1 = np.asarray(f(x, u, wind)[0]).ravel()
        k2 = np.asarray(f(x + 0.5 * SUB_STEP * k1, u, wind)[0]).ravel()
        k3 = np.asarray(f(x + 0.5 * SUB_STEP * k2, u, wind)[0]).ravel()
        k4 = np.asarray(f(x + SUB_STEP * k3, u, wind)[0]).ravel()
        x = x + SUB_STEP / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


@pytest.mark.parametrize("lateral", [False, True], ids=["W_y=0", "lateral wind"])
def test_parity_with_fmu(kite: LoadedFmu, model: KiteModel, lateral: bool) -> None:
    rng = np.random.default_rng(4 + lateral)
    p = model.params
    for k in range(N_CASES):
        c = random_case(rng, lateral)
        init_fmu(kite, c)
        got = dict(zip(FORCE_BALANCE_OUTPUTS, kite.get(*FORCE_BALANCE_OUTPUTS), strict=True))
        wind = np.array([c["wind_x"], c["wind_y"], c["wind_z"]])
        out = [
            float(v)
            for v in model.forces(c["theta"], c["dtheta"], c["alpha0"], c["r"], c["dr"], wind)
        ]
        f_theta, f_r, alpha, da, va, cl, cd, lift, drag, mc = out
        scale = abs(lift) + abs(drag) + (p.mass + 0.5 * mc) * p.gravity
        force_tol = 1e-9 * scale
        ours = {
            "alpha": (alpha, 1e-12),
            "delta_alpha": (da, 1e-12),
            "airspeed": (va, 1e-12),
            "lift": (lift, force_tol),
            "drag": (drag, force_tol),
            "tension": (f_r - p.mass * c["ddr"], force_tol),
            "ddtheta": (f_theta / (p.mass * c["r"]), force_tol / (p.mass * c["r"])),
            "cl": (cl, 1e-12),
            "cd": (cd, 1e-12),
            "mass_cable": (mc, 1e-12),
        }
        for name, (value, atol) in ours.items():
            assert got[name] == pytest.approx(value, rel=1e-9, abs=atol), (name, k, c)

        # one communication step: same RK4, same sub-steps
        x0 = np.array([c["theta"], c["dtheta"], c["alpha0"], c["r"], c["dr"]])
        x1 = rk4(model, x0, np.array([c["u_alpha"], c["ddr"]]), wind)
        kite.step(STEP)
        theta, dtheta, alpha0 = kite.get("theta", "dtheta", "alpha0")
        assert theta == pytest.approx(x1[0], rel=1e-10, abs=1e-12), (k, c)
        assert dtheta == pytest.approx(x1[1], rel=1e-10, abs=1e-12), (k, c)
        assert alpha0 == pytest.approx(x1[2], rel=1e-10, abs=1e-12), (k, c)


def test_vector_form_is_scalar_eq4_without_lateral_wind(model: KiteModel, polar) -> None:
    """At W_y = 0 and W_eθ > 0 the vector form is eq. (4) written with sinΔα, cosΔα."""
    p = model.params
    rng = np.random.default_rng(7)
    for _ in range(50):
        theta, r = rng.uniform(-20, 89) * DEG, rng.uniform(200, 600)
        dtheta, dr = rng.uniform(-6, 2) / r, rng.uniform(-6, 2)
        alpha = rng.uniform(-8, 12) * DEG
        fb = model.numeric_balance(theta, dtheta, r, dr, (10.0, 0.0, 0.0), alpha=alpha)
        da = float(fb.delta_alpha)
        q = 0.5 * p.rho_air * float(fb.airspeed) ** 2
        lift = q * p.area * polar.cl(alpha)
        drag = q * (
            p.area * polar.cd(alpha)
            + 0.25 * p.tether_drag_coefficient * r * p.tether_diameter * math.cos(da)
        )
        mg = (p.mass + 0.5 * float(fb.mass_cable)) * p.gravity
        f_theta = (
            mg * math.sin(theta)
            - 2 * p.mass * dr * dtheta
            - lift * math.sin(da)
            + drag * math.cos(da)
        )
        f_r = (
            -mg * math.cos(theta)
            + p.mass * r * dtheta**2
            + lift * math.cos(da)
            + drag * math.sin(da)
        )
        assert float(fb.f_theta) == pytest.approx(f_theta, rel=1e-10, abs=1e-9)
        assert float(fb.f_r) == pytest.approx(f_r, rel=1e-10, abs=1e-9)


def test_delta_alpha_is_theta_at_rest(model: KiteModel) -> None:
    """Section 3: at rest in the nominal wind Δα = θ."""
    for theta in np.radians([5.0, 30.0, 70.0, 89.0]):
        fb = model.numeric_balance(theta, 0.0, 500.0, 0.0, (10.0, 0.0, 0.0), alpha0=-0.1)
        assert float(fb.delta_alpha) == pytest.approx(theta, abs=1e-14)


def test_symbolic_and_numeric_paths_agree(model: KiteModel) -> None:
    rng = np.random.default_rng(3)
    for _ in range(30):
        th, dth, r, dr = rng.uniform(-20, 85) * DEG, rng.uniform(-0.01, 0.005), 480.0, -3.0
        a = rng.uniform(-10, 10) * DEG
        num = model.numeric_balance(th, dth, r, dr, (10.0, 0.5, -1.0), alpha=a)
        sym = [float(v) for v in model.quasi_steady(th, dth, r, dr, a, [10.0, 0.5, -1.0])]
        assert sym[0] == pytest.approx(float(num.f_theta), rel=1e-12, abs=1e-9)
        assert sym[1] == pytest.approx(float(num.f_r), rel=1e-12, abs=1e-9)
        assert sym[2] == pytest.approx(float(num.alpha0), abs=1e-14)


def test_exact_derivatives_match_finite_differences(model: KiteModel) -> None:
    """outputs_jacobian (casadi AD) against central differences (h = 1e-6: error
    ~h² of the smooth parts, far below the 1e-5 relative tolerance)."""
    x = np.array([55 * DEG, -2.5 * DEG, 470.0, -4.0, -60 * DEG])
    wind = np.array([10.0, 0.0, 0.0])
    jac = model.outputs_jacobian(x, wind, *model.outputs(x, wind))
    d_dx = [np.asarray(jac[2 * k]) for k in range(4)]  # d out_k / d x
    h = 1e-6
    for j in range(5):
        e = np.zeros(5)
        e[j] = h * max(1.0, abs(x[j]))
        plus = [float(v) for v in model.outputs(x + e, wind)]
        minus = [float(v) for v in model.outputs(x - e, wind)]
        for k in range(4):
            fd = (plus[k] - minus[k]) / (2 * e[j])
            assert d_dx[k][0, j] == pytest.approx(fd, rel=1e-5, abs=1e-8), (k, j)


def test_winch_ode_tension_is_eq5(model: KiteModel) -> None:
    """T = F_r − m r̈ with r̈ = β_r (F_r − β_e u_e) equals (J/r_d²) r̈ + β_e u_e (note 1)."""
    p = model.params
    x = np.array([40 * DEG, -2 * DEG, 450.0, -5.0, -35 * DEG])
    u = np.array([1.0, 120.0])
    dx, tension = model.winch_ode(x, u, [10.0, 0.0, 0.0])
    ddr = float(dx[3])
    assert float(tension) == pytest.approx(
        p.drum_inertia / p.drum_radius**2 * ddr + p.beta_e * u[1], rel=1e-12
    )


def test_casadi_polar_window_is_exact_inside(polar) -> None:
    window = (-10 * DEG, 12 * DEG)
    cp = CasadiPolar(polar, window)
    assert cp.n_segments < polar.alpha.size - 1
    a = ca.SX.sym("a")
    cl, cd = cp.coefficients(a)
    f = ca.Function("f", [a], [cl, cd, ca.jacobian(cl, a)])
    xs = np.linspace(*window, 997)
    got = [np.asarray(v).ravel() for v in f(xs.reshape(1, -1))]
    assert np.max(np.abs(got[0] - polar.cl(xs))) < 1e-14
    assert np.max(np.abs(got[1] - polar.cd(xs))) < 1e-14
    assert np.max(np.abs(got[2] - polar.dcl(xs))) < 1e-12  # slope: 1/h scaling of rounding
    # at a knot the right-hand segment is used, as in Polar
    knot = float(polar.alpha[np.argmin(np.abs(polar.alpha - 1.0 * DEG))])
    assert float(f(knot)[0]) == pytest.approx(polar.cl(knot), abs=1e-15)


def test_bad_parameters_and_window_are_named(polar) -> None:
    with pytest.raises(KiteModelError, match="mass"):
        KiteParameters(mass=0.0)
    with pytest.raises(KiteModelError, match="tether_density"):
        KiteParameters(tether_density=-1.0)
    with pytest.raises(KiteModelError, match="window"):
        CasadiPolar(polar, (10 * DEG, 5 * DEG))
    with pytest.raises(KiteModelError, match="alpha0/alpha"):
        force_balance(
            KiteParameters(), lambda a: (0.0, 0.0), 0.1, 0.0, 500.0, 0.0, (10.0, 0.0, 0.0)
        )


def test_robustness_index_definition() -> None:
    """Eq. (6): σ = (‖W_e‖/‖W_n‖)(α − α∘)."""
    assert robustness_index(20.0, 1 * DEG, -2 * DEG, 10.0) == pytest.approx(6 * DEG)

"""Tests of the KitePlant FMU (models/kite_plant).

The FMU is compared with an independent Python implementation of eq. (1)-(4)
of Saraiva, De Lellis, Trofino (2014), written here in vector form (rotation
matrix, cross products, force vectors) rather than in the scalar form of the C
code, with its own implementation of the polar interpolation rule and its own
integrator.  A smooth analytic polar, written to a temporary CSV, keeps these
tests independent of the project's NACA 4415 data.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from support.fmu_harness import LoadedFmu, expect_error
from support.kite_outputs import FORCE_BALANCE_OUTPUTS

from orchestrator.paths import REPO_ROOT

MODEL_DIR = REPO_ROOT / "models" / "kite_plant"
DEG = math.pi / 180.0  # the rule converts knots as alpha_deg * (pi / 180)

# ---------------------------------------------------------------------------
# Independent reference: polar interpolation rule
# ---------------------------------------------------------------------------


def bessel_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Knot slopes of the project's Hermite rule (three-point parabola).

    Parameters
    ----------
    x : numpy.ndarray
        Strictly increasing knots [rad], at least 3.
    y : numpy.ndarray
        Values at the knots [-].

    Returns
    -------
    numpy.ndarray
        dy/dx at the knots [1/rad].
    """
    h = np.diff(x)
    d = np.diff(y) / h
    m = np.empty_like(y)
    m[1:-1] = (h[1:] * d[:-1] + h[:-1] * d[1:]) / (h[:-1] + h[1:])
    m[0] = ((2.0 * h[0] + h[1]) * d[0] - h[0] * d[1]) / (h[0] + h[1])
    m[-1] = ((2.0 * h[-1] + h[-2]) * d[-1] - h[-1] * d[-2]) / (h[-1] + h[-2])
    return m


class OutsidePolarError(ValueError):
    """The reference polar was asked for an angle outside its knots."""


@dataclass(frozen=True)
class ReferencePolar:
    """C_l, C_d by cubic Hermite interpolation with Bessel slopes."""

    alpha: np.ndarray  # knots [rad]
    cl: np.ndarray
    cd: np.ndarray

    @classmethod
    def from_degrees(cls, alpha_deg: np.ndarray, cl: np.ndarray, cd: np.ndarray) -> ReferencePolar:
        return cls(np.asarray(alpha_deg, dtype=float) * DEG, np.asarray(cl), np.asarray(cd))

    def _segment(self, a: float) -> int:
        if not self.alpha[0] <= a <= self.alpha[-1]:
            raise OutsidePolarError(f"alpha {a / DEG} deg outside the polar")
        # interior knot -> segment on its right; last knot -> last segment
        return min(int(np.searchsorted(self.alpha, a, side="right")) - 1, len(self.alpha) - 2)

    def _hermite(self, y: np.ndarray, a: float) -> tuple[float, float]:
        m = bessel_slopes(self.alpha, y)
        i = self._segment(a)
        h = self.alpha[i + 1] - self.alpha[i]
        t = (a - self.alpha[i]) / h
        basis = np.array(
            [
                2 * t**3 - 3 * t**2 + 1,
                (t**3 - 2 * t**2 + t) * h,
                -2 * t**3 + 3 * t**2,
                (t**3 - t**2) * h,
            ]
        )
        dbasis = (
            np.array(
                [
                    6 * t**2 - 6 * t,
                    (3 * t**2 - 4 * t + 1) * h,
                    -6 * t**2 + 6 * t,
                    (3 * t**2 - 2 * t) * h,
                ]
            )
            / h
        )
        coef = np.array([y[i], m[i], y[i + 1], m[i + 1]])
        return float(basis @ coef), float(dbasis @ coef)

    def __call__(self, a: float) -> tuple[float, float]:
        """C_l and C_d at ``a`` [rad]."""
        return self._hermite(self.cl, a)[0], self._hermite(self.cd, a)[0]

    def derivative(self, a: float) -> tuple[float, float]:
        """dC_l/dalpha and dC_d/dalpha [1/rad] at ``a`` [rad]."""
        return self._hermite(self.cl, a)[1], self._hermite(self.cd, a)[1]


# Smooth analytic test polar on a fine 0.5 deg grid over [-40, 80] deg: a
# thin-airfoil-like lift curve with zero-lift angle -4 deg and a drag bucket.
POLAR_ALPHA_DEG = np.arange(-40.0, 80.0 + 0.25, 0.5)
POLAR_CL = 1.2 * np.sin(2.0 * (POLAR_ALPHA_DEG + 4.0) * DEG)
POLAR_CD = 0.02 + 0.9 * (1.0 - np.cos(2.0 * (POLAR_ALPHA_DEG + 4.0) * DEG))
REF_POLAR = ReferencePolar.from_degrees(POLAR_ALPHA_DEG, POLAR_CL, POLAR_CD)


def write_polar(path: Path, rows: list[str], header: str = "alpha_deg,cl,cd") -> Path:
    """Write a polar CSV with a provenance comment; ``rows`` are raw lines."""
    path.write_text(
        "# test polar written by tests/fmus/test_kite_plant.py\n# second comment\n"
        + header
        + "\n"
        + "\n".join(rows)
        + "\n"
    )
    return path


def polar_rows(alpha_deg: np.ndarray, cl: np.ndarray, cd: np.ndarray) -> list[str]:
    # repr() round-trips doubles exactly, so C parses the values Python uses
    return [
        f"{a!r},{c!r},{d!r}"
        for a, c, d in zip(alpha_deg.tolist(), cl.tolist(), cd.tolist(), strict=True)
    ]


@pytest.fixture(scope="module")
def polar_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("polar") / "analytic_polar.csv"
    return write_polar(path, polar_rows(POLAR_ALPHA_DEG, POLAR_CL, POLAR_CD))


# ---------------------------------------------------------------------------
# Independent reference: eq. (1)-(4) in vector form
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Params:
    """Default parameters of the FMU (paper, Section 3 and Section 5)."""

    mass: float = 7.0  # [kg]
    area: float = 16.0  # [m^2]
    rho: float = 1.225  # [kg/m^3]
    g: float = 9.81  # [m/s^2]
    d_c: float = 0.005  # [m]
    rho_c: float = 970.0  # [kg/m^3]
    c_c: float = 1.2  # [-]
    k_alpha: float = 0.3 * DEG  # [rad/(s V)]


@dataclass(frozen=True)
class Inputs:
    u_alpha: float  # [V]
    wind: np.ndarray  # W_1, inertial [m/s]
    r: float  # [m]
    dr: float  # [m/s]
    ddr: float  # [m/s^2]


@dataclass(frozen=True)
class Reference:
    alpha: float
    delta_alpha: float
    airspeed: float
    lift: float
    drag: float
    tension: float
    ddtheta: float
    x: float
    z: float
    cl: float
    cd: float
    mass_cable: float
    force_scale: float  # largest force magnitude in the balance [N], for tolerances


def rotation_inertial_to_local(theta: float, phi: float = 0.0) -> np.ndarray:
    """R_i^l of eq. (1): rows are e_theta, e_phi, e_r in inertial coordinates."""
    ct, st, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    return np.array([[ct * cp, ct * sp, -st], [-sp, cp, 0.0], [st * cp, st * sp, ct]])


def reference_model(
    p: Params, polar: ReferencePolar, theta: float, dtheta: float, alpha0: float, u: Inputs
) -> Reference:
    """Eq. (1)-(3) at phi = dphi = 0, lateral force held by the roll controller."""
    phi, dphi = 0.0, 0.0
    e_theta, e_phi, e_r = np.eye(3)  # local basis in local coordinates
    rot = rotation_inertial_to_local(theta, phi)
    w_a = np.array([u.r * dtheta, u.r * math.sin(theta) * dphi, u.dr])
    w_e = rot @ u.wind - w_a
    speed = float(np.linalg.norm(w_e))
    delta_alpha = math.asin(float(w_e @ e_r) / speed)
    alpha = alpha0 + delta_alpha
    cl, cd = polar(alpha)
    x_w = -w_e / speed
    z_lift = np.cross(w_e, e_phi)
    z_lift /= np.linalg.norm(z_lift)
    lift = 0.5 * p.rho * p.area * cl * speed**2 * z_lift
    drag_kite = -0.5 * p.rho * p.area * cd * speed**2 * x_w
    drag_cable = -0.125 * p.rho * p.c_c * u.r * p.d_c * math.cos(delta_alpha) * speed**2 * x_w
    m_c = 0.25 * p.rho_c * math.pi * p.d_c**2 * u.r
    weight = (p.mass + 0.5 * m_c) * p.g * np.array([math.sin(theta), 0.0, -math.cos(theta)])
    apparent = np.array(
        [
            p.mass * (dphi**2 * u.r * math.sin(theta) * math.cos(theta) - 2.0 * u.dr * dtheta),
            -2.0 * p.mass * dphi * (u.dr * math.sin(theta) + u.r * dtheta * math.cos(theta)),
            p.mass * u.r * (dtheta**2 + dphi**2 * math.sin(theta) ** 2),
        ]
    )
    total = weight + apparent + lift + drag_kite + drag_cable
    position = u.r * np.array(
        [math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)]
    )
    scale = max(float(np.linalg.norm(v)) for v in (weight, apparent, lift, drag_kite, drag_cable))
    return Reference(
        alpha=alpha,
        delta_alpha=delta_alpha,
        airspeed=speed,
        lift=float(lift @ z_lift),
        drag=float(np.linalg.norm(drag_kite) + np.linalg.norm(drag_cable)),
        tension=float(total @ e_r) - p.mass * u.ddr,  # m r_ddot = F_r - T
        ddtheta=float(total @ e_theta) / (p.mass * u.r),
        x=float(position[0]),
        z=float(position[2]),
        cl=cl,
        cd=cd,
        mass_cable=m_c,
        force_scale=scale,
    )


def reference_step(
    p: Params,
    polar: ReferencePolar,
    theta: float,
    dtheta: float,
    alpha0: float,
    u: Inputs,
    h: float,
    rk4_substeps: int | None = None,
) -> np.ndarray:
    """[theta, dtheta, alpha0] after ``h`` seconds with the inputs held.

    Exact by default: the tether follows r(t) = r + dr t + ddr t^2 / 2 (DOP853, tight
    tolerances). With ``rk4_substeps``, the FMU's method instead: classical RK4 with that
    many equal sub-steps on the 5-state system x = [theta, dtheta, alpha0, r, dr] with
    dr' = ddr held."""
    if rk4_substeps is None:

        def rhs(t: float, y: np.ndarray) -> np.ndarray:
            ut = Inputs(
                u.u_alpha, u.wind, u.r + u.dr * t + 0.5 * u.ddr * t * t, u.dr + u.ddr * t, u.ddr
            )
            ref = reference_model(p, polar, y[0], y[1], y[2], ut)
            return np.array([y[1], ref.ddtheta, p.k_alpha * u.u_alpha])

        start = [theta, dtheta, alpha0]
        sol = solve_ivp(rhs, (0.0, h), start, method="DOP853", rtol=1e-13, atol=1e-14)
        assert sol.success, sol.message
        return sol.y[:, -1]

    def f(x: np.ndarray) -> np.ndarray:
        ref = reference_model(
            p, polar, x[0], x[1], x[2], Inputs(u.u_alpha, u.wind, x[3], x[4], u.ddr)
        )
        return np.array([x[1], ref.ddtheta, p.k_alpha * u.u_alpha, x[4], u.ddr])

    x = np.array([theta, dtheta, alpha0, u.r, u.dr])
    dt = h / rk4_substeps
    for _ in range(rk4_substeps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x[:3]


def eq4_scalar(
    p: Params,
    polar: ReferencePolar,
    theta: float,
    dtheta: float,
    alpha0: float,
    r: float,
    dr: float,
    wind_x: float,
) -> float:
    """d2theta/dt2 from the paper's scalar eq. (4) (valid for W_y = W_z = 0)."""
    w_e_theta = math.cos(theta) * wind_x - r * dtheta
    w_e_r = math.sin(theta) * wind_x - dr
    speed = math.hypot(w_e_theta, w_e_r)
    da = math.asin(w_e_r / speed)
    cl, cd = polar(alpha0 + da)
    m_c = 0.25 * p.rho_c * math.pi * p.d_c**2 * r
    lift = 0.5 * p.rho * p.area * cl * speed**2
    drag = 0.5 * p.rho * speed**2 * (p.area * cd + 0.25 * p.c_c * r * p.d_c * math.cos(da))
    gp_theta = (p.mass + 0.5 * m_c) * p.g * math.sin(theta) - 2.0 * p.mass * dr * dtheta
    return (gp_theta - lift * math.sin(da) + drag * math.cos(da)) / (p.mass * r)


# ---------------------------------------------------------------------------
# FMU helpers
# ---------------------------------------------------------------------------

OUTPUTS = (*FORCE_BALANCE_OUTPUTS, "x", "z")  # and the kite's position


def inputs_dict(u: Inputs) -> dict[str, float]:
    return {
        "u_alpha": u.u_alpha,
        "wind_x": float(u.wind[0]),
        "wind_y": float(u.wind[1]),
        "wind_z": float(u.wind[2]),
        "tether_length": u.r,
        "reel_speed": u.dr,
        "reel_acceleration": u.ddr,
    }


def init(
    fmu: LoadedFmu,
    polar: Path,
    theta: float,
    dtheta: float,
    alpha0: float,
    u: Inputs,
    **extra: float | str,
) -> None:
    fmu.slave.reset()
    fmu.initialize(
        polar_file=str(polar),
        theta_start=theta,
        dtheta_start=dtheta,
        alpha0_start=alpha0,
        **inputs_dict(u),
        **extra,
    )


def outputs(fmu: LoadedFmu, names: tuple[str, ...] = OUTPUTS) -> dict[str, float]:
    return dict(zip(names, fmu.get(*names), strict=True))


def assert_outputs_match(
    got: dict[str, float], ref: Reference, p: Params, u: Inputs, context: str
) -> None:
    """Algebraic outputs: the same double-precision formulas evaluated in a
    different order, so agreement to ~1e-13 relative is expected; 1e-9 relative
    leaves margin.  Forces that nearly cancel (tension, m r ddtheta) are
    compared with an absolute floor of 1e-9 times the largest force in the
    balance, the rounding level of the sum."""
    force_atol = 1e-9 * ref.force_scale
    checks = {
        "alpha": (ref.alpha, 1e-12),
        "delta_alpha": (ref.delta_alpha, 1e-12),
        "airspeed": (ref.airspeed, 1e-12),
        "lift": (ref.lift, force_atol),
        "drag": (ref.drag, force_atol),
        "tension": (ref.tension, force_atol),
        "ddtheta": (ref.ddtheta, force_atol / (p.mass * u.r)),
        "x": (ref.x, 1e-12 * u.r),
        "z": (ref.z, 1e-12 * u.r),
        "cl": (ref.cl, 1e-12),
        "cd": (ref.cd, 1e-12),
        "mass_cable": (ref.mass_cable, 1e-12),
    }
    for name, (expected, atol) in checks.items():
        assert got[name] == pytest.approx(expected, rel=1e-9, abs=atol), f"{name} {context}"


def random_case(rng: np.random.Generator) -> tuple[float, float, float, Inputs]:
    """A random state and input set with the angle of attack well inside the
    test polar (so it stays inside during one step)."""
    while True:
        theta = rng.uniform(-30.0, 100.0) * DEG
        r = rng.uniform(100.0, 800.0)
        dtheta = rng.uniform(-12.0, 8.0) / r  # kite speed r dtheta within [-12, 8] m/s
        wind = np.array([rng.uniform(4.0, 16.0), rng.uniform(-4.0, 4.0), rng.uniform(-3.0, 3.0)])
        u = Inputs(
            rng.uniform(-10.0, 10.0), wind, r, rng.uniform(-8.0, 4.0), rng.uniform(-2.0, 2.0)
        )
        w_e = rotation_inertial_to_local(theta) @ wind - np.array([r * dtheta, 0.0, u.dr])
        delta_alpha = math.asin(w_e[2] / np.linalg.norm(w_e))
        if abs(delta_alpha) < 80.0 * DEG:  # far from the asin singularity
            alpha0 = rng.uniform(-20.0, 50.0) * DEG - delta_alpha
            return theta, dtheta, alpha0, u


# ---------------------------------------------------------------------------
# Tests: parity with the reference
# ---------------------------------------------------------------------------

# 200 random states; under the sanitizers (bench/sanitize.py) 20: they check the C code's
# memory, which every state drives through the same paths, and the Python reference
# (DOP853 at rtol 1e-13) is most of this test's minute
N_RANDOM = 20 if os.environ.get("KITECOSIM_NATIVE_SANITIZE") == "1" else 200
STEP = 0.05  # communication step [s] of the one-step comparison


def test_outputs_and_one_step_match_reference(kite: LoadedFmu, polar_csv: Path) -> None:
    p = Params()
    rng = np.random.default_rng(20140824)
    for k in range(N_RANDOM):
        theta, dtheta, alpha0, u = random_case(rng)
        context = f"case {k}: theta={theta}, dtheta={dtheta}, alpha0={alpha0}, {u}"
        init(kite, polar_csv, theta, dtheta, alpha0, u)

        # outputs at t = 0 from the start states and the inputs
        assert_outputs_match(
            outputs(kite), reference_model(p, REF_POLAR, theta, dtheta, alpha0, u), p, u, context
        )
        assert kite.get("theta", "dtheta", "alpha0") == [theta, dtheta, alpha0]
        assert kite.get("tether_slack")[0] == (
            reference_model(p, REF_POLAR, theta, dtheta, alpha0, u).tension <= 0.0
        )

        # one step with the inputs held (default solver_step 1 ms: 50 RK4 sub-steps)
        kite.step(STEP)
        got = np.array(kite.get("theta", "dtheta", "alpha0"))
        # (a) the same RK4 on the same 5-state ODE, implemented independently:
        # only rounding differs (~1e-15 per sub-step, amplified by at most
        # e^{|lambda| h} per step): 1e-12 absolute is a safe bound.
        same_rk4 = reference_step(p, REF_POLAR, theta, dtheta, alpha0, u, STEP, rk4_substeps=50)
        assert got == pytest.approx(same_rk4, abs=1e-12), context
        # (b) the exact solution (DOP853, rtol 1e-13): RK4's global error over
        # the step is about T |lambda|^5 h^4 / 120 times the amplitude of the
        # fastest mode; |lambda| <= 60 1/s (aerodynamic damping of theta at
        # r >= 100 m), h = 1e-3 s, T = 0.05 s give 3e-7 x amplitude, with
        # amplitudes below 0.03 rad/s in dtheta and 0.03 / |lambda| in theta:
        # 1e-8 rad/s and 2e-10 rad (seen: 2.4e-9 rad/s, 2e-10 rad).
        exact = reference_step(p, REF_POLAR, theta, dtheta, alpha0, u, STEP)
        assert got[0] == pytest.approx(exact[0], abs=1e-9), context
        assert got[1] == pytest.approx(exact[1], abs=1e-8), context
        # alpha0 is linear in time: exact up to rounding of the sum of 50 sub-steps
        assert got[2] == pytest.approx(alpha0 + p.k_alpha * u.u_alpha * STEP, abs=1e-13), context

        # outputs after the step still use the current (unchanged) inputs ...
        assert_outputs_match(
            outputs(kite), reference_model(p, REF_POLAR, *got, u), p, u, context + " after step"
        )
        # ... and follow new inputs immediately (no step needed)
        u_new = Inputs(
            u.u_alpha, u.wind, u.r + u.dr * STEP + 0.5 * u.ddr * STEP**2, u.dr + u.ddr * STEP, u.ddr
        )
        kite.set(tether_length=u_new.r, reel_speed=u_new.dr)
        assert_outputs_match(
            outputs(kite),
            reference_model(p, REF_POLAR, *got, u_new),
            p,
            u_new,
            context + " new inputs",
        )


def test_vector_form_reduces_to_eq4(polar_csv: Path) -> None:
    """The reference's vector form equals the paper's scalar eq. (4) when the
    wind is in the downwind plane (W_y = 0); same doubles, different order."""
    p = Params()
    rng = np.random.default_rng(4)
    for _ in range(200):
        theta, dtheta, alpha0, u = random_case(rng)
        u = Inputs(u.u_alpha, np.array([u.wind[0], 0.0, 0.0]), u.r, u.dr, u.ddr)
        try:
            ref = reference_model(p, REF_POLAR, theta, dtheta, alpha0, u)
            scalar = eq4_scalar(p, REF_POLAR, theta, dtheta, alpha0, u.r, u.dr, float(u.wind[0]))
        except OutsidePolarError:
            continue
        w_e_theta = math.cos(theta) * u.wind[0] - u.r * dtheta
        if w_e_theta <= 0.0:
            continue  # eq. (4) writes W_e,theta = |W_e| cos(delta_alpha) >= 0
        assert ref.ddtheta == pytest.approx(
            scalar, rel=1e-9, abs=1e-9 * ref.force_scale / (p.mass * u.r)
        )


def test_delta_alpha_equals_theta_at_rest(kite: LoadedFmu, polar_csv: Path) -> None:
    """Paper, Section 3: with dr = dtheta = 0 and the nominal wind, delta_alpha = theta.
    asin amplifies the rounding of W_e,r/|W_e| (~2e-16) by 1/cos(theta) <= 12
    for |theta| <= 85 deg: 1e-13 rad is a safe bound."""
    for wind in (10.0, 6.5):
        for theta_deg in (-60.0, -10.0, 0.0, 5.0, 30.0, 70.0, 85.0):
            theta = theta_deg * DEG
            u = Inputs(0.0, np.array([wind, 0.0, 0.0]), 500.0, 0.0, 0.0)
            init(kite, polar_csv, theta, 0.0, 5.0 * DEG - theta, u)
            delta_alpha, alpha = kite.get("delta_alpha", "alpha")
            assert delta_alpha == pytest.approx(theta, abs=1e-13)
            assert alpha == pytest.approx(5.0 * DEG, abs=1e-13)


def test_equilibrium_stays_put(kite: LoadedFmu, polar_csv: Path) -> None:
    """theta-equilibrium at dtheta = dr = 0 with alpha0 from root finding
    (paper, Fig. 4a): it stays put for 60 s.

    The equilibrium is checked to be a stable node of the reference model. RK4
    maps an exact equilibrium onto itself (all stages vanish), so the only
    drift comes from the residual of the root (brentq to 1e-15 rad in alpha0)
    and the rounding difference between C and Python (~1e-13 of the ~100 N
    forces), i.e. an offset dtheta ~ dF / (dF/dtheta) ~ 1e-14 rad; stability
    keeps it from growing.  Tolerance 1e-9 rad (1e-9 rad/s) is that bound with
    a wide margin."""
    p = Params()
    theta_eq = 50.0 * DEG
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)

    def f_theta(alpha0: float) -> float:
        return reference_model(p, REF_POLAR, theta_eq, 0.0, alpha0, u).ddtheta

    alpha0_eq = brentq(
        f_theta,
        -15.0 * DEG - theta_eq,
        15.0 * DEG - theta_eq,
        xtol=1e-15,
        rtol=4 * np.finfo(float).eps,
    )

    # linearisation of (theta, dtheta) by central differences: stable?
    eps = 1e-6

    def accel(theta: float, dtheta: float) -> float:
        return reference_model(p, REF_POLAR, theta, dtheta, alpha0_eq, u).ddtheta

    a_theta = (accel(theta_eq + eps, 0.0) - accel(theta_eq - eps, 0.0)) / (2 * eps)
    a_dtheta = (accel(theta_eq, eps) - accel(theta_eq, -eps)) / (2 * eps)
    eigenvalues = np.linalg.eigvals(np.array([[0.0, 1.0], [a_theta, a_dtheta]]))
    assert np.all(eigenvalues.real < 0.0), eigenvalues

    init(kite, polar_csv, theta_eq, 0.0, alpha0_eq, u)
    worst = 0.0
    for _ in range(600):
        kite.step(0.1)
        theta, dtheta, alpha0 = kite.get("theta", "dtheta", "alpha0")
        worst = max(worst, abs(theta - theta_eq), abs(dtheta))
        assert alpha0 == alpha0_eq  # u_alpha = 0: alpha0 is exactly constant
    assert kite.time == pytest.approx(60.0)
    assert worst < 1e-9
    # and the tether is taut at that equilibrium (paper: T > 0 along the MSNS)
    tension, slack = kite.get("tension", "tether_slack")
    assert tension > 0.0 and not slack


def test_perturbed_equilibrium_returns(kite: LoadedFmu, polar_csv: Path) -> None:
    """A stable node attracts: a 2 deg offset decays; the FMU trajectory
    follows the reference integration (tolerance: RK4 at 1 ms against DOP853,
    accumulated over 60 s of a decaying motion, << 1e-6 rad; the slow
    eigenvalue is about -0.027 1/s, so the offset shrinks to ~20 % in 60 s)."""
    p = Params()
    theta_eq = 50.0 * DEG
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    alpha0_eq = brentq(
        lambda a0: reference_model(p, REF_POLAR, theta_eq, 0.0, a0, u).ddtheta,
        -15.0 * DEG - theta_eq,
        15.0 * DEG - theta_eq,
        xtol=1e-15,
    )
    theta0 = theta_eq + 2.0 * DEG
    init(kite, polar_csv, theta0, 0.0, alpha0_eq, u)
    kite.step(60.0)
    got = kite.get("theta", "dtheta")
    expected = reference_step(p, REF_POLAR, theta0, 0.0, alpha0_eq, u, 60.0)
    assert got[0] == pytest.approx(expected[0], abs=1e-6)
    assert got[1] == pytest.approx(expected[1], abs=1e-6)
    assert abs(got[0] - theta_eq) < 0.5 * abs(theta0 - theta_eq)


def test_tether_kinematics_within_step(kite: LoadedFmu, polar_csv: Path) -> None:
    """r, dr are states reset from the inputs at each step; with the held
    acceleration RK4 integrates the quadratic r(t) exactly, so a long step
    with a single 1 s sub-step agrees with the reference (up to the RK4 error
    of theta, compared loosely here: the point is the tether kinematics)."""
    p = Params()
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 400.0, -4.0, 1.5)
    theta, dtheta, alpha0 = 60.0 * DEG, -0.01, -57.0 * DEG
    init(kite, polar_csv, theta, dtheta, alpha0, u, solver_step=1e-3)
    kite.step(2.0)
    expected = reference_step(p, REF_POLAR, theta, dtheta, alpha0, u, 2.0)
    got = kite.get("theta", "dtheta")
    assert got[0] == pytest.approx(expected[0], abs=1e-8)
    assert got[1] == pytest.approx(expected[1], abs=1e-8)


def test_declared_dependencies_match_behaviour(kite: LoadedFmu, polar_csv: Path) -> None:
    """Each output moves under a perturbation of exactly the inputs the XML
    lists as its dependencies (at a generic state: dtheta != 0, dr != 0)."""
    root = ET.parse(MODEL_DIR / "modelDescription.xml").getroot()
    variables = root.find("ModelVariables").findall("ScalarVariable")
    names = [v.get("name") for v in variables]
    inputs = [v.get("name") for v in variables if v.get("causality") == "input"]
    declared: dict[str, set[str]] = {}
    for unknown in root.find("ModelStructure").find("Outputs").findall("Unknown"):
        deps = unknown.get("dependencies")
        assert deps is not None
        declared[names[int(unknown.get("index")) - 1]] = {names[int(i) - 1] for i in deps.split()}
    initial = {
        names[int(x.get("index")) - 1]: x.get("dependencies")
        for x in root.find("ModelStructure").find("InitialUnknowns")
    }
    assert initial == {
        k: " ".join(str(names.index(n) + 1) for n in sorted(v, key=names.index))
        for k, v in declared.items()
    }

    base = Inputs(2.0, np.array([9.0, 1.0, -0.5]), 450.0, -3.0, 0.7)
    init(kite, polar_csv, 55.0 * DEG, -0.01, -50.0 * DEG, base)
    # tether_slack is Boolean: compare the tension it is computed from instead
    out_names = tuple(n for n in declared if n != "tether_slack")
    reference = outputs(kite, out_names)
    start = inputs_dict(base)
    for name in inputs:
        kite.set(**{name: start[name] + 0.37})
        moved = outputs(kite, out_names)
        kite.set(**{name: start[name]})
        for out in out_names:
            changed = moved[out] != reference[out]
            assert changed == (name in declared[out]), f"{out} vs {name}"
    assert declared["tether_slack"] == declared["tension"]


def test_xml_and_c_tables_agree() -> None:
    """The value-reference enum, the adapter table and the XML agree, and
    the XML lists every .c file of common/ and kite_plant/."""
    root = ET.parse(MODEL_DIR / "modelDescription.xml").getroot()
    xml_vars = [(v.get("name"), int(v.get("valueReference"))) for v in root.find("ModelVariables")]
    assert [vr for _, vr in xml_vars] == list(range(len(xml_vars)))
    enum = dict(re.findall(r"VR_(\w+) = (\d+)", (MODEL_DIR / "kite_plant_vr.h").read_text()))
    assert {n: int(v) for n, v in enum.items()} == dict(xml_vars)
    guid = root.get("guid")
    assert guid in (MODEL_DIR / "kite_plant_adapter.c").read_text()
    sources = {f.get("name") for f in root.find("CoSimulation").find("SourceFiles")}
    expected = {p.name for p in (MODEL_DIR.parent / "common").glob("*.c")} | {
        p.name for p in MODEL_DIR.glob("*.c")
    }
    assert sources == expected


# ---------------------------------------------------------------------------
# Tests: the polar
# ---------------------------------------------------------------------------


def test_polar_interpolation_in_fmu(kite: LoadedFmu, polar_csv: Path) -> None:
    """At theta = 0 with nominal wind, alpha = alpha0 exactly, so the FMU's cl,
    cd can be probed at knots (including both ends) and between them; knots
    give the tabulated values exactly (Hermite basis at t = 0 or 1)."""
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    probes = [-40.0, -39.5, -4.0, 0.0, 0.25, 5.0, 33.3, 79.5, 79.75, 80.0]
    for a_deg in probes:
        a = a_deg * DEG
        init(kite, polar_csv, 0.0, 0.0, a, u)
        alpha, cl, cd = kite.get("alpha", "cl", "cd")
        assert alpha == a
        ref_cl, ref_cd = REF_POLAR(a)
        # same cubic in a different operation order: 1e-13 absolute on O(1) values
        assert cl == pytest.approx(ref_cl, abs=1e-13)
        assert cd == pytest.approx(ref_cd, abs=1e-13)
        if a_deg in POLAR_ALPHA_DEG:
            i = int(np.flatnonzero(POLAR_ALPHA_DEG == a_deg)[0])
            assert (cl, cd) == (POLAR_CL[i], POLAR_CD[i])


def test_relative_polar_path_resolves_against_resources(kite: LoadedFmu, polar_csv: Path) -> None:
    shutil.copy(polar_csv, Path(kite.unzip_dir) / "resources" / "my_polar.csv")
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    kite.initialize(
        polar_file="my_polar.csv", theta_start=0.0, alpha0_start=5.0 * DEG, **inputs_dict(u)
    )
    assert kite.get("cl")[0] == pytest.approx(REF_POLAR(5.0 * DEG)[0], abs=1e-13)


def test_default_polar(kite: LoadedFmu) -> None:
    """With every default (polar naca4415.csv from resources/), the kite at
    rest at theta = 70 deg with alpha0 = -65 deg has alpha = 5 deg."""
    if not (Path(kite.unzip_dir) / "resources" / "naca4415.csv").exists():
        pytest.skip("default polar resources/naca4415.csv not built yet (orchestrator/kite/aero)")
    kite.initialize()
    alpha, delta_alpha, theta = kite.get("alpha", "delta_alpha", "theta")
    assert theta == pytest.approx(70.0 * DEG, abs=1e-15)
    assert delta_alpha == pytest.approx(70.0 * DEG, abs=1e-13)
    assert alpha == pytest.approx(5.0 * DEG, abs=1e-13)


@pytest.fixture(scope="module")
def polar_lib(tmp_path_factory: pytest.TempPathFactory) -> ctypes.CDLL:
    """kite_plant_polar.c compiled on its own (with a stub kc_fail) so its C
    functions, hidden inside the FMU, can be called directly."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        pytest.skip("no C compiler to build the polar library")
    tmp = tmp_path_factory.mktemp("polar_lib")
    stub = tmp / "kc_fail_stub.c"
    stub.write_text(
        '#include <stdarg.h>\n#include <stdio.h>\n#include "kc_model.h"\n'
        "int kc_fail(KcError *err, const char *fmt, ...) {\n"
        "    va_list ap;\n    va_start(ap, fmt);\n"
        "    vsnprintf(err->message, sizeof err->message, fmt, ap);\n"
        "    va_end(ap);\n    return 1;\n}\n"
    )
    lib = tmp / "libkp_polar.so"
    cmd = [gcc, "-std=c11", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-shared", "-fPIC"]
    cmd += ["-I", str(MODEL_DIR.parent / "common"), "-I", str(MODEL_DIR)]
    cmd += [str(MODEL_DIR / "kite_plant_polar.c"), str(stub), "-o", str(lib), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    dll = ctypes.CDLL(str(lib))
    dll.kp_polar_load.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_void_p), ctypes.c_char_p]
    dll.kp_polar_load.restype = ctypes.c_int
    for fn in (dll.kp_polar_eval, dll.kp_polar_eval_deriv):
        fn.argtypes = [
            ctypes.c_void_p,
            ctypes.c_double,
            ctypes.POINTER(ctypes.c_double),
            ctypes.POINTER(ctypes.c_double),
            ctypes.c_char_p,
        ]
        fn.restype = ctypes.c_int
    dll.kp_polar_free.argtypes = [ctypes.c_void_p]
    dll.kp_polar_free.restype = None
    return dll


class CPolar:
    """The C polar functions behind a small Python interface."""

    def __init__(self, lib: ctypes.CDLL, path: Path) -> None:
        self.lib = lib
        self.err = ctypes.create_string_buffer(1024)
        self.handle = ctypes.c_void_p()
        if lib.kp_polar_load(str(path).encode(), ctypes.byref(self.handle), self.err):
            raise ValueError(self.err.value.decode())

    def _call(self, fn: Callable[..., int], a: float) -> tuple[float, float]:
        x, y = ctypes.c_double(), ctypes.c_double()
        if fn(self.handle, a, ctypes.byref(x), ctypes.byref(y), self.err):
            raise ValueError(self.err.value.decode())
        return x.value, y.value

    def value(self, a: float) -> tuple[float, float]:
        return self._call(self.lib.kp_polar_eval, a)

    def derivative(self, a: float) -> tuple[float, float]:
        return self._call(self.lib.kp_polar_eval_deriv, a)

    def close(self) -> None:
        self.lib.kp_polar_free(self.handle)


def test_c_polar_value_and_derivative(polar_lib: ctypes.CDLL, polar_csv: Path) -> None:
    """C value and dC/dalpha agree with the Python rule (same cubic,
    different operation order: 1e-12 relative) at random angles, at every
    knot and at both ends."""
    polar = CPolar(polar_lib, polar_csv)
    rng = np.random.default_rng(1)
    angles = list(rng.uniform(-40.0 * DEG, 80.0 * DEG, 2000)) + list(REF_POLAR.alpha)
    for a in angles:
        assert polar.value(a) == pytest.approx(REF_POLAR(a), rel=1e-12, abs=1e-14)
        assert polar.derivative(a) == pytest.approx(REF_POLAR.derivative(a), rel=1e-11, abs=1e-12)
    assert polar.value(REF_POLAR.alpha[-1]) == (POLAR_CL[-1], POLAR_CD[-1])
    # the interpolant is C1: slopes from both sides of an interior knot agree
    for k in (1, 37, 150, len(POLAR_ALPHA_DEG) - 2):
        a = REF_POLAR.alpha[k]
        left = np.array(polar.derivative(float(np.nextafter(a, -np.inf))))
        right = np.array(polar.derivative(a))
        assert np.allclose(left, right, rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match=r"alpha = 80 deg outside the polar range \[-40, 80\] deg"):
        polar.value(float(np.nextafter(80.0 * DEG, np.inf)) + 1e-15)
    with pytest.raises(ValueError, match="outside the polar range"):
        polar.derivative(-40.0 * DEG - 1e-12)
    with pytest.raises(ValueError, match="nan deg outside"):
        polar.value(math.nan)
    polar.close()


def test_c_polar_reproduces_quadratics_on_uneven_knots(
    polar_lib: ctypes.CDLL, tmp_path: Path
) -> None:
    """Three-point-parabola slopes (interior and ends) are exact for a
    quadratic, so the interpolant reproduces it on any knot spacing: a check
    of the rule independent of the reference implementation (rounding 1e-12)."""
    knots = np.array([-30.0, -21.0, -20.0, -3.5, 0.0, 1.0, 12.0, 40.0, 41.5])

    def quad(a: np.ndarray | float) -> np.ndarray | float:
        return 0.3 - 0.8 * a + 1.7 * a * a

    def dquad(a: float) -> float:
        return -0.8 + 3.4 * a

    k_rad = knots * DEG
    path = write_polar(tmp_path / "quad.csv", polar_rows(knots, quad(k_rad), 2.0 * quad(k_rad)))
    polar = CPolar(polar_lib, path)
    for a in np.linspace(k_rad[0], k_rad[-1], 777):
        cl, cd = polar.value(float(a))
        dcl, dcd = polar.derivative(float(a))
        assert cl == pytest.approx(quad(a), abs=1e-12)
        assert cd == pytest.approx(2.0 * quad(a), abs=1e-12)
        assert dcl == pytest.approx(dquad(a), abs=1e-11)
        assert dcd == pytest.approx(2.0 * dquad(a), abs=1e-11)
    polar.close()


# ---------------------------------------------------------------------------
# Tests: errors
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("mass", -1.0),
        ("mass", 0.0),
        ("area", 0.0),
        ("rho_air", 0.0),
        ("gravity", -9.81),
        ("tether_diameter", -0.001),
        ("tether_density", -1.0),
        ("tether_drag_coefficient", -0.1),
        ("solver_step", 0.0),
        ("solver_step", 11.0),
        ("tether_length", 0.0),
        ("tether_length", -3.0),
    ],
)
def test_bad_parameter_rejected(kite: LoadedFmu, name: str, value: float) -> None:
    kite.slave.setupExperiment(startTime=0.0)
    expect_error(kite, lambda: kite.set(**{name: value}), name)


def test_nan_input_rejected(kite: LoadedFmu, polar_csv: Path) -> None:
    kite.initialize(polar_file=str(polar_csv))
    expect_error(kite, lambda: kite.set(tether_length=math.nan), "tether_length")


POLAR_HEAD = ["-10.0,0.1,0.02", "0.0,0.4,0.01", "10.0,1.0,0.03", "20.0,1.2,0.1"]


@pytest.mark.parametrize(
    ("content", "fragments"),
    [
        ("alpha_deg,cl,cd\n-10,0.1,0.02\n0,0.4,0.01\n10,1.0,0.03\n", ["at least 4"]),
        ("alpha,cl,cd\n" + "\n".join(POLAR_HEAD) + "\n", ["line 1", "header", "alpha,cl,cd"]),
        (
            "# c\nalpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,abc,0.01\n10.0,1.0,0.03\n20,1,1\n",
            ["line 4", "abc", "cl"],
        ),
        (
            "# c\nalpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,0.4\n10.0,1.0,0.03\n20,1,1\n",
            ["line 4", "3 comma-separated"],
        ),
        (
            "# c\nalpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,0.4,0.01,7\n10.0,1.0,0.03\n20,1,1\n",
            ["line 4", "more than 3"],
        ),
        (
            "alpha_deg,cl,cd\n-10.0,0.1,0.02\n10.0,0.4,0.01\n5.0,1.0,0.03\n20,1,1\n",
            ["line 4", "5", "strictly increasing"],
        ),
        (
            "alpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,0.4,0.01\n0.0,1.0,0.03\n20,1,1\n",
            ["line 4", "strictly increasing"],
        ),
        (
            "alpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,nan,0.01\n10.0,1.0,0.03\n20,1,1\n",
            ["line 3", "nan"],
        ),
        (
            "alpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,0.4,inf\n10.0,1.0,0.03\n20,1,1\n",
            ["line 3", "inf"],
        ),
        (
            "alpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,0.4,1e999\n10.0,1.0,0.03\n20,1,1\n",
            ["line 3", "1e999"],
        ),
        (
            "alpha_deg,cl,cd\n-10.0,0.1,0.02\n0.0,,0.01\n10.0,1.0,0.03\n20,1,1\n",
            ["line 3", "malformed"],
        ),
        ("# only comments\n\n", ["no header"]),
        ("", ["no header"]),
    ],
)
def test_bad_polar_file(
    kite: LoadedFmu, tmp_path: Path, content: str, fragments: list[str]
) -> None:
    path = tmp_path / "bad_polar.csv"
    path.write_text(content)
    kite.slave.setupExperiment(startTime=0.0)
    kite.set(polar_file=str(path), theta_start=0.0, alpha0_start=5.0 * DEG)
    kite.slave.enterInitializationMode()
    expect_error(kite, kite.slave.exitInitializationMode, str(path), *fragments)


def test_polar_file_missing(kite: LoadedFmu, tmp_path: Path) -> None:
    path = tmp_path / "does_not_exist.csv"
    kite.slave.setupExperiment(startTime=0.0)
    kite.set(polar_file=str(path))
    kite.slave.enterInitializationMode()
    expect_error(kite, kite.slave.exitInitializationMode, "polar_file", str(path), "cannot open")


def test_good_polar_variants_parse(polar_lib: ctypes.CDLL, tmp_path: Path) -> None:
    """CRLF line ends, blank lines, spaces around values and comments after
    the header are accepted."""
    path = tmp_path / "crlf.csv"
    path.write_bytes(
        b"# provenance\r\n\r\nalpha_deg,cl,cd\r\n-10, 0.1 ,0.02\r\n0,0.4,0.01\r\n"
        b"# note\r\n10,1.0,0.03\r\n20,1.2,0.1"
    )
    polar = CPolar(polar_lib, path)
    assert polar.value(10.0 * DEG) == (1.0, 0.03)
    assert polar.value(20.0 * DEG) == (1.2, 0.1)
    polar.close()


def test_alpha_outside_polar_at_start(kite: LoadedFmu, polar_csv: Path) -> None:
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    kite.slave.setupExperiment(startTime=0.0)
    kite.set(polar_file=str(polar_csv), theta_start=0.0, alpha0_start=85.0 * DEG, **inputs_dict(u))
    kite.slave.enterInitializationMode()
    expect_error(
        kite, kite.slave.exitInitializationMode, "alpha = 85 deg", "[-40, 80] deg", str(polar_csv)
    )


def test_alpha_leaving_polar_during_step(kite: LoadedFmu, polar_csv: Path) -> None:
    """u_alpha drives alpha0 up at k_alpha u_alpha = 5.2 rad/s: alpha leaves
    the polar's upper end (80 deg) within the step; the step fails with
    fmi2Error and the committed state is the last good one."""
    u = Inputs(1000.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    init(kite, polar_csv, 0.0, 0.0, 5.0 * DEG, u)
    expect_error(kite, lambda: kite.step(1.0), "alpha = ", "outside the polar range [-40, 80] deg")
    # the log's angle is just past the end (one RK4 stage beyond 80 deg)
    angle = float(re.search(r"alpha = ([-\d.e+]+) deg", kite.errors()).group(1))
    assert 80.0 < angle < 90.0
    assert kite.get("alpha0")[0] == 5.0 * DEG


def test_zero_airspeed_is_an_error(kite: LoadedFmu, polar_csv: Path) -> None:
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    init(kite, polar_csv, 0.3, 0.0, 0.0, u)
    kite.set(wind_x=0.0)
    expect_error(kite, lambda: kite.get("alpha"), "airspeed", "wind_x = 0")


def test_tether_length_not_positive_within_step(kite: LoadedFmu, polar_csv: Path) -> None:
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 2.0, -5.0, 0.0)
    init(kite, polar_csv, 0.3, 0.0, -10.0 * DEG, u)
    expect_error(kite, lambda: kite.step(1.0), "tether length r", "reel_speed = -5")


def test_c_polar_matches_python_side(polar_lib: ctypes.CDLL, polar_csv: Path) -> None:
    """orchestrator.kite.aero.polar implements the same rule with the same
    operation order: C and Python agree to the last bit on the analytic test
    polar and on the project's default polar (if built)."""
    from orchestrator.kite.aero.polar import read_polar

    files = [polar_csv]
    default = MODEL_DIR / "resources" / "naca4415.csv"
    if default.exists():
        files.append(default)
    rng = np.random.default_rng(7)
    for path in files:
        c_polar = CPolar(polar_lib, path)
        py_polar = read_polar(path)
        angles = np.concatenate(
            [py_polar.alpha, rng.uniform(py_polar.alpha_min, py_polar.alpha_max, 3000)]
        )
        for a in angles.tolist():
            assert c_polar.value(a) == (py_polar.cl(a), py_polar.cd(a)), (path, a)
            assert c_polar.derivative(a) == (py_polar.dcl(a), py_polar.dcd(a)), (path, a)
        c_polar.close()


def test_default_polar_in_fmu_matches_python_side(kite: LoadedFmu) -> None:
    """The FMU's default polar (resources/naca4415.csv) gives the coefficients
    orchestrator.kite.aero.polar reads from the same file (bit-identical rule)."""
    from orchestrator.kite.aero.polar import read_polar

    if not (Path(kite.unzip_dir) / "resources" / "naca4415.csv").exists():
        pytest.skip("default polar resources/naca4415.csv not built yet (orchestrator/kite/aero)")
    py_polar = read_polar(Path(kite.unzip_dir) / "resources" / "naca4415.csv")
    # theta = 0, nominal wind, at rest: alpha = alpha0_start exactly
    for a_deg in (-10.0, -3.0, -2.0, 0.0, 2.5, 14.3, 40.0, 89.0):
        kite.slave.reset()
        kite.initialize(theta_start=0.0, alpha0_start=a_deg * DEG)
        alpha, cl, cd = kite.get("alpha", "cl", "cd")
        assert alpha == a_deg * DEG
        assert (cl, cd) == (py_polar.cl(alpha), py_polar.cd(alpha))


def test_tether_slack_flag_follows_tension(kite: LoadedFmu, polar_csv: Path) -> None:
    """T = F_r - m r_ddot: a strong outward reel acceleration makes the
    tension negative and raises tether_slack at once (no step needed); the
    tension moves by exactly -m * d(r_ddot) (same formula, rounding only)."""
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    init(kite, polar_csv, 70.0 * DEG, 0.0, -65.0 * DEG, u)
    tension, slack = kite.get("tension", "tether_slack")
    assert tension > 0.0 and not slack
    kite.set(reel_acceleration=tension / 7.0 + 1.0)
    tension_2, slack_2 = kite.get("tension", "tether_slack")
    assert tension_2 == pytest.approx(-7.0, abs=1e-9)
    assert slack_2


def test_a_reset_reads_the_polar_again_only_when_its_file_changed(
    kite: LoadedFmu, tmp_path: Path
) -> None:
    """The plant keeps its polar over fmi2Reset (a campaign's restarted master does not
    parse it at every run) while the file holds the same bytes; an edit made right
    after a read (same size, file times too coarse to differ) is read, and a file that
    is gone is an error, never the polar kept from before."""
    path = write_polar(tmp_path / "polar.csv", polar_rows(POLAR_ALPHA_DEG, POLAR_CL, POLAR_CD))
    u = Inputs(0.0, np.array([10.0, 0.0, 0.0]), 500.0, 0.0, 0.0)
    knot = 5.0 * DEG  # a knot of the table: C_l is its tabulated value exactly
    i = int(np.flatnonzero(POLAR_ALPHA_DEG == 5.0)[0])
    init(kite, path, 0.0, 0.0, knot, u)
    assert kite.get("cl")[0] == POLAR_CL[i]
    init(kite, path, 0.0, 0.0, knot, u)  # kept: the same value
    assert kite.get("cl")[0] == POLAR_CL[i]
    # one digit of the knot's C_l changed in place: the same size, the same inode
    lines = path.read_text().splitlines(keepends=True)
    row = next(k for k, line in enumerate(lines) if line.startswith("5.0,"))
    alpha_text, cl_text, cd_text = lines[row].split(",")
    digit = cl_text.index(".") + 1
    new_cl = cl_text[:digit] + ("1" if cl_text[digit] == "0" else "0") + cl_text[digit + 1 :]
    lines[row] = ",".join((alpha_text, new_cl, cd_text))
    before = path.stat().st_size
    path.write_text("".join(lines))
    assert path.stat().st_size == before
    init(kite, path, 0.0, 0.0, knot, u)
    assert kite.get("cl")[0] == float(new_cl) != POLAR_CL[i]
    path.unlink()
    kite.slave.reset()
    kite.slave.setupExperiment(startTime=0.0)
    kite.set(polar_file=str(path), theta_start=0.0, alpha0_start=knot)
    kite.slave.enterInitializationMode()
    expect_error(kite, kite.slave.exitInitializationMode, "polar_file", str(path), "cannot open")

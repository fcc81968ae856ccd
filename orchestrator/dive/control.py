"""Reference generator, tracking controller and robustness monitor of the dive maneuver.

**Reference** (:class:`DiveReference`, eq. 10 with ϑ replaced by the measured θ)::

    θ̇_ref(θ) = γ_θ + μ_θ (θ̄ − θ),      ṙ_ref(θ) = s_r · (γ_r + μ_r (θ̄ − θ))

with ṙ_ref kept in [ṙ_min, ṙ_max] = [−6, −0.1] m/s and θ̇_ref ≤ −0.1 °/s along the
whole trajectory (reading note 4; where a bound is active the slope is 0).
``s_r`` (``reel_speed_scale``, default 1) is the paper's workaround for the
tracking singularity near the wind-window edge: reel in faster than optimised.

**Controller** (:class:`TrackingController`): static state feedback
``u = a(x) + b(x)·v`` (Isidori) for the outputs y = (θ̇, ṙ) with inputs
u = (u_α, u_e), on the model of eq. (4) with x = (θ, θ̇, r, ṙ, α0)::

    θ̈ = F_θ(x, W)/(m r)                         (no input: relative degree 2)
    r̈ = β_r (F_r(x, W) − β_e u_e)                (relative degree 1)
    θ⃛ = ∇θ̈·ẋ = a₁(x) + b₁₁ u_α + b₁₂ u_e,   b₁₁ = k_α ∂θ̈/∂α0,  b₁₂ = −β_r β_e ∂θ̈/∂ṙ
    r̈ = a₂(x) + b₂₂ u_e,                       a₂ = β_r F_r,       b₂₂ = −β_r β_e

The gradient ∇θ̈ is exact (casadi). The base angle α0 is the pitch state: the total
angle α = α0 + Δα(x) moves with Δα̇ through every term of ∇θ̈·ẋ, so Δα̇ needs no
separate treatment. The measured wind W_1 enters F_θ, F_r and ∇θ̈ at its current
value; its rate is not measured and is taken as zero (turbulence acts as a
disturbance that the outer loop rejects). With the tracking errors
e₁ = θ̇ − θ̇_ref(θ), e₂ = ṙ − ṙ_ref(θ) the new inputs place the poles of the
decoupled linear error dynamics::

    ë₁ + 2ζω ė₁ + ω² e₁ = 0   ->   v₁ = θ̇_ref' θ̈ − 2ζω (θ̈ − θ̇_ref' θ̇) − ω² e₁
    ė₂ + λ e₂ = 0              ->   v₂ = ṙ_ref' θ̇ − λ e₂

(θ̇_ref' = dθ̇_ref/dθ; the reference curvature is zero for eq. 10). Default
ω = 2 rad/s, ζ = 1 (critically damped, well below the 100 Hz communication
rate and within what the pitch actuator's k_α allows), λ = 4 1/s.

**Singularity.** b₁₁ vanishes where the lift has no θ-component
(∂F_θ/∂α = 0, Δα ≈ 0: the wind-window edge θ†). Guard: |b₁₁| is floored at
``b11_min`` keeping its sign, so u_α stays bounded and θ̇ tracking degrades
gracefully instead of blowing up; ``guard`` reports when the floor is active.
Inputs are then limited to ``|u_α| ≤ u_alpha_max`` and
``u_e ∈ [u_e_min, u_e_max]`` (documented defaults, not the paper's).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from orchestrator.constants import DEG
from orchestrator.cosim.native.casadi_native import NativeFunction, built_once, native
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.dive.native_blocks import (
    NativeBlock,
    monitor_block,
    reference_block,
    tracking_block,
)
from orchestrator.errors import DiveSetupError, UnitError
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar
from orchestrator.kite.model import (
    CASADI_MATH,
    KiteModel,
    KiteParameters,
    force_balance,
    robustness_index,
)


@dataclass(frozen=True)
class Reference:
    """Ω of eq. (10) in SI: γ_θ [rad/s], μ_θ [1/s], γ_r [m/s], μ_r [m/(s·rad)], θ̄ [rad]."""

    gamma_theta: float
    mu_theta: float
    gamma_r: float
    mu_r: float
    theta_start: float = 70.0 * DEG
    reel_speed_min: float = -6.0
    reel_speed_max: float = -0.1
    dtheta_max: float = -0.1 * DEG
    reel_speed_scale: float = 1.0

    @classmethod
    def from_paper_units(cls, values: dict[str, float], **kwargs: float) -> Reference:
        """From the optimiser's JSON keys (deg/s, 1/s, m/s, m/(s·deg))."""
        return cls(
            gamma_theta=values["gamma_theta_degps"] * DEG,
            mu_theta=values["mu_theta_per_s"],
            gamma_r=values["gamma_r_mps"],
            mu_r=values["mu_r_mps_per_deg"] / DEG,
            **kwargs,
        )

    def evaluate(self, theta: float) -> tuple[float, float, float, float]:
        """(θ̇_ref [rad/s], dθ̇_ref/dθ [1/s], ṙ_ref [m/s], dṙ_ref/dθ [m/(s·rad)]) at θ [rad]."""
        span = self.theta_start - theta
        dtheta = self.gamma_theta + self.mu_theta * span
        dtheta_slope = -self.mu_theta
        if dtheta > self.dtheta_max:
            dtheta, dtheta_slope = self.dtheta_max, 0.0
        dr = self.reel_speed_scale * (self.gamma_r + self.mu_r * span)
        dr_slope = -self.reel_speed_scale * self.mu_r
        if dr < self.reel_speed_min:
            dr, dr_slope = self.reel_speed_min, 0.0
        elif dr > self.reel_speed_max:
            dr, dr_slope = self.reel_speed_max, 0.0
        return dtheta, dtheta_slope, dr, dr_slope


def _number(options: dict[str, object], key: str, default: float | None, unit: str) -> float:
    value = options.pop(key, default)
    if value is None:
        raise UnitError(unit, "configure", "error", 0.0, f"option '{key}' is required")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise UnitError(
            unit, "configure", "error", 0.0, f"option {key} = {value!r} is not a number"
        )
    return float(value)


class DiveReference(PythonUnit):
    """θ̇_ref(θ), ṙ_ref(θ) of eq. (10) and their slopes in θ.

    Options (paper units, as ``kitecosim optimize --json``): ``gamma_theta_degps``,
    ``mu_theta_per_s``, ``gamma_r_mps``, ``mu_r_mps_per_deg``; optional
    ``theta_start_deg`` (θ̄, 70), ``reel_speed_scale`` (1.0).
    """

    inputs = ("theta",)
    outputs = ("dtheta_ref", "dtheta_ref_slope", "dr_ref", "dr_ref_slope")
    feedthrough = {
        o: {"theta"} for o in ("dtheta_ref", "dtheta_ref_slope", "dr_ref", "dr_ref_slope")
    }
    signal_units = {
        "theta": "rad",
        "dtheta_ref": "rad/s",
        "dtheta_ref_slope": "1/s",
        "dr_ref": "m/s",
        "dr_ref_slope": "m/(s.rad)",
    }

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.reference: Reference | None = None

    def configure(self, options: dict[str, object]) -> None:
        o = dict(options)
        values = {
            k: _number(o, k, None, self.name)
            for k in ("gamma_theta_degps", "mu_theta_per_s", "gamma_r_mps", "mu_r_mps_per_deg")
        }
        theta_start = _number(o, "theta_start_deg", 70.0, self.name) * DEG
        scale = _number(o, "reel_speed_scale", 1.0, self.name)
        super().configure(o)
        if scale <= 0:
            raise UnitError(
                self.name,
                "configure",
                "error",
                0.0,
                f"option reel_speed_scale = {scale} must be positive",
            )
        self.reference = Reference.from_paper_units(
            values, theta_start=theta_start, reel_speed_scale=scale
        )

    def evaluate(self, time: float) -> None:
        if self.reference is None:
            raise UnitError(self.name, "evaluate", "error", time, "not configured")
        self.y[:] = self.reference.evaluate(float(self.u[0]))

    def native_block(self) -> NativeBlock | None:
        if self.reference is None or type(self).evaluate is not DiveReference.evaluate:
            return None
        return reference_block(dataclasses.asdict(self.reference))


class PolarRangeError(ValueError):
    """α lies outside the knots of the controller's polar."""


class _LocalPolar:
    """Scalar C_l, C_d and their slopes at one α, range-checked (:meth:`SegmentPolar.at
    <orchestrator.kite.aero.polar.SegmentPolar.at>`, the project's Bessel–Hermite rule)."""

    def __init__(self, polar_file: str) -> None:
        self.segments = read_polar(polar_file).segments
        self.coefficients = self.segments.coefficients
        self.knots = [float(k) for k in self.coefficients.knots]
        self.file = polar_file

    def __call__(self, alpha: float) -> tuple[float, float, float, float]:
        knots = self.knots
        if not knots[0] <= alpha <= knots[-1]:
            raise PolarRangeError(
                f"alpha = {alpha / DEG:.3f} deg is outside the polar "
                f"[{knots[0] / DEG:.1f}, {knots[-1] / DEG:.1f}] deg of {self.file}"
            )
        return self.segments.at(alpha)


def _file_version(path: str) -> tuple[str, int, int]:
    """(path, mtime [ns], size [B]): a cache key under which an edited file is read again."""
    stat = Path(path).stat()
    return path, stat.st_mtime_ns, stat.st_size


@built_once(maxsize=8)
def _cached_polar(polar_file: str, mtime_ns: int, size: int) -> _LocalPolar:
    """One parsed polar per file version: a campaign worker starts the controller for
    every run, and parsing the 720-row file cost 5 ms of a 45 ms dive."""
    return _LocalPolar(polar_file)


def _local_polar(polar_file: str) -> _LocalPolar:
    return _cached_polar(*_file_version(polar_file))


@built_once(maxsize=8)
def _control_functions(params: KiteParameters) -> tuple[ca.Function, ca.Function]:
    """casadi functions of the controller.

    ``angle(x, wind) -> α`` and ``terms(x, wind, p) -> (θ̈, F_r, ∇_x θ̈ [1x5])`` with
    x = [θ, θ̇, r, ṙ, α0] and p = [α*, C_l(α*), C_l'(α*), C_d(α*), C_d'(α*)]: the polar
    enters as its first-order expansion at the current α* = α(x), which gives the
    exact value and the exact gradient there (only they are used), at a fraction of
    the cost of the whole piecewise polynomial in the expression.
    """
    x = ca.SX.sym("x", 5)
    wind = ca.SX.sym("wind", 3)
    p = ca.SX.sym("p", 5)

    def local(alpha: ca.SX) -> tuple[ca.SX, ca.SX]:
        return p[1] + p[2] * (alpha - p[0]), p[3] + p[4] * (alpha - p[0])

    w = (wind[0], wind[1], wind[2])
    fb = force_balance(params, local, x[0], x[1], x[2], x[3], w, alpha0=x[4], xp=CASADI_MATH)
    ddtheta = fb.f_theta / (params.mass * x[2])
    terms = ca.Function("tracking_terms", [x, wind, p], [ddtheta, fb.f_r, ca.jacobian(ddtheta, x)])
    angle = ca.Function("tracking_alpha", [x, wind], [fb.alpha])
    return angle, terms


@built_once(maxsize=8)
def _native_control_functions(params: KiteParameters) -> tuple[NativeFunction, NativeFunction]:
    angle, terms = _control_functions(params)
    return native(angle), native(terms)


_CONTROLLER_INPUTS = (
    "theta",
    "dtheta",
    "tether_length",
    "reel_speed",
    "alpha0",
    "wind_x",
    "wind_y",
    "wind_z",
    "dtheta_ref",
    "dtheta_ref_slope",
    "dr_ref",
    "dr_ref_slope",
)
_CONTROLLER_OUTPUTS = ("u_alpha", "u_e", "dtheta_error", "dr_error", "guard")


class TrackingController(PythonUnit):
    """Feedback-linearising tracking of (θ̇_ref, ṙ_ref); see the module docstring.

    Options: ``omega`` [rad/s] (2), ``zeta`` (1), ``lambda_r`` [1/s] (4),
    ``b11_min`` [rad/(s³·V)] (floor of |b₁₁|, 1e-5), ``u_alpha_max`` [V] (100),
    ``u_e_min``, ``u_e_max`` [V] (−2000, 2000), ``polar_file`` (the KitePlant
    default), kite/winch parameters as in :class:`~orchestrator.kite.model.KiteParameters`
    are the paper's.
    """

    inputs = _CONTROLLER_INPUTS
    outputs = _CONTROLLER_OUTPUTS
    feedthrough = {o: set(_CONTROLLER_INPUTS) for o in _CONTROLLER_OUTPUTS}
    signal_units = {
        "u_alpha": "V",
        "u_e": "V",
        "dtheta_error": "rad/s",
        "dr_error": "m/s",
        "guard": "1",
        "theta": "rad",
        "dtheta": "rad/s",
        "tether_length": "m",
        "reel_speed": "m/s",
        "alpha0": "rad",
        "wind_x": "m/s",
        "wind_y": "m/s",
        "wind_z": "m/s",
    }

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.params = KiteParameters()
        self.omega, self.zeta, self.lambda_r = 2.0, 1.0, 4.0
        self.b11_min, self.u_alpha_max = 1e-5, 100.0
        self.u_e_min, self.u_e_max = -2000.0, 2000.0
        self.polar_file = str(DEFAULT_POLAR)
        self._angle: ca.Function | None = None
        self._terms: ca.Function | None = None
        self._polar: _LocalPolar | None = None

    def configure(self, options: dict[str, object]) -> None:
        o = dict(options)
        self.omega = _number(o, "omega", 2.0, self.name)
        self.zeta = _number(o, "zeta", 1.0, self.name)
        self.lambda_r = _number(o, "lambda_r", 4.0, self.name)
        self.b11_min = _number(o, "b11_min", 1e-5, self.name)
        self.u_alpha_max = _number(o, "u_alpha_max", 100.0, self.name)
        self.u_e_min = _number(o, "u_e_min", -2000.0, self.name)
        self.u_e_max = _number(o, "u_e_max", 2000.0, self.name)
        polar = o.pop("polar_file", str(DEFAULT_POLAR))
        super().configure(o)
        for key, value in (
            ("omega", self.omega),
            ("lambda_r", self.lambda_r),
            ("zeta", self.zeta),
            ("b11_min", self.b11_min),
            ("u_alpha_max", self.u_alpha_max),
        ):
            if value <= 0:
                raise UnitError(
                    self.name, "configure", "error", 0.0, f"option {key} = {value} must be positive"
                )
        if self.u_e_min >= self.u_e_max:
            raise UnitError(
                self.name,
                "configure",
                "error",
                0.0,
                f"u_e_min = {self.u_e_min} must be below u_e_max = {self.u_e_max}",
            )
        if not isinstance(polar, str) or not Path(polar).exists():
            raise UnitError(self.name, "configure", "error", 0.0, f"polar_file {polar!r} not found")
        self.polar_file = str(Path(polar).resolve())

    def start(self, time: float) -> None:
        angle, terms = _native_control_functions(self.params)  # compiled once per process
        # buffers of this controller's own: controllers may run in several threads (a
        # Dask worker with more than one thread), and the native kernel calls them
        # without the GIL
        self._angle, self._terms = angle.copy(), terms.copy()
        self._polar = _local_polar(self.polar_file)

    def evaluate(self, time: float) -> None:
        if self._terms is None:
            self.start(time)
        u = self.u
        dtheta, dr = u[1], u[3]
        dtheta_ref, s_theta, dr_ref, s_r = u[8], u[9], u[10], u[11]
        x = u[0:5]
        wind = u[5:8]
        alpha = float(self._angle(x, wind)[0][0])  # type: ignore[misc]
        try:
            cl, dcl, cd, dcd = self._polar(alpha)  # type: ignore[misc]
        except PolarRangeError as exc:
            raise UnitError(self.name, "evaluate", "error", time, str(exc)) from None
        ddtheta_out, f_r_out, g = self._terms(x, wind, (alpha, cl, dcl, cd, dcd))  # type: ignore[misc]
        ddtheta, f_r = float(ddtheta_out[0]), float(f_r_out[0])
        p = self.params
        beta_r = 1.0 / (p.mass + p.drum_inertia / p.drum_radius**2)
        beta_e = p.torque_constant / p.drum_radius
        a2 = beta_r * f_r
        b22 = -beta_r * beta_e
        a1 = g[0] * dtheta + g[1] * ddtheta + g[2] * dr + g[3] * a2
        b11 = g[4] * p.k_alpha
        b12 = g[3] * b22
        e1 = dtheta - dtheta_ref
        de1 = ddtheta - s_theta * dtheta
        v1 = s_theta * ddtheta - 2.0 * self.zeta * self.omega * de1 - self.omega**2 * e1
        e2 = dr - dr_ref
        v2 = s_r * dtheta - self.lambda_r * e2
        u_e = (v2 - a2) / b22
        u_e = min(max(u_e, self.u_e_min), self.u_e_max)
        guard = abs(b11) < self.b11_min
        if guard:
            b11 = math.copysign(self.b11_min, b11 if b11 != 0.0 else 1.0)
        u_alpha = (v1 - a1 - b12 * u_e) / b11
        u_alpha = min(max(u_alpha, -self.u_alpha_max), self.u_alpha_max)
        self.y[:] = (u_alpha, u_e, e1, e2, 1.0 if guard else 0.0)

    def native_block(self) -> NativeBlock | None:
        if type(self).evaluate is not TrackingController.evaluate:
            return None
        if self._terms is None or self._polar is None:
            self.start(self.time)
        p = self.params
        numbers = {
            "mass": p.mass,
            "drum_inertia": p.drum_inertia,
            "drum_radius": p.drum_radius,
            "torque_constant": p.torque_constant,
            "k_alpha": p.k_alpha,
            "omega": self.omega,
            "zeta": self.zeta,
            "lambda_r": self.lambda_r,
            "b11_min": self.b11_min,
            "u_alpha_max": self.u_alpha_max,
            "u_e_min": self.u_e_min,
            "u_e_max": self.u_e_max,
        }
        polar = self._polar.coefficients  # type: ignore[union-attr]
        return tracking_block(
            self._angle, self._terms, polar.knots, polar.cl, polar.cd, numbers, self.polar_file
        )


class RobustnessMonitor(PythonUnit):
    """σ = (‖W_e‖/‖W_n‖)(α − α∘) of eq. (6) from the kite's α and airspeed.

    Options: ``alpha_crit_deg`` (required), ``wind_nominal`` [m/s] (10).
    """

    inputs = ("alpha", "airspeed")
    outputs = ("sigma",)
    feedthrough = {"sigma": {"alpha", "airspeed"}}
    signal_units = {"alpha": "rad", "airspeed": "m/s", "sigma": "rad"}

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.alpha_crit, self.wind_nominal = -2.0 * DEG, 10.0

    def configure(self, options: dict[str, object]) -> None:
        o = dict(options)
        self.alpha_crit = _number(o, "alpha_crit_deg", None, self.name) * DEG
        self.wind_nominal = _number(o, "wind_nominal", 10.0, self.name)
        super().configure(o)
        if self.wind_nominal <= 0:
            raise UnitError(self.name, "configure", "error", 0.0, "wind_nominal must be positive")

    def evaluate(self, time: float) -> None:
        self.y[0] = robustness_index(self.u[1], self.u[0], self.alpha_crit, self.wind_nominal)

    def native_block(self) -> NativeBlock | None:
        if type(self).evaluate is not RobustnessMonitor.evaluate:
            return None
        return monitor_block(self.alpha_crit, self.wind_nominal)


def _start_model(polar_file: str, params: KiteParameters) -> KiteModel:
    return _cached_model(*_file_version(polar_file), params)


@built_once(maxsize=4)
def _cached_model(polar_file: str, mtime_ns: int, size: int, params: KiteParameters) -> KiteModel:
    """One casadi model per polar version: building its piecewise polar takes 1.4 s, and
    every dive scenario (two per Table 1 row) needs the model for its start."""
    return KiteModel(read_polar(polar_file), params)


def quasi_steady_alpha0(
    reference: Reference,
    tether_length: float = 500.0,
    wind: float = 10.0,
    polar_file: str | Path = DEFAULT_POLAR,
    params: KiteParameters | None = None,
) -> float:
    """Base angle α0 [rad] that holds θ̈ = 0 at the start of the reference.

    The total α is searched in the attached-flow range (−15°…15°) where F_θ changes
    sign; α0 = α − Δα.

    Raises
    ------
    DiveSetupError
        If no such α exists (the reference cannot start in equilibrium).
    """
    params = params or KiteParameters()
    model = _start_model(str(Path(polar_file).resolve()), params)
    dtheta, _, dr, _ = reference.evaluate(reference.theta_start)

    def f_theta(alpha: float) -> float:
        fb = model.numeric_balance(
            reference.theta_start, dtheta, tether_length, dr, (wind, 0.0, 0.0), alpha=alpha
        )
        return float(fb.f_theta)

    grid = np.radians(np.linspace(-15.0, 15.0, 121))
    values = [f_theta(a) for a in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True):
        if fa * fb <= 0:
            alpha = brentq(f_theta, a, b, xtol=1e-14)
            balance = model.numeric_balance(
                reference.theta_start, dtheta, tether_length, dr, (wind, 0.0, 0.0), alpha=alpha
            )
            return float(balance.alpha0)
    raise DiveSetupError(
        f"no angle of attack in [-15, 15] deg holds theta at {reference.theta_start / DEG:.1f} deg "
        f"with dtheta_ref = {dtheta / DEG:.3f} deg/s and dr_ref = {dr:.3f} m/s"
    )

"""Offline reference optimiser of the dive maneuver (Section 4.1, eq. 7–11).

The slot model
--------------
The passive phase is described in the ϑ-domain: slot ``i = 1…p`` starts at
``ϑ[i] = θ̄ − δϑ (i − 1)`` and holds the reference pair of eq. (10)::

    θ̇[i] = γ_θ + μ_θ (θ̄ − ϑ[i]),    ṙ[i] = γ_r + μ_r (θ̄ − ϑ[i])

(``Ω = (γ_θ, μ_θ, γ_r, μ_r)``). Each slot is evaluated quasi-steadily at
``(θ, θ̇, r, ṙ) = (ϑ[i], θ̇[i], r[i], ṙ[i])``: the total angle of attack α[i]
is the root of the θ-force balance ``F_θ = 0`` (θ̈ = 0) on the attached-flow
bracket ``alpha_bracket``, the tension is the radial balance at r̈ = 0,
``T[i] = F_r``, and the robustness index ``σ[i] = (‖W_e‖/‖W_n‖)(α[i] − α∘)``
(eq. 6). Slot durations follow eq. (9) with ``|θ̇|`` and the final length
``r̲ = r̄ − Δr`` (reading note 2)::

    δt[i] = δϑ/|θ̇[i]|                 if r[i] + ṙ[i] δϑ/|θ̇[i]| > r̲
    δt[i] = (r̲ − r[i])/ṙ[i]          else (the last slot, n = i)
    r[i+1] = r[i] + ṙ[i] δϑ/|θ̇[i]|,   r[1] = r̄

and the cycle power of eq. (7)/(11) is
``P_cyc = (E_t + k Σ T[i] ṙ[i] δt[i])/(Δt_t + Σ δt[i])`` with ``k = 1/η``
(eq. 8 and the text: a motor draws more than it delivers; reading note 3) or
``k = η`` (eq. 11 as printed), see :class:`PassivePhaseSpec`. The phase ends
at ``θ̲ = ϑ[n] − |θ̇[n]| δt[n]`` after ``Δt_p = Σ δt``.

The problem (eq. 11): maximise P_cyc over Ω in the paper's box, subject to
``σ[i] ≥ σ_ref`` in every slot, ``0 < P_cyc < P̃_t``, and (reading note 4)
``ṙ[i] ∈ [−6, −0.1] m/s`` and ``θ̇[i] ≤ −0.1 deg/s`` in every slot of the
trajectory (not only at its start).

How it is solved
----------------
For a fixed slot count n the problem is smooth: the decision variables are Ω
and the slot angles α[1…p]; ``F_θ(slot i) = 0`` are equality constraints and
the end-of-phase test of eq. (9) becomes the pair of smooth inequalities
``r[n] ≥ r̲`` and ``r[n] + ṙ[n] δϑ/|θ̇[n]| ≤ r̲`` (slot n is the last one).
One casadi/IPOPT NLP over all p slots of the domain is built once; n enters as
a parameter (0/1 masks of the active and the last slot), so changing n needs
no rebuild. The discrete choice of n and the local optima are handled by:

1. a coarse global pass: the vectorised numpy slot model evaluated on a
   structured grid over Ω (:func:`coarse_grid`), giving P_cyc, σ_min and n of
   every grid point;
2. IPOPT from the best feasible grid point of the best n (``starts`` distinct
   n, default 1: multi-start);
3. a walk over n: when the solution sits on an end-of-phase bound (the phase
   would end exactly at a slot boundary) the neighbouring n is solved from it
   (warm-started with its multipliers), and kept if better; finally the
   neighbours n ± 1 of the best n are solved too (separate local optima can sit
   there);
4. if no start is feasible, an NLP maximising the smallest σ decides: either
   it reaches σ_ref (then 2–3 restart from it) or :class:`InfeasibleError`
   reports the best σ reachable.

Every returned optimum is re-evaluated with the numpy slot model (its own
root finder, independent of the NLP's equality constraints). The NLP is solved
first with α bounded to a narrower window (fewer polar segments in the
expression, a cheaper solve) and again on the whole attached-flow bracket if an
α ends on a bound of that window.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from orchestrator.errors import InvalidValueError, KitecosimError
from orchestrator.kite.aero.polar import DEFAULT_POLAR, Polar, hermite_coefficients, read_polar
from orchestrator.kite.model import (
    CASADI_MATH,
    CasadiPolar,
    KiteModel,
    KiteParameters,
    force_balance,
)

__all__ = [
    "DEFAULT_POLAR",
    "InfeasibleError",
    "OptimizerError",
    "OptimizerResult",
    "PassivePhaseSpec",
    "SlotEvaluation",
    "SlotOptimizer",
    "SolverError",
    "coarse_grid",
    "evaluate_slots",
    "get_optimizer",
    "optimize",
]

FloatArray = NDArray[np.float64]
DEG = math.pi / 180.0


#: Keys of :meth:`OptimizerResult.to_json_dict`, in order (issue 4).
#: the row a reference was optimised for, at the head of ``optimize --json`` [deg]
ROW_KEYS = ("alpha_crit_deg", "sigma_ref_deg")
JSON_KEYS = (
    "gamma_theta_degps",
    "mu_theta_per_s",
    "gamma_r_mps",
    "mu_r_mps_per_deg",
    "P_cyc_kW",
    "dtheta_ref_start_degps",
    "dtheta_ref_end_degps",
    "dr_ref_start_mps",
    "dr_ref_end_mps",
    "theta_end_deg",
    "dt_p_s",
    "sigma_min_deg",
)


class OptimizerError(InvalidValueError):
    """An invalid optimiser setting or argument.

    Parameters
    ----------
    name : str
        The option (as the user spelled it where possible).
    value : object
        Its value.
    reason : str
        What is admissible.
    """


class InfeasibleError(KitecosimError, RuntimeError):
    """No Ω satisfies σ ≥ σ_ref (with the other constraints of eq. 11).

    Parameters
    ----------
    alpha_crit : float
        α∘ [rad].
    sigma_ref : float
        Requested σ_ref [rad].
    best_sigma : float
        Largest ``min_i σ[i]`` reachable under the other constraints [rad]
        (``-inf`` if not even a quasi-steady trajectory exists).
    best : OptimizerResult or None
        The trajectory that reaches ``best_sigma``.
    """

    def __init__(
        self,
        alpha_crit: float,
        sigma_ref: float,
        best_sigma: float,
        best: OptimizerResult | None,
    ) -> None:
        self.alpha_crit = alpha_crit
        self.sigma_ref = sigma_ref
        self.best_sigma = best_sigma
        self.best = best
        super().__init__(
            f"infeasible: no reference (gamma_theta, mu_theta, gamma_r, mu_r) reaches "
            f"sigma_ref = {math.degrees(sigma_ref):.4g} deg at alpha_crit = "
            f"{math.degrees(alpha_crit):.4g} deg; the best sigma reachable is "
            f"{math.degrees(best_sigma):.4g} deg"
        )


class SolverError(KitecosimError, RuntimeError):
    """Every IPOPT solve failed or none verified with the numpy slot model.

    Parameters
    ----------
    alpha_crit, sigma_ref : float
        The row [rad].
    solves : int
        NLP solves attempted.
    grid_point : OptimizerResult
        The best feasible point of the coarse grid (a feasible, not an optimal,
        reference), for diagnosis.
    """

    def __init__(
        self, alpha_crit: float, sigma_ref: float, solves: int, grid_point: OptimizerResult
    ) -> None:
        self.alpha_crit = alpha_crit
        self.sigma_ref = sigma_ref
        self.solves = solves
        self.grid_point = grid_point
        super().__init__(
            f"the optimiser failed at alpha_crit = {math.degrees(alpha_crit):.4g} deg, "
            f"sigma_ref = {math.degrees(sigma_ref):.4g} deg: none of {solves} IPOPT solves "
            f"converged to a verified optimum (best grid point: P_cyc = "
            f"{grid_point.p_cyc / 1e3:.4g} kW)"
        )


@dataclass(frozen=True)
class PassivePhaseSpec:
    """Settings of the slot model and of eq. (11), SI units (paper values).

    Attributes
    ----------
    theta_start : float
        θ̄ [rad], start of the passive phase (70°).
    slot_width : float
        δϑ [rad] (2.5°).
    tether_start : float
        r̄ [m] (500).
    reel_in_length : float
        Δr [m] (100).
    traction_energy : float
        E_t [J] (P̃_t Δt_t = 750 kJ, reading note 8).
    traction_duration : float
        Δt_t [s] (Δr/ṙ_p = 50 s).
    traction_power_mean : float
        P̃_t [W], upper bound of P_cyc in eq. (11) (15 kW).
    efficiency : float
        η [-] (0.8).
    efficiency_mode : str
        ``"divide"`` (default): passive electric energy = mechanical/η
        (eq. 8, reading note 3); ``"multiply"``: η × mechanical (eq. 11 as
        printed).
    nominal_wind : float
        W_n [m/s] along inertial x (10).
    gamma_theta_bounds : tuple of float
        γ_θ box [rad/s] ((−8, −0.1) deg/s).
    mu_theta_bounds : tuple of float
        μ_θ box [1/s] ((0, 0.6)).
    gamma_r_bounds : tuple of float
        γ_r box [m/s] ((−6, −0.1)).
    mu_r_bounds : tuple of float
        μ_r box [m/(s·rad)] ((−0.6, 0) m/(s·deg)).
    reel_speed_bounds : tuple of float
        ṙ[i] in every slot [m/s] ((−6, −0.1), reading note 4).
    pitch_rate_max : float
        θ̇[i] ≤ this in every slot [rad/s] (−0.1 deg/s: θ̇_ref stays negative).
    theta_floor : float
        Lowest slot start of the domain [rad] (−40°): p = ⌊(θ̄ − floor)/δϑ⌋ + 1
        slots; a trajectory that would need more is infeasible.
    alpha_bracket : tuple of float
        Attached-flow bracket of the quasi-steady α [rad] ((−8°, 10°): negative
        lift at its lower end, below the stall angle at its upper end; the
        optima of Table 1 use −2.4°…1.1°): the slot's α is the root of
        F_θ = 0 in it, and the NLP's bounds on α[i].
    fast_alpha_window : tuple of float
        α bounds of the NLP tried first [rad] ((−5°, 6°), inside the bracket):
        fewer polar segments, a cheaper NLP. If an α of the solution sits on
        one of its bounds the solve is repeated on the whole bracket, so the
        result is the bracket's.
    require_positive_tension : bool
        Also demand T[i] ≥ 0 (eq. 5); off by default (eq. 11 does not), the
        result reports the smallest T.
    """

    theta_start: float = 70.0 * DEG
    slot_width: float = 2.5 * DEG
    tether_start: float = 500.0
    reel_in_length: float = 100.0
    traction_energy: float = 750e3
    traction_duration: float = 50.0
    traction_power_mean: float = 15e3
    efficiency: float = 0.8
    efficiency_mode: str = "divide"
    nominal_wind: float = 10.0
    gamma_theta_bounds: tuple[float, float] = (-8.0 * DEG, -0.1 * DEG)
    mu_theta_bounds: tuple[float, float] = (0.0, 0.6)
    gamma_r_bounds: tuple[float, float] = (-6.0, -0.1)
    mu_r_bounds: tuple[float, float] = (-0.6 / DEG, 0.0)
    reel_speed_bounds: tuple[float, float] = (-6.0, -0.1)
    pitch_rate_max: float = -0.1 * DEG
    theta_floor: float = -40.0 * DEG
    alpha_bracket: tuple[float, float] = (-8.0 * DEG, 10.0 * DEG)
    fast_alpha_window: tuple[float, float] = (-5.0 * DEG, 6.0 * DEG)
    require_positive_tension: bool = False

    def __post_init__(self) -> None:
        positive = (
            "slot_width",
            "tether_start",
            "reel_in_length",
            "traction_duration",
            "traction_power_mean",
            "nominal_wind",
        )
        for name in positive:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise OptimizerError(name, v, "must be finite and > 0")
        if not self.reel_in_length < self.tether_start:
            raise OptimizerError("reel_in_length", self.reel_in_length, "must be < tether_start")
        if not (0.0 < self.efficiency <= 1.0):
            raise OptimizerError("efficiency", self.efficiency, "must lie in (0, 1]")
        if self.efficiency_mode not in ("divide", "multiply"):
            raise OptimizerError(
                "efficiency_mode", self.efficiency_mode, "must be 'divide' or 'multiply'"
            )
        if not (math.isfinite(self.traction_energy) and self.traction_energy >= 0.0):
            raise OptimizerError("traction_energy", self.traction_energy, "must be >= 0")
        for name in (
            "gamma_theta_bounds",
            "mu_theta_bounds",
            "gamma_r_bounds",
            "mu_r_bounds",
            "reel_speed_bounds",
            "alpha_bracket",
            "fast_alpha_window",
        ):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise OptimizerError(name, (lo, hi), "must be finite with lo <= hi")
        if not self.gamma_theta_bounds[1] < 0.0 or not self.pitch_rate_max < 0.0:
            raise OptimizerError(
                "gamma_theta_bounds",
                self.gamma_theta_bounds,
                "theta must decrease: upper bound and pitch_rate_max must be < 0",
            )
        if not self.mu_theta_bounds[0] >= 0.0 or not self.mu_r_bounds[1] <= 0.0:
            raise OptimizerError(
                "mu_theta_bounds/mu_r_bounds",
                (self.mu_theta_bounds, self.mu_r_bounds),
                "the slot model needs monotone references: mu_theta >= 0, mu_r <= 0",
            )
        if not self.reel_speed_bounds[1] < 0.0 or not self.gamma_r_bounds[1] < 0.0:
            raise OptimizerError(
                "reel_speed_bounds", self.reel_speed_bounds, "the tether must be reeled in (< 0)"
            )
        if not self.theta_floor < self.theta_start:
            raise OptimizerError("theta_floor", self.theta_floor, "must be below theta_start")

    @property
    def tether_end(self) -> float:
        """r̲ = r̄ − Δr [m]."""
        return self.tether_start - self.reel_in_length

    @property
    def n_domain(self) -> int:
        """Number p of slots in the ϑ-domain."""
        return int(math.floor((self.theta_start - self.theta_floor) / self.slot_width + 1e-9)) + 1

    @property
    def energy_factor(self) -> float:
        """k in ``E_p = k Σ T ṙ δt``: 1/η (divide) or η (multiply) [-]."""
        return 1.0 / self.efficiency if self.efficiency_mode == "divide" else self.efficiency

    @property
    def lower_bounds(self) -> FloatArray:
        """Ω lower bounds (γ_θ, μ_θ, γ_r, μ_r), SI."""
        return np.array(
            [
                self.gamma_theta_bounds[0],
                self.mu_theta_bounds[0],
                self.gamma_r_bounds[0],
                self.mu_r_bounds[0],
            ]
        )

    @property
    def upper_bounds(self) -> FloatArray:
        """Ω upper bounds (γ_θ, μ_θ, γ_r, μ_r), SI."""
        return np.array(
            [
                self.gamma_theta_bounds[1],
                self.mu_theta_bounds[1],
                self.gamma_r_bounds[1],
                self.mu_r_bounds[1],
            ]
        )

    def slot_starts(self) -> FloatArray:
        """ϑ[i], i = 1…p [rad]."""
        return self.theta_start - self.slot_width * np.arange(self.n_domain, dtype=float)


# -- numpy slot model -------------------------------------------------------------


class _FastPolar:
    """C_l, C_d and slopes from the per-segment cubics (one segment search)."""

    def __init__(self, polar: Polar) -> None:
        h = hermite_coefficients(polar)
        self.knots = np.ascontiguousarray(h.knots)
        # one contiguous 1-D array per coefficient: cheaper gathers than rows of a 2-D table
        self.cl = [np.ascontiguousarray(h.cl[:, j]) for j in range(4)]
        self.cd = [np.ascontiguousarray(h.cd[:, j]) for j in range(4)]
        self.last = self.knots.size - 2

    def __call__(self, alpha: FloatArray) -> tuple[FloatArray, ...]:
        k = np.searchsorted(self.knots, alpha, side="right") - 1
        np.clip(k, 0, self.last, out=k)
        s = alpha - self.knots.take(k)
        out = []
        for c in (self.cl, self.cd):
            c0, c1, c2, c3 = (cj.take(k) for cj in c)
            out.append(c0 + s * (c1 + s * (c2 + s * c3)))
            out.append(c1 + s * (2.0 * c2 + 3.0 * s * c3))
        return tuple(out)  # cl, dcl, cd, dcd


_FAST_POLARS: dict[int, tuple[Polar, _FastPolar]] = {}


def _fast_polar(polar: Polar) -> _FastPolar:
    """The :class:`_FastPolar` of a polar, cached by identity."""
    hit = _FAST_POLARS.get(id(polar))
    if hit is None or hit[0] is not polar:
        hit = (polar, _FastPolar(polar))
        _FAST_POLARS[id(polar)] = hit
    return hit[1]


@dataclass(frozen=True)
class SlotEvaluation:
    """The slot model evaluated for K references Ω (arrays over K, or K × p).

    Attributes
    ----------
    omega : ndarray (K, 4)
        (γ_θ [rad/s], μ_θ [1/s], γ_r [m/s], μ_r [m/(s·rad)]).
    theta, dtheta, dr, r : ndarray (K, p)
        Slot start ϑ [rad], θ̇ [rad/s], ṙ [m/s], r [m] of every domain slot.
    alpha, alpha0, tension, sigma, airspeed : ndarray (K, p)
        Quasi-steady α [rad], α0 = α − Δα [rad], T [N], σ [rad], ‖W_e‖ [m/s];
        NaN where the slot is not reached or has no quasi-steady α.
    dt : ndarray (K, p)
        δt [s], 0 after the last slot.
    n_slots : ndarray (K,) of int
        n (0 when the trajectory does not end inside the domain).
    ended : ndarray (K,) of bool
        The tether reached r̲ within the domain.
    has_root : ndarray (K,) of bool
        Every slot up to n had a quasi-steady α in the bracket.
    p_cyc, dt_p, theta_end, sigma_min, tension_min, energy_passive : ndarray (K,)
        P_cyc [W], Δt_p [s], θ̲ [rad], min σ [rad], min T [N], electric energy
        of the passive phase (negative: spent) [J]; NaN / −inf where invalid.
    rates_ok : ndarray (K,) of bool
        ṙ[i] and θ̇[i] satisfy the along-trajectory bounds in every slot.
    """

    omega: FloatArray
    theta: FloatArray
    dtheta: FloatArray
    dr: FloatArray
    r: FloatArray
    alpha: FloatArray
    alpha0: FloatArray
    tension: FloatArray
    sigma: FloatArray
    airspeed: FloatArray
    dt: FloatArray
    n_slots: NDArray[np.int64]
    ended: NDArray[np.bool_]
    has_root: NDArray[np.bool_]
    p_cyc: FloatArray
    dt_p: FloatArray
    theta_end: FloatArray
    sigma_min: FloatArray
    tension_min: FloatArray
    energy_passive: FloatArray
    rates_ok: NDArray[np.bool_]

    def feasible(self, sigma_ref: float, spec: PassivePhaseSpec, tol: float = 1e-7) -> FloatArray:
        """Feasibility for eq. (11) with σ_ref [rad] (tolerance ``tol`` rad)."""
        ok = self.ended & self.has_root & self.rates_ok & (self.sigma_min >= sigma_ref - tol)
        ok &= (self.p_cyc > 0.0) & (self.p_cyc < spec.traction_power_mean)
        if spec.require_positive_tension:
            ok &= self.tension_min >= -tol
        return ok


def _solve_alpha(
    model: KiteModel,
    fast: _FastPolar,
    theta: FloatArray,
    dtheta: FloatArray,
    r: FloatArray,
    dr: FloatArray,
    wind: tuple[float, float, float],
    bracket: tuple[float, float],
    guess: FloatArray | None = None,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Root of F_θ(α) = 0 in the bracket (vectorised).

    With ``guess`` (e.g. the previous slot's α), plain Newton from it first;
    the points where it does not converge inside the bracket, and every point
    without a guess, get a safeguarded Newton on the bracket (bisection where
    Newton leaves it). A point has a root if F_θ changes sign on the bracket or
    Newton converged inside it.
    """
    p = model.params
    tol_abs, tol_rel = 1e-15, 1e-13

    def f_and_slope(a: FloatArray, k: NDArray[np.intp] | slice) -> tuple[FloatArray, FloatArray]:
        cl, dcl, cd, dcd = fast(a)
        fb = force_balance(p, lambda _a: (cl, cd), theta[k], dtheta[k], r[k], dr[k], wind, alpha=a)
        qa = 0.5 * p.rho_air * p.area * fb.airspeed**2
        n_xz = np.sqrt(fb.we_theta**2 + fb.we_r**2)
        slope = qa * (dcd * fb.we_theta / fb.airspeed - dcl * fb.we_r / n_xz)
        return fb.f_theta, slope

    x_out = np.full_like(theta, 0.5 * (bracket[0] + bracket[1]))
    root_out = np.zeros(theta.shape, dtype=bool)
    todo = np.arange(theta.size)
    if guess is not None:
        x = np.clip(np.where(np.isfinite(guess), guess, 0.0), bracket[0], bracket[1])
        converged = np.zeros(theta.size, dtype=bool)
        for _ in range(8):
            fx, dfx = f_and_slope(x, slice(None))
            with np.errstate(divide="ignore", invalid="ignore"):
                x_new = x - fx / dfx
            ok = np.isfinite(x_new) & (x_new > bracket[0]) & (x_new < bracket[1])
            converged = ok & (np.abs(x_new - x) <= tol_abs + tol_rel * np.abs(x))
            x = np.where(ok, x_new, x)
            if np.all(converged):
                break
        x_out[converged] = x[converged]
        root_out[converged] = True
        todo = np.flatnonzero(~converged)
        if todo.size == 0:
            return x_out, root_out

    k = todo
    lo = np.full(k.size, bracket[0])
    hi = np.full(k.size, bracket[1])
    f_ends, _ = f_and_slope(np.concatenate([lo, hi]), np.concatenate([k, k]))
    f_lo, f_hi = f_ends[: k.size], f_ends[k.size :]
    has_root = np.sign(f_lo) * np.sign(f_hi) <= 0.0
    # orient so that f(lo) >= 0 >= f(hi)
    flip = f_lo < 0.0
    lo, hi = np.where(flip, hi, lo), np.where(flip, lo, hi)
    # start from the secant point
    denom = np.where(f_lo - f_hi == 0.0, 1.0, f_lo - f_hi)
    x = np.clip(bracket[0] + (bracket[1] - bracket[0]) * f_lo / denom, bracket[0], bracket[1])
    x = np.where(has_root, x, 0.5 * (bracket[0] + bracket[1]))
    for _ in range(60):
        fx, dfx = f_and_slope(x, k)
        pos = fx > 0.0
        lo = np.where(pos, x, lo)
        hi = np.where(pos, hi, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        inside = (newton - lo) * (newton - hi) <= 0.0
        x_new = np.where(inside & np.isfinite(newton), newton, 0.5 * (lo + hi))
        done = np.abs(x_new - x) <= tol_abs + tol_rel * np.abs(x)
        x = x_new
        if np.all(done | ~has_root):
            break
    x_out[k] = x
    root_out[k] = has_root
    return x_out, root_out


def evaluate_slots(
    model: KiteModel,
    spec: PassivePhaseSpec,
    omega: Sequence[float] | FloatArray,
    alpha_crit: float,
) -> SlotEvaluation:
    """Evaluate the slot model (eq. 7–10) for one or many references Ω.

    Parameters
    ----------
    model : KiteModel
        The kite model (its :class:`~orchestrator.kite.aero.polar.Polar` is used).
    spec : PassivePhaseSpec
        Slot-model settings.
    omega : array_like, shape (4,) or (K, 4)
        (γ_θ [rad/s], μ_θ [1/s], γ_r [m/s], μ_r [m/(s·rad)]). Values outside
        the box are evaluated as given (the caller checks the box).
    alpha_crit : float
        α∘ [rad] for σ.

    Returns
    -------
    SlotEvaluation
        Arrays over K (a single Ω gives K = 1).
    """
    om = np.atleast_2d(np.asarray(omega, dtype=float))
    k_count = om.shape[0]
    p_dom = spec.n_domain
    theta_slots = spec.slot_starts()
    offset = spec.theta_start - theta_slots  # θ̄ − ϑ[i] [rad]
    dtheta = om[:, 0:1] + om[:, 1:2] * offset[None, :]
    dr = om[:, 2:3] + om[:, 3:4] * offset[None, :]
    wind = (spec.nominal_wind, 0.0, 0.0)
    fast = _fast_polar(model.polar)
    r_end = spec.tether_end

    shape = (k_count, p_dom)
    nan = np.full(shape, np.nan)
    alpha, alpha0, tension, sigma, airspeed = (nan.copy() for _ in range(5))
    r_all = nan.copy()
    dt = np.zeros(shape)
    n_slots = np.zeros(k_count, dtype=np.int64)
    ended = np.zeros(k_count, dtype=bool)
    has_root = np.ones(k_count, dtype=bool)
    rates_ok = np.ones(k_count, dtype=bool)
    r = np.full(k_count, spec.tether_start)
    active = np.ones(k_count, dtype=bool)
    last_dt = np.zeros(k_count)
    lo_dr, hi_dr = spec.reel_speed_bounds
    alpha_prev = np.full(k_count, np.nan)

    for i in range(p_dom):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        th = np.full(idx.size, theta_slots[i])
        dth, drr, rr = dtheta[idx, i], dr[idx, i], r[idx]
        rates_ok[idx] &= (dth <= spec.pitch_rate_max + 1e-12) & (drr >= lo_dr - 1e-12)
        rates_ok[idx] &= drr <= hi_dr + 1e-12
        moving = dth < 0.0  # else the slot never ends: θ̇ must be negative
        safe_dth = np.where(moving, dth, -1.0)
        a, root = _solve_alpha(
            model,
            fast,
            th,
            safe_dth,
            rr,
            drr,
            wind,
            spec.alpha_bracket,
            guess=alpha_prev[idx] if i > 0 else None,
        )
        alpha_prev[idx] = a
        root &= moving
        has_root[idx] &= root
        coefficients = fast(a)
        fb = force_balance(
            model.params,
            lambda _a, c=coefficients: (c[0], c[2]),
            th,
            safe_dth,
            rr,
            drr,
            wind,
            alpha=a,
        )
        r_all[idx, i] = rr
        alpha[idx, i] = np.where(root, a, np.nan)
        alpha0[idx, i] = np.where(root, fb.alpha0, np.nan)
        tension[idx, i] = np.where(root, fb.f_r, np.nan)
        airspeed[idx, i] = fb.airspeed
        sigma[idx, i] = np.where(root, fb.airspeed / spec.nominal_wind * (a - alpha_crit), -np.inf)
        full = spec.slot_width / np.abs(safe_dth)
        step = drr * full
        finishing = ~(rr + step > r_end)
        slot_dt = np.where(finishing, (r_end - rr) / drr, full)
        dt[idx, i] = slot_dt
        n_slots[idx] = i + 1
        done = finishing | ~root
        ended[idx[finishing & root]] = True
        last_dt[idx] = slot_dt
        r[idx] = rr + step
        active[idx[done]] = False

    valid = ended & has_root
    e_mech = np.nansum(np.where(dt > 0.0, tension * dr * dt, 0.0), axis=1)
    energy = spec.energy_factor * e_mech
    dt_p = dt.sum(axis=1)
    p_cyc = np.where(
        valid, (spec.traction_energy + energy) / (spec.traction_duration + dt_p), np.nan
    )
    last = np.maximum(n_slots - 1, 0)
    rows = np.arange(k_count)
    theta_end = np.where(valid, theta_slots[last] - np.abs(dtheta[rows, last]) * last_dt, np.nan)
    reached = dt > 0.0
    sigma_min = np.where(valid, np.min(np.where(reached, sigma, np.inf), axis=1), -np.inf)
    sigma_min = np.where(has_root, sigma_min, -np.inf)
    tension_min = np.where(valid, np.min(np.where(reached, tension, np.inf), axis=1), np.nan)
    return SlotEvaluation(
        omega=om,
        theta=np.broadcast_to(theta_slots, shape).copy(),
        dtheta=dtheta,
        dr=dr,
        r=r_all,
        alpha=alpha,
        alpha0=alpha0,
        tension=tension,
        sigma=sigma,
        airspeed=airspeed,
        dt=dt,
        n_slots=n_slots,
        ended=ended,
        has_root=has_root,
        p_cyc=p_cyc,
        dt_p=np.where(valid, dt_p, np.nan),
        theta_end=theta_end,
        sigma_min=sigma_min,
        tension_min=tension_min,
        energy_passive=np.where(valid, energy, np.nan),
        rates_ok=rates_ok,
    )


#: Points per axis (γ_θ, μ_θ, γ_r, μ_r) of the coarse grid at density 1.
GRID_SHAPE = (10, 6, 8, 6)


def coarse_grid(
    spec: PassivePhaseSpec, density: int = 1, shape: tuple[int, int, int, int] = GRID_SHAPE
) -> FloatArray:
    """Structured grid over the Ω box for the global pass.

    Parameters
    ----------
    spec : PassivePhaseSpec
        Supplies the box.
    density : int, optional
        Multiplies the points per axis: 1 (default) gives ``shape``.
    shape : tuple of 4 int, optional
        Points per axis at density 1 (default :data:`GRID_SHAPE`, 2880 points).

    Returns
    -------
    ndarray (K, 4)
        Grid points (SI); the slope axes are denser near 0, where optima lie.
    """
    if density < 1:
        raise OptimizerError("density", density, "must be >= 1")
    if len(shape) != 4 or min(shape) < 2:
        raise OptimizerError("shape", shape, "must be 4 axis sizes >= 2")
    lb, ub = spec.lower_bounds, spec.upper_bounds

    def axis(lo: float, hi: float, n: int, toward: float) -> FloatArray:
        u = np.linspace(0.0, 1.0, n)
        if toward == lo:
            return lo + (hi - lo) * u**2
        return hi - (hi - lo) * u**2

    g_th = np.linspace(lb[0], ub[0], shape[0] * density)
    m_th = axis(lb[1], ub[1], shape[1] * density, lb[1])
    g_r = np.linspace(lb[2], ub[2], shape[2] * density)
    m_r = axis(lb[3], ub[3], shape[3] * density, ub[3])
    mesh = np.meshgrid(g_th, m_th, g_r, m_r, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


# -- the NLP ------------------------------------------------------------------------

# Decision variables are scaled to the paper's units (well conditioned):
# z = [γ_θ deg/s, μ_θ 1/s, γ_r m/s, μ_r m/(s deg), α[1..p] deg].
_OMEGA_TO_SCALED = np.array([1.0 / DEG, 1.0, 1.0, DEG])
_FORCE_SCALE = 100.0  # N, F_θ residual scaling
_POWER_SCALE = 1e3  # W
_END_ACTIVE = 1e-3  # m, end-of-phase bound taken as active
# a pending fixed-n solve of the walk: (n, start z, value it must beat, warm multipliers)
_WalkItem = tuple[int, FloatArray, float, "tuple[FloatArray, FloatArray] | None"]


@dataclass(frozen=True)
class OptimizerResult:
    """Optimised reference Ω and its slot trajectory (SI units).

    Attributes
    ----------
    alpha_crit, sigma_ref : float
        α∘ and σ_ref [rad].
    gamma_theta : float
        γ_θ [rad/s].
    mu_theta : float
        μ_θ [1/s].
    gamma_r : float
        γ_r [m/s].
    mu_r : float
        μ_r [m/(s·rad)].
    p_cyc : float
        Cycle power P_cyc [W].
    dtheta_ref_start, dtheta_ref_end : float
        θ̇_ref in the first and the last slot [rad/s].
    dr_ref_start, dr_ref_end : float
        ṙ_ref in the first and the last slot [m/s].
    theta_end : float
        θ̲ [rad], where r reaches r̲.
    dt_p : float
        Δt_p [s].
    sigma_min : float
        Smallest σ[i] [rad].
    tension_min : float
        Smallest T[i] [N].
    energy_passive : float
        Electric energy of the passive phase (negative: spent) [J].
    n_slots : int
        n, the slot in which the phase ends.
    slots : SlotEvaluation
        The slot model at Ω (K = 1).
    spec : PassivePhaseSpec
    feasible : bool
        σ_min ≥ σ_ref and every constraint holds (False only for the best-σ
        trajectory carried by :class:`InfeasibleError`).
    stats : dict
        Solver statistics: ``time_s``, ``nlp_solves``, ``starts``,
        ``grid_points``, ``grid_best_p_cyc_W``, ``n_tried``.
    """

    alpha_crit: float
    sigma_ref: float
    gamma_theta: float
    mu_theta: float
    gamma_r: float
    mu_r: float
    p_cyc: float
    dtheta_ref_start: float
    dtheta_ref_end: float
    dr_ref_start: float
    dr_ref_end: float
    theta_end: float
    dt_p: float
    sigma_min: float
    tension_min: float
    energy_passive: float
    n_slots: int
    slots: SlotEvaluation = field(repr=False)
    spec: PassivePhaseSpec = field(repr=False)
    feasible: bool = True
    stats: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)

    @property
    def omega(self) -> tuple[float, float, float, float]:
        """Ω = (γ_θ [rad/s], μ_θ [1/s], γ_r [m/s], μ_r [m/(s·rad)])."""
        return (self.gamma_theta, self.mu_theta, self.gamma_r, self.mu_r)

    def to_json_dict(self) -> dict[str, float]:
        """The issue's JSON object (paper units: deg, deg/s, kW, m/s, s).

        Returns
        -------
        dict of str to float
            Exactly the keys of :data:`JSON_KEYS`, in that order.
        """
        values = (
            self.gamma_theta / DEG,
            self.mu_theta,
            self.gamma_r,
            self.mu_r * DEG,
            self.p_cyc / 1e3,
            self.dtheta_ref_start / DEG,
            self.dtheta_ref_end / DEG,
            self.dr_ref_start,
            self.dr_ref_end,
            self.theta_end / DEG,
            self.dt_p,
            self.sigma_min / DEG,
        )
        return {k: float(v) for k, v in zip(JSON_KEYS, values, strict=True)}

    def to_reference_json(self) -> dict[str, float]:
        """What ``kitecosim optimize --json`` writes: the row (:data:`ROW_KEYS`, deg) that
        defines the reference, then :meth:`to_json_dict`."""
        row = (self.alpha_crit / DEG, self.sigma_ref / DEG)
        return {**dict(zip(ROW_KEYS, map(float, row), strict=True)), **self.to_json_dict()}


def _result_from_evaluation(
    ev: SlotEvaluation,
    alpha_crit: float,
    sigma_ref: float,
    spec: PassivePhaseSpec,
    feasible: bool,
    stats: dict[str, Any],
) -> OptimizerResult:
    n = int(ev.n_slots[0])
    last = max(n - 1, 0)
    om = ev.omega[0]
    return OptimizerResult(
        alpha_crit=alpha_crit,
        sigma_ref=sigma_ref,
        gamma_theta=float(om[0]),
        mu_theta=float(om[1]),
        gamma_r=float(om[2]),
        mu_r=float(om[3]),
        p_cyc=float(ev.p_cyc[0]),
        dtheta_ref_start=float(ev.dtheta[0, 0]),
        dtheta_ref_end=float(ev.dtheta[0, last]),
        dr_ref_start=float(ev.dr[0, 0]),
        dr_ref_end=float(ev.dr[0, last]),
        theta_end=float(ev.theta_end[0]),
        dt_p=float(ev.dt_p[0]),
        sigma_min=float(ev.sigma_min[0]),
        tension_min=float(ev.tension_min[0]),
        energy_passive=float(ev.energy_passive[0]),
        n_slots=n,
        slots=ev,
        spec=spec,
        feasible=feasible,
        stats=stats,
    )


class SlotOptimizer:
    """The slot-model NLP of eq. (11), built once, solved for any (α∘, σ_ref, n).

    Parameters
    ----------
    polar : Polar
        Lift/drag polar.
    spec : PassivePhaseSpec, optional
        Slot-model settings (paper values).
    params : KiteParameters, optional
        Kite parameters (paper values).
    ipopt_options : dict, optional
        Extra IPOPT options (merged over quiet, tol 1e-10 defaults).

    Notes
    -----
    NLP parameters: ``[α∘ (deg), σ_ref (deg), active[1..p], last[1..p]]``;
    ``active`` and ``last`` are 0/1 masks of the slots 1…n and of slot n. In
    the slots after n the angle is pinned (``α = 0``) and every constraint is
    multiplied by 0, so one NLP serves every n. Per α window (``fast`` and
    ``bracket``, see :class:`PassivePhaseSpec`) the expressions are built once
    on first use, with up to three solvers: ``power`` (maximise P_cyc s.t.
    σ[i] ≥ σ_ref), ``power_warm`` (the same, warm-started from multipliers) and
    ``sigma`` (maximise s s.t. σ[i] ≥ s: the best σ reachable). Building takes
    about 1 s per solver; :func:`get_optimizer` caches the optimiser.
    """

    def __init__(
        self,
        polar: Polar,
        spec: PassivePhaseSpec | None = None,
        params: KiteParameters | None = None,
        ipopt_options: dict[str, Any] | None = None,
    ) -> None:
        self.spec = PassivePhaseSpec() if spec is None else spec
        s = self.spec
        lo, hi = s.alpha_bracket
        if not (polar.alpha_min <= lo and hi <= polar.alpha_max):
            raise OptimizerError(
                "alpha_bracket",
                (math.degrees(lo), math.degrees(hi)),
                "must lie inside the polar range",
            )
        fast = s.fast_alpha_window
        if not (lo <= fast[0] < fast[1] <= hi):
            raise OptimizerError(
                "fast_alpha_window",
                (math.degrees(fast[0]), math.degrees(fast[1])),
                "must lie inside alpha_bracket",
            )
        self.model = KiteModel(polar, params, window=(lo, hi))
        self.params = self.model.params
        self.n_domain = s.n_domain
        self._ipopt_options = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.tol": 1e-10,
            "ipopt.acceptable_tol": 1e-7,
            "ipopt.max_iter": 300,
            "ipopt.mu_strategy": "adaptive",
            # the box of Ω is part of the problem (eq. 11): no relaxed bounds
            "ipopt.bound_relax_factor": 0.0,
            **(ipopt_options or {}),
        }
        # NLPs per α window ("fast" and "bracket"), built on first use
        self._nlps: dict[str, _SlotNlp] = {}
        self._window_fallbacks = 0
        # bounds of the whole-bracket problem (start points are clipped to them)
        self._lbx = np.concatenate(
            [s.lower_bounds * _OMEGA_TO_SCALED, np.full(self.n_domain, lo / DEG)]
        )
        self._ubx = np.concatenate(
            [s.upper_bounds * _OMEGA_TO_SCALED, np.full(self.n_domain, hi / DEG)]
        )

    # .. construction ..................................................................

    def _nlp(self, window: str) -> _SlotNlp:
        """The slot NLP on the α window ``"fast"`` or ``"bracket"`` (built once)."""
        if window not in self._nlps:
            if window == "fast":
                bounds = self.spec.fast_alpha_window
            elif window == "bracket":
                bounds = self.spec.alpha_bracket
            else:
                raise OptimizerError("window", window, "must be 'fast' or 'bracket'")
            self._nlps[window] = self._build(bounds, window)
        return self._nlps[window]

    def _build(self, bounds: tuple[float, float], name: str) -> _SlotNlp:
        s = self.spec
        p_dom = self.n_domain
        z = ca.SX.sym("z", 4 + p_dom)
        sig_var = ca.SX.sym("s")  # only in the max-sigma NLP (deg)
        par = ca.SX.sym("par", 2 + 2 * p_dom)
        alpha_crit_deg, sigma_ref_deg = par[0], par[1]
        active = par[2 : 2 + p_dom]
        last = par[2 + p_dom :]
        g_th, m_th, g_r, m_r = z[0], z[1], z[2], z[3]
        slot_width_deg = s.slot_width / DEG
        theta_bar_deg = s.theta_start / DEG
        wind = (s.nominal_wind, 0.0, 0.0)
        r_end = s.tether_end
        coef = CasadiPolar(self.model.polar, bounds).coefficients

        r = s.tether_start
        energy = 0
        duration = 0
        g_balance, g_sigma, g_tension = [], [], []
        dth_last = 0
        dr_last = 0
        end_start = 0
        end_stop = 0
        for i in range(p_dom):
            off_deg = i * slot_width_deg
            theta = (theta_bar_deg - off_deg) * DEG
            dth_deg_raw = g_th + m_th * off_deg
            dr_raw = g_r + m_r * off_deg
            # after slot n the rates are replaced by harmless values (no 1/0)
            dth_deg = active[i] * dth_deg_raw + (1 - active[i]) * (-1.0)
            dr = active[i] * dr_raw + (1 - active[i]) * (-1.0)
            a_deg = z[4 + i]
            fb = force_balance(
                self.params,
                coef,
                theta,
                dth_deg * DEG,
                r,
                dr,
                wind,
                alpha=a_deg * DEG,
                xp=CASADI_MATH,
            )
            full_dt = slot_width_deg / (-dth_deg)
            step = dr * full_dt
            slot_dt = (active[i] - last[i]) * full_dt + last[i] * (r_end - r) / dr
            energy = energy + fb.f_r * dr * slot_dt
            duration = duration + slot_dt
            g_balance.append(active[i] * fb.f_theta / _FORCE_SCALE + (1 - active[i]) * a_deg)
            sigma_deg = fb.airspeed / s.nominal_wind * (a_deg - alpha_crit_deg)
            g_sigma.append(active[i] * (sigma_deg - sigma_ref_deg))
            g_tension.append(active[i] * fb.f_r / _FORCE_SCALE)
            dth_last = dth_last + last[i] * dth_deg_raw
            dr_last = dr_last + last[i] * dr_raw
            end_start = end_start + last[i] * (r - r_end)
            end_stop = end_stop + last[i] * (r + step - r_end)
            r = r + step
        p_cyc = (s.traction_energy + s.energy_factor * energy) / (s.traction_duration + duration)
        p_kw = p_cyc / _POWER_SCALE

        g_common = [
            ca.vertcat(*g_balance),
            ca.vertcat(dth_last, dr_last, end_start, end_stop, p_kw),
        ]
        lbg_common = [np.zeros(p_dom)]
        ubg_common = [np.zeros(p_dom)]
        lbg_common.append(np.array([-np.inf, s.reel_speed_bounds[0], 0.0, -np.inf, 0.0]))
        ubg_common.append(
            np.array(
                [
                    s.pitch_rate_max / DEG,
                    s.reel_speed_bounds[1],
                    np.inf,
                    0.0,
                    s.traction_power_mean / _POWER_SCALE,
                ]
            )
        )
        if s.require_positive_tension:
            g_common.append(ca.vertcat(*g_tension))
            lbg_common.append(np.zeros(p_dom))
            ubg_common.append(np.full(p_dom, np.inf))

        g_power = ca.vertcat(*g_common, ca.vertcat(*g_sigma))
        # max-sigma: x = [z, s], constraints σ_i − s >= 0 (σ_ref not used)
        sigma_rows = [
            g_sigma[i] + active[i] * sigma_ref_deg - active[i] * sig_var for i in range(p_dom)
        ]
        g_sig = ca.vertcat(*g_common, ca.vertcat(*sigma_rows))
        lb_om = s.lower_bounds * _OMEGA_TO_SCALED
        ub_om = s.upper_bounds * _OMEGA_TO_SCALED
        lo, hi = bounds
        return _SlotNlp(
            name=name,
            power={"x": z, "p": par, "f": -p_kw, "g": g_power},
            sigma={"x": ca.vertcat(z, sig_var), "p": par, "f": -sig_var, "g": g_sig},
            lbx=np.concatenate([lb_om, np.full(p_dom, lo / DEG)]),
            ubx=np.concatenate([ub_om, np.full(p_dom, hi / DEG)]),
            lbg=np.concatenate([*lbg_common, np.zeros(p_dom)]),
            ubg=np.concatenate([*ubg_common, np.full(p_dom, np.inf)]),
            sigma_of_z=ca.Function("sigma_rows", [z, par], [ca.vertcat(*g_sigma)]),
        )

    # .. solving ........................................................................

    #: IPOPT settings of the warm-started solves (a neighbouring slot count from a
    #: converged solution and its multipliers): start close to the central path.
    _WARM_OPTIONS: dict[str, Any] = {
        "ipopt.warm_start_init_point": "yes",
        "ipopt.mu_init": 1e-6,
        "ipopt.warm_start_bound_push": 1e-8,
        "ipopt.warm_start_bound_frac": 1e-8,
        "ipopt.warm_start_slack_bound_push": 1e-8,
        "ipopt.warm_start_slack_bound_frac": 1e-8,
        "ipopt.warm_start_mult_bound_push": 1e-8,
    }

    def _solver(self, kind: str, window: str = "bracket") -> Any:
        """IPOPT solver ``power``, ``power_warm`` or ``sigma`` on a window (built on first use)."""
        nlp = self._nlp(window)
        if kind not in nlp.solvers:
            name = f"passive_{kind}_{window}"
            if kind == "power":
                nlp.solvers[kind] = ca.nlpsol(name, "ipopt", nlp.power, self._ipopt_options)
            elif kind == "power_warm":
                nlp.solvers[kind] = ca.nlpsol(
                    name, "ipopt", nlp.power, {**self._ipopt_options, **self._WARM_OPTIONS}
                )
            elif kind == "sigma":
                nlp.solvers[kind] = ca.nlpsol(name, "ipopt", nlp.sigma, self._ipopt_options)
            else:
                raise OptimizerError("solver", kind, "must be power, power_warm or sigma")
        return nlp.solvers[kind]

    def _params(self, alpha_crit: float, sigma_ref: float, n: int) -> FloatArray:
        p_dom = self.n_domain
        active = (np.arange(p_dom) < n).astype(float)
        last = (np.arange(p_dom) == n - 1).astype(float)
        return np.concatenate([[alpha_crit / DEG, sigma_ref / DEG], active, last])

    def _z_from_evaluation(self, ev: SlotEvaluation, row: int, n: int) -> FloatArray:
        """NLP start vector from a numpy evaluation (α of unreached slots: nearby)."""
        z0 = np.zeros(4 + self.n_domain)
        z0[:4] = ev.omega[row] * _OMEGA_TO_SCALED
        lo, hi = self.spec.alpha_bracket
        a = ev.alpha[row, :n] / DEG
        finite = np.flatnonzero(np.isfinite(a))
        fill = a[finite[-1]] if finite.size else 0.5 * (lo + hi) / DEG
        z0[4 : 4 + n] = np.clip(np.where(np.isfinite(a), a, fill), lo / DEG, hi / DEG)
        return np.clip(z0, self._lbx, self._ubx)

    @staticmethod
    def _z_for_n(z: FloatArray, n_from: int, n_to: int) -> FloatArray:
        """Warm start for slot count ``n_to`` from a solution at ``n_from``."""
        z1 = z.copy()
        if n_to > n_from:
            z1[4 + n_from : 4 + n_to] = z[4 + n_from - 1]  # new slots start at the last α
        else:
            z1[4 + n_to :] = 0.0
        return z1

    def _solve_z(
        self,
        alpha_crit: float,
        sigma_ref: float,
        n: int,
        z0: FloatArray,
        maximise: str,
        multipliers: tuple[FloatArray, FloatArray] | None = None,
    ) -> tuple[FloatArray, float, bool, FloatArray]:
        """Solve on the fast α window; again on the whole bracket if an α sits on
        a fast-window bound (that bound would then be an artificial constraint)."""
        out = self._solve_on(alpha_crit, sigma_ref, n, z0, maximise, multipliers, "fast")
        z = out[0]
        lo, hi = (math.degrees(b) for b in self.spec.fast_alpha_window)
        a = z[4 : 4 + n]
        if np.any(a <= lo + 1e-6) or np.any(a >= hi - 1e-6):
            self._window_fallbacks += 1
            out = self._solve_on(alpha_crit, sigma_ref, n, z0, maximise, None, "bracket")
        return out

    def _solve_on(
        self,
        alpha_crit: float,
        sigma_ref: float,
        n: int,
        z0: FloatArray,
        maximise: str,
        multipliers: tuple[FloatArray, FloatArray] | None,
        window: str,
    ) -> tuple[FloatArray, float, bool, FloatArray]:
        nlp = self._nlp(window)
        par = self._params(alpha_crit, sigma_ref, n)
        z0 = np.clip(z0, nlp.lbx, nlp.ubx)
        self._last_multipliers: tuple[FloatArray, FloatArray] | None = None
        if maximise == "power":
            bounds = {"lbx": nlp.lbx, "ubx": nlp.ubx, "lbg": nlp.lbg, "ubg": nlp.ubg}
            if multipliers is None:
                solver = self._solver("power", window)
                sol = solver(x0=z0, p=par, **bounds)
            else:
                solver = self._solver("power_warm", window)
                sol = solver(x0=z0, p=par, lam_x0=multipliers[0], lam_g0=multipliers[1], **bounds)
            stats = solver.stats()
            self._last_stats = stats
            z = np.asarray(sol["x"]).ravel()
            value = -float(sol["f"]) * _POWER_SCALE
            self._last_multipliers = (
                np.asarray(sol["lam_x"]).ravel(),
                np.asarray(sol["lam_g"]).ravel(),
            )
        elif maximise == "sigma":
            # start value of s: the smallest σ of the reached slots [deg]
            rows = np.asarray(nlp.sigma_of_z(z0, par)).ravel()[:n]
            s0 = float(rows.min()) + sigma_ref / DEG
            solver = self._solver("sigma", window)
            sol = solver(
                x0=np.append(z0, s0),
                p=par,
                lbx=np.append(nlp.lbx, -90.0),
                ubx=np.append(nlp.ubx, 90.0),
                lbg=nlp.lbg,
                ubg=nlp.ubg,
            )
            stats = solver.stats()
            z = np.asarray(sol["x"]).ravel()[:-1]
            value = -float(sol["f"]) * DEG
        else:
            raise OptimizerError("maximise", maximise, "must be 'power' or 'sigma'")
        z = np.clip(z, nlp.lbx, nlp.ubx)
        ok = stats["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        return z, value, ok, np.asarray(sol["g"]).ravel()

    def solve_fixed_n(
        self,
        alpha_crit: float,
        sigma_ref: float,
        n: int,
        omega0: Sequence[float],
        *,
        maximise: str = "power",
    ) -> tuple[FloatArray, float, bool, FloatArray]:
        """Solve the NLP for a fixed slot count from a start Ω.

        Parameters
        ----------
        alpha_crit, sigma_ref : float
            α∘, σ_ref [rad].
        n : int
            Slot count, 1…p.
        omega0 : sequence of 4 float
            Start Ω (SI).
        maximise : str, optional
            ``"power"`` (eq. 11) or ``"sigma"`` (the best σ reachable).

        Returns
        -------
        omega : ndarray (4,)
            Solution Ω (SI), inside the box.
        value : float
            P_cyc [W] (power) or the smallest σ [rad] (sigma).
        success : bool
            IPOPT reported success (or acceptable level).
        g : ndarray
            Constraint values at the solution (scaled as built).

        Raises
        ------
        OptimizerError
            If n is outside 1…p or ``maximise`` is unknown.
        """
        if not 1 <= n <= self.n_domain:
            raise OptimizerError("n", n, f"must lie in 1..{self.n_domain}")
        ev = evaluate_slots(self.model, self.spec, omega0, alpha_crit)
        z, value, ok, g = self._solve_z(
            alpha_crit, sigma_ref, n, self._z_from_evaluation(ev, 0, n), maximise
        )
        return self._omega_of(z), value, ok, g

    def _omega_of(self, z: FloatArray) -> FloatArray:
        return np.clip(z[:4] / _OMEGA_TO_SCALED, self.spec.lower_bounds, self.spec.upper_bounds)

    def _end_activity(self, g: FloatArray) -> tuple[bool, bool]:
        """(start bound active, stop bound active) of the end-of-phase pair.

        Active means within 1 mm of tether: at a kink of P_cyc between n and
        n ± 1 IPOPT may stop a few µm inside the bound, and trying the
        neighbour costs one warm-started solve.
        """
        base = self.n_domain
        end_start, end_stop = g[base + 2], g[base + 3]
        return bool(end_start < _END_ACTIVE), bool(end_stop > -_END_ACTIVE)

    def _nlp_feasible(self, g: FloatArray, lbg: FloatArray, ubg: FloatArray) -> bool:
        tol = 1e-6
        return bool(np.all(g >= lbg - tol) and np.all(g <= ubg + tol))

    def optimize(
        self,
        alpha_crit: float,
        sigma_ref: float,
        *,
        starts: int = 1,
        grid_density: int = 1,
    ) -> OptimizerResult:
        """Maximise P_cyc subject to σ ≥ σ_ref (eq. 11), with the global guard.

        Parameters
        ----------
        alpha_crit : float
            α∘ [rad].
        sigma_ref : float
            σ_ref [rad].
        starts : int, optional
            Number of distinct slot counts n started from (best grid point of
            each), default 1: with the grid pass, the n-walk and the n ± 1
            check, 1, 2, 3 and 8 starts reach the same optimum on all 15
            Table 1 rows (docs/optimizer.md).
        grid_density : int, optional
            Density of the coarse grid (:func:`coarse_grid`).

        Returns
        -------
        OptimizerResult
            Re-evaluated with the numpy slot model; ``stats`` holds timings.

        Raises
        ------
        InfeasibleError
            If no Ω reaches σ_ref; carries the best σ and its trajectory.
        OptimizerError
            On invalid arguments.
        SolverError
            If no NLP solve converges to a verified optimum (with the best
            grid point for diagnosis; not seen on the paper's rows).
        """
        if not math.isfinite(alpha_crit) or not math.isfinite(sigma_ref):
            raise OptimizerError("alpha_crit/sigma_ref", (alpha_crit, sigma_ref), "must be finite")
        if starts < 1:
            raise OptimizerError("starts", starts, "must be >= 1")
        t0 = time.perf_counter()
        spec = self.spec
        grid = coarse_grid(spec, grid_density)
        ev = evaluate_slots(self.model, spec, grid, alpha_crit)
        feas = ev.feasible(sigma_ref, spec)
        stats: dict[str, Any] = {"grid_points": int(grid.shape[0]), "nlp_solves": 0, "n_tried": []}
        fallbacks_before = self._window_fallbacks
        stats["grid_best_p_cyc_W"] = float(np.max(ev.p_cyc[feas])) if np.any(feas) else None

        seeds: list[tuple[int, FloatArray]] = []
        if np.any(feas):
            order = np.argsort(-np.where(feas, ev.p_cyc, -np.inf))
            seen: set[int] = set()
            for k in order:
                if not feas[k]:
                    break
                n = int(ev.n_slots[k])
                if n in seen:
                    continue
                seen.add(n)
                seeds.append((n, self._z_from_evaluation(ev, int(k), n)))
                if len(seeds) >= starts:
                    break
        else:
            best_sigma = self._max_sigma(alpha_crit, sigma_ref, ev, stats)
            if best_sigma is None or best_sigma[1] < sigma_ref - 1e-7:
                stats["time_s"] = time.perf_counter() - t0
                best = None
                sigma_best = -math.inf
                if best_sigma is not None:
                    fin = evaluate_slots(
                        self.model, spec, self._omega_of(best_sigma[2]), alpha_crit
                    )
                    best = _result_from_evaluation(fin, alpha_crit, sigma_ref, spec, False, stats)
                    sigma_best = best.sigma_min
                raise InfeasibleError(alpha_crit, sigma_ref, sigma_best, best)
            seeds.append((best_sigma[0], best_sigma[2]))

        # solutions[n] = (P_cyc [W], z) of every successful fixed-n solve
        solutions: dict[int, tuple[float, FloatArray]] = {}
        for n0, z0 in seeds:
            self._walk_n(alpha_crit, sigma_ref, n0, z0, solutions, stats)
        # separate local optima may sit at n ± 1 of the best: try them too
        if solutions:
            n_best = max(solutions, key=lambda m: solutions[m][0])
            z_best = solutions[n_best][1]
            for m in (n_best - 1, n_best + 1):
                if 1 <= m <= self.n_domain and m not in solutions:
                    self._walk_n(
                        alpha_crit, sigma_ref, m, self._z_for_n(z_best, n_best, m), solutions, stats
                    )
        stats["starts"] = len(seeds)
        stats["window_fallbacks"] = self._window_fallbacks - fallbacks_before
        # verify with the numpy slot model, best first
        ranked = sorted(solutions.items(), key=lambda kv: -kv[1][0])
        for _, (_, z) in ranked:
            final = evaluate_slots(self.model, spec, self._omega_of(z), alpha_crit)
            if final.feasible(sigma_ref, spec, tol=1e-6)[0]:
                stats["time_s"] = time.perf_counter() - t0
                return _result_from_evaluation(final, alpha_crit, sigma_ref, spec, True, stats)
        # every NLP failed: report it, with the best feasible grid point for reference
        final = evaluate_slots(self.model, spec, self._omega_of(seeds[0][1]), alpha_crit)
        stats["time_s"] = time.perf_counter() - t0
        ok = bool(final.feasible(sigma_ref, spec, tol=1e-6)[0])
        raise SolverError(
            alpha_crit,
            sigma_ref,
            stats["nlp_solves"],
            _result_from_evaluation(final, alpha_crit, sigma_ref, spec, ok, stats),
        )

    def _walk_n(
        self,
        alpha_crit: float,
        sigma_ref: float,
        n0: int,
        z0: FloatArray,
        solutions: dict[int, tuple[float, FloatArray]],
        stats: dict[str, Any],
    ) -> None:
        """Solve at n0, then move n while an end bound is active and it pays.

        A slot count already solved (from another start) ends the walk there.
        """
        queue: list[_WalkItem] = [(n0, z0, -math.inf, None)]
        while queue:
            n, z_start, value_before, mult = queue.pop(0)
            if not 1 <= n <= self.n_domain or n in solutions:
                continue
            z, value, success, g = self._solve_z(alpha_crit, sigma_ref, n, z_start, "power", mult)
            stats["nlp_solves"] += 1
            stats["n_tried"].append(n)
            if mult is not None and not success:  # a warm start gone wrong: retry cold
                z, value, success, g = self._solve_z(alpha_crit, sigma_ref, n, z_start, "power")
                stats["nlp_solves"] += 1
            nlp = self._nlp("fast")
            if not (success or self._nlp_feasible(g, nlp.lbg, nlp.ubg)):
                continue
            solutions[n] = (value, z)
            mult_n = self._last_multipliers
            if value > value_before + 1e-9 * abs(value):
                start_active, stop_active = self._end_activity(g)
                if start_active:
                    queue.append((n - 1, self._z_for_n(z, n, n - 1), value, mult_n))
                if stop_active:
                    queue.append((n + 1, self._z_for_n(z, n, n + 1), value, mult_n))

    def _max_sigma(
        self,
        alpha_crit: float,
        sigma_ref: float,
        ev: SlotEvaluation,
        stats: dict[str, Any],
    ) -> tuple[int, float, FloatArray] | None:
        """The best σ_min reachable: NLPs from the grid's best-σ points.

        Returns
        -------
        tuple or None
            ``(n, σ_min [rad], z)`` of the best solve (verified with the numpy
            slot model), or None if no grid point gives a complete trajectory.
        """
        candidates = ev.ended & ev.has_root & ev.rates_ok
        score = np.where(candidates, ev.sigma_min, -np.inf)
        order = np.argsort(-score)
        tried: set[int] = set()
        best: tuple[int, float, FloatArray] | None = None
        for k in order[:200]:
            if not np.isfinite(score[k]):
                break
            n = int(ev.n_slots[k])
            if n in tried:
                continue
            tried.add(n)
            z0 = self._z_from_evaluation(ev, int(k), n)
            for m in (n - 1, n, n + 1):
                if not 1 <= m <= self.n_domain:
                    continue
                z, _, _, _ = self._solve_z(
                    alpha_crit, sigma_ref, m, self._z_for_n(z0, n, m), "sigma"
                )
                stats["nlp_solves"] += 1
                chk = evaluate_slots(self.model, self.spec, self._omega_of(z), alpha_crit)
                if not (chk.ended & chk.has_root & chk.rates_ok)[0]:
                    continue
                val = float(chk.sigma_min[0])
                if best is None or val > best[1]:
                    best = (int(chk.n_slots[0]), val, z)
            if len(tried) >= 3:
                break
        if best is None and np.isfinite(score[order[0]]):
            k = int(order[0])
            n = int(ev.n_slots[k])
            best = (n, float(score[k]), self._z_from_evaluation(ev, k, n))
        return best


@dataclass(eq=False)
class _SlotNlp:
    """One slot NLP (on one α window) and its solvers."""

    name: str
    power: dict[str, Any]
    sigma: dict[str, Any]
    lbx: FloatArray
    ubx: FloatArray
    lbg: FloatArray
    ubg: FloatArray
    sigma_of_z: Any
    solvers: dict[str, Any] = field(default_factory=dict)


_CACHE: dict[tuple[str, PassivePhaseSpec, KiteParameters], SlotOptimizer] = {}


def get_optimizer(
    polar: Polar | str | Path | None = None,
    spec: PassivePhaseSpec | None = None,
    params: KiteParameters | None = None,
) -> SlotOptimizer:
    """A cached :class:`SlotOptimizer` (the NLP is built once per polar/spec/params).

    Parameters
    ----------
    polar : Polar or path, optional
        Polar or polar file (default :data:`DEFAULT_POLAR`). A :class:`Polar`
        object is cached by identity.
    spec : PassivePhaseSpec, optional
    params : KiteParameters, optional

    Returns
    -------
    SlotOptimizer

    Raises
    ------
    orchestrator.kite.aero.polar.PolarError
        If the polar file cannot be read.
    """
    spec = PassivePhaseSpec() if spec is None else spec
    params = KiteParameters() if params is None else params
    if isinstance(polar, Polar):
        key = (f"id:{id(polar)}", spec, params)
        if key not in _CACHE:
            _CACHE[key] = SlotOptimizer(polar, spec, params)
        return _CACHE[key]
    path = Path(DEFAULT_POLAR if polar is None else polar).resolve()
    stamp = f"{path}:{path.stat().st_mtime_ns}" if path.exists() else str(path)
    key = (stamp, spec, params)
    if key not in _CACHE:
        _CACHE[key] = SlotOptimizer(read_polar(path), spec, params)
    return _CACHE[key]


def optimize(
    alpha_crit: float,
    sigma_ref: float,
    *,
    polar: Polar | str | Path | None = None,
    spec: PassivePhaseSpec | None = None,
    params: KiteParameters | None = None,
    starts: int = 1,
    grid_density: int = 1,
) -> OptimizerResult:
    """Optimise the dive-maneuver reference (eq. 11) for α∘ and σ_ref.

    Parameters
    ----------
    alpha_crit : float
        Critical angle of attack α∘ [rad].
    sigma_ref : float
        Required robustness index σ_ref [rad].
    polar : Polar or path, optional
        Polar (default: the KitePlant default polar file).
    spec : PassivePhaseSpec, optional
        Slot-model settings (paper values).
    params : KiteParameters, optional
        Kite parameters (paper values).
    starts : int, optional
        Distinct slot counts started from (default 1).
    grid_density : int, optional
        Coarse-grid density (default 1: 2880 points).

    Returns
    -------
    OptimizerResult

    Raises
    ------
    InfeasibleError
        If no Ω reaches σ_ref (carries the best σ reachable).
    OptimizerError
        On invalid settings.
    """
    opt = get_optimizer(polar, spec, params)
    return opt.optimize(alpha_crit, sigma_ref, starts=starts, grid_density=grid_density)

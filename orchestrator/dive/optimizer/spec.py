"""Settings of the slot model and of eq. (11): :class:`PassivePhaseSpec`, and the option error."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrator.constants import DEG
from orchestrator.errors import OptimizerError
from orchestrator.kite.wind_profile import WindProfile

__all__ = ["FloatArray", "OptimizerError", "PassivePhaseSpec"]

FloatArray = NDArray[np.float64]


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
        W_n [m/s] along inertial x (10); with ``wind_profile``, W_n at its reference height.
    wind_profile : WindProfile or None
        The nominal wind's height profile W_n(z) (None: constant, ``nominal_wind`` at
        every height, the paper's). Its ``reference_speed`` must equal ``nominal_wind``
        (:meth:`with_wind_profile` sets both). Every slot sees W_n at the kite's height
        r cos θ, and σ of eq. (6) divides by that local W_n.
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
    wind_profile: WindProfile | None = None

    def __post_init__(self) -> None:
        if self.wind_profile is not None and self.wind_profile.reference_speed != self.nominal_wind:
            raise OptimizerError(
                "wind_profile",
                self.wind_profile,
                f"its reference_speed must equal nominal_wind = {self.nominal_wind!r} m/s "
                "(use PassivePhaseSpec.with_wind_profile)",
            )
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
    def profile(self) -> WindProfile:
        """W_n(z): ``wind_profile``, or the constant ``nominal_wind``."""
        if self.wind_profile is None:
            return WindProfile.constant(self.nominal_wind)
        return self.wind_profile

    def with_wind_profile(self, profile: WindProfile) -> PassivePhaseSpec:
        """This spec under the profile ``profile`` (``nominal_wind`` its reference speed);
        a constant profile gives the spec without one (the same cache key as before)."""
        wind = float(profile.reference_speed)
        return dataclasses.replace(
            self, nominal_wind=wind, wind_profile=None if profile.is_constant else profile
        )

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

    def passive_energy(self, mechanical: Any) -> Any:
        """Electric energy of the passive phase, ``k Σ T ṙ δt`` [J], from the mechanical [J]."""
        return self.energy_factor * mechanical

    def cycle_power(self, mechanical: Any, duration: Any) -> Any:
        """P_cyc of eq. (7)/(11): ``(E_t + k E_mech)/(Δt_t + Δt_p)`` [W].

        Parameters
        ----------
        mechanical : float, ndarray or casadi expression
            ``Σ T[i] ṙ[i] δt[i]`` of the passive phase [J] (negative: reel-in); the
            numpy slot model and the NLP both compute P_cyc here.
        duration : float, ndarray or casadi expression
            Δt_p [s].

        Returns
        -------
        float, ndarray or casadi expression
            P_cyc [W].
        """
        return (self.traction_energy + self.passive_energy(mechanical)) / (
            self.traction_duration + duration
        )

    def _omega_bounds(self, end: int) -> FloatArray:
        return np.array(
            [
                self.gamma_theta_bounds[end],
                self.mu_theta_bounds[end],
                self.gamma_r_bounds[end],
                self.mu_r_bounds[end],
            ]
        )

    @property
    def lower_bounds(self) -> FloatArray:
        """Ω lower bounds (γ_θ, μ_θ, γ_r, μ_r), SI."""
        return self._omega_bounds(0)

    @property
    def upper_bounds(self) -> FloatArray:
        """Ω upper bounds (γ_θ, μ_θ, γ_r, μ_r), SI."""
        return self._omega_bounds(1)

    def slot_starts(self) -> FloatArray:
        """ϑ[i], i = 1…p [rad]."""
        return self.theta_start - self.slot_width * np.arange(self.n_domain, dtype=float)

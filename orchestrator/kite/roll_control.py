"""The roll controller of the 3-D kite: it holds the azimuth φ ≈ 0 through the roll angle ψ
(``KitePlant3D``'s input ``roll_angle``), the closed loop the paper assumes in Section 2.1.
Derivation, gains and limits: ``docs/roll-controller.md``.

The law, with u the lateral acceleration the roll commands,

    u = −k_p φ − k_d φ̇ − k_i ∫φ dt,    sin ψ = m r sinθ u / L,    |ψ| ≤ ψ_max,

(k_p, k_d, k_i) = (3ω², 3ω, ω³): a triple pole at −ω when the kite's own lateral
stiffness and damping (which only add to the loop's) are left out. The integral
removes the steady offset a lateral wind would leave; it stops while ψ is at its limit
(no wind-up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from orchestrator.errors import RollControlError
from orchestrator.kite.parameters import real_start


@dataclass(frozen=True)
class RollGains:
    """The gains of the law for a closed-loop bandwidth.

    Parameters
    ----------
    bandwidth : float
        ω [rad/s]: the triple pole at −ω, > 0.
    max_roll : float
        ψ_max [rad], in (0, π/2]: the largest roll commanded.
    """

    bandwidth: float = 1.0
    max_roll: float = math.radians(30.0)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bandwidth) and self.bandwidth > 0.0):
            raise RollControlError("bandwidth", self.bandwidth, "must be finite and > 0 rad/s")
        if not (0.0 < self.max_roll <= 0.5 * math.pi):
            raise RollControlError("max_roll", self.max_roll, "must lie in (0, pi/2] rad")

    @property
    def k_p(self) -> float:
        """3ω² [1/s²]."""
        return 3.0 * self.bandwidth**2

    @property
    def k_d(self) -> float:
        """3ω [1/s]."""
        return 3.0 * self.bandwidth

    @property
    def k_i(self) -> float:
        """ω³ [1/s³]."""
        return self.bandwidth**3


class RollController:
    """The law of the module docstring, with its integral as its one state.

    Parameters
    ----------
    gains : RollGains
        Bandwidth and roll limit.
    mass : float or None
        Kite mass m [kg]; None: KitePlant3D's start value of ``mass``.
    """

    def __init__(self, gains: RollGains | None = None, mass: float | None = None) -> None:
        self.gains = gains or RollGains()
        self.mass = real_start("KitePlant3D", "mass") if mass is None else mass
        if not (math.isfinite(self.mass) and self.mass > 0.0):
            raise RollControlError("mass", self.mass, "must be finite and > 0 kg")
        self.integral = 0.0  # ∫φ dt [rad s]

    def reset(self) -> None:
        """Forget the integral (a new run)."""
        self.integral = 0.0

    def roll_angle(
        self, phi: float, dphi: float, theta: float, tether_length: float, lift: float, dt: float
    ) -> float:
        """The roll angle for the measured state, then the integral advanced by ``dt``.

        Parameters
        ----------
        phi, dphi : float
            Azimuth φ [rad] and its rate [rad/s].
        theta : float
            Complementary elevation θ [rad], sinθ > 0.
        tether_length : float
            r [m], > 0.
        lift : float
            L [N], signed with C_l (KitePlant3D's ``lift``), ≠ 0: with no lift the roll
            steers nothing. A negative lift (C_l < 0, as a lateral gust can make it by
            lowering Δα) turns the sign of ψ with it: L sinψ is what the law sets.
        dt : float
            The control step [s], ≥ 0, over which ψ is held.

        Returns
        -------
        float
            ψ [rad], in [−ψ_max, ψ_max].
        """
        if not (math.isfinite(lift) and lift != 0.0):
            raise RollControlError("lift", lift, "must be finite and != 0 N to steer by rolling")
        sin_theta = math.sin(theta)
        if not (sin_theta > 0.0 and math.isfinite(tether_length) and tether_length > 0.0):
            raise RollControlError(
                "theta, tether_length",
                (theta, tether_length),
                "need sin(theta) > 0 and r > 0 (the azimuth is defined)",
            )
        if not (math.isfinite(dt) and dt >= 0.0):
            raise RollControlError("dt", dt, "must be finite and >= 0 s")
        g = self.gains
        command = -g.k_p * phi - g.k_d * dphi - g.k_i * self.integral
        sine = self.mass * tether_length * sin_theta * command / lift
        limit = math.sin(g.max_roll)
        if abs(sine) < limit:
            self.integral += phi * dt
            return math.asin(sine)
        return math.copysign(g.max_roll, sine)


__all__ = ["RollControlError", "RollController", "RollGains"]

"""What the optimiser returns: :class:`OptimizerResult`, its solve statistics, and its errors."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

from orchestrator.constants import DEG
from orchestrator.dive.optimizer.slots import SlotEvaluation
from orchestrator.dive.optimizer.spec import PassivePhaseSpec
from orchestrator.errors import InfeasibleError, SolverError

__all__ = [
    "JSON_KEYS",
    "ROW_KEYS",
    "InfeasibleError",
    "OptimizerResult",
    "SolveStats",
    "SolverError",
    "result_from_evaluation",
]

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
        Solver statistics, the fields of :class:`SolveStats` (``time_s``,
        ``nlp_solves``, ``starts``, ``grid_points``, ``grid_best_p_cyc_W``, ``n_tried``,
        ``window_fallbacks``).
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


@dataclass
class SolveStats:
    """What the NLP solves of one :meth:`SlotOptimizer.optimize` did (its ``stats``).

    Attributes
    ----------
    grid_points : int
        Points of the coarse grid.
    grid_best_p_cyc_W : float or None
        Best feasible P_cyc of the grid [W] (None: no feasible point).
    nlp_solves : int
        IPOPT solves started (a fast-window solve repeated on the bracket counts once).
    n_tried : list of int
        Slot counts n solved for P_cyc, in order.
    window_fallbacks : int
        Solves repeated on the whole bracket (an α on a fast-window bound).
    starts : int
        Distinct slot counts started from.
    time_s : float
        Wall time of the whole call [s].
    """

    grid_points: int = 0
    grid_best_p_cyc_W: float | None = None  # noqa: N815 (SI unit in the key)
    nlp_solves: int = 0
    n_tried: list[int] = field(default_factory=list)
    window_fallbacks: int = 0
    starts: int = 0
    time_s: float = math.nan

    def add(self, other: SolveStats) -> None:
        """Count the solves of ``other`` (a walk or a best-σ search) in this one."""
        self.nlp_solves += other.nlp_solves
        self.n_tried.extend(other.n_tried)
        self.window_fallbacks += other.window_fallbacks

    def as_dict(self) -> dict[str, Any]:
        """The statistics as :attr:`OptimizerResult.stats` holds them."""
        return asdict(self)


def result_from_evaluation(
    ev: SlotEvaluation,
    alpha_crit: float,
    sigma_ref: float,
    spec: PassivePhaseSpec,
    feasible: bool,
    stats: SolveStats,
) -> OptimizerResult:
    """The :class:`OptimizerResult` of a one-reference slot evaluation (K = 1)."""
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
        stats=stats.as_dict(),
    )

"""How a dive ended, told honestly: a completion that did not fly its reference is flagged.

The stop conditions of eq. (13) end a dive ``collapsed``, ``slack`` or ``ground``, and the
end of the reel-in ends it ``completed``. A maneuver can reel in its 100 m while the
controller no longer imposes the designed error dynamics: its inputs pinned on their
limits, the kite far off its reference. Such a run is not the maneuver the reference
describes, so its status says so:

``completed_untracked``
    the maneuver completed, but a tracking error exceeded its bound
    (:data:`DR_ERROR_BOUND`, :data:`DTHETA_ERROR_BOUND`);
``completed_limited``
    the maneuver completed within those bounds, but u_α or u_e sat on a limit
    (``controller.limited``) for more than :data:`LIMITED_FRACTION_BOUND` of the run.

The bounds, and why (measured on Table 1's 15 rows: the calm dive of each, and 20
seeded turbulent dives at the row's μ† and at μ† + 1, 615 runs):

- |ṙ − ṙ_ref| ≤ 1 m/s. The reel-speed loop is of first order (ė₂ = −λ e₂) and holds
  its error below 0.001 m/s whenever u_e is free: in every calm dive and in every
  turbulent dive that did not pin u_e. Once u_e sits on its limit the error grows to
  4–12 m/s (a 30 kg kite at W_n = 12 m/s flown by the controller of the 7 kg kite at
  10 m/s: 11.7 m/s, the tether paid out to 519 m). 1 m/s (17–100 % of |ṙ_ref| ∈
  [0.1, 6] m/s) separates the two with a wide margin.
- |θ̇ − θ̇_ref| ≤ 5 °/s. Gusts drive θ̇ directly; the outer loop rejects them, and at the
  μ† levels the largest error is 4.8 °/s (calm: 0.02 °/s). 5 °/s exceeds |θ̇_ref|
  (0.1–3.4 °/s on every row): beyond it the kite turns the wrong way, which is not a
  disturbance being rejected.
- limited ≤ 10 % of the run. No calm dive touches a limit; gusts at μ† put u_α on its
  limit for up to 16 % of a run (those runs complete with the θ̇ error above). A
  controller on its limit for a tenth of the maneuver did not impose its design there.

μ† (:mod:`orchestrator.dive.robustness`) keeps the paper's criterion, the stop
conditions of eq. (13): a flagged completion counts as completed there, and each level
reports how many were flagged. A dive that did not complete its maneuver reports no
cycle power (:func:`orchestrator.dive.scenarios.dive_metrics`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from orchestrator.constants import DEG
from orchestrator.cosim.results import skipna_max, skipna_mean
from orchestrator.cosim.scenario import COMPLETED
from orchestrator.dive.blocks import DIVE_STATUS

__all__ = [
    "COMPLETED_LIMITED",
    "COMPLETED_STATUSES",
    "COMPLETED_UNTRACKED",
    "DR_ERROR_BOUND",
    "DTHETA_ERROR_BOUND",
    "LIMITED_FRACTION_BOUND",
    "DiveOutcome",
    "dive_outcome",
    "is_completed",
    "label_dive_result",
]

#: the maneuver completed, but a tracking error exceeded its bound
COMPLETED_UNTRACKED = "completed_untracked"
#: the maneuver completed within the error bounds, with its inputs long on their limits
COMPLETED_LIMITED = "completed_limited"
#: every status of a dive that reeled in its Δr (eq. 13 holds throughout)
COMPLETED_STATUSES = (COMPLETED, COMPLETED_LIMITED, COMPLETED_UNTRACKED)
#: bound of |ṙ − ṙ_ref| [m/s]
DR_ERROR_BOUND = 1.0
#: bound of |θ̇ − θ̇_ref| [rad/s] (5 °/s)
DTHETA_ERROR_BOUND = 5.0 * DEG
#: bound of the share of the run with u_α or u_e on a limit [-]
LIMITED_FRACTION_BOUND = 0.10
#: ``monitor.dive_status`` at the end of the reel-in
_END_OF_MANEUVER = next(code for code, label in DIVE_STATUS.items() if label == COMPLETED)


def is_completed(status: object) -> bool:
    """Did a run of this status reel in its Δr (flagged or not)?"""
    return status in COMPLETED_STATUSES


@dataclass(frozen=True)
class DiveOutcome:
    """How one dive ended.

    Attributes
    ----------
    status : str
        The run's status (a stop label, ``error``), or for a completed maneuver
        ``completed``, ``completed_untracked`` or ``completed_limited``.
    maneuver_completed : bool
        The monitor reported the end of the reel-in (a run that only reached its stop
        time did not).
    limited_fraction : float
        Share of the recorded points with ``controller.limited`` set [-].
    dr_error_max : float
        max |ṙ − ṙ_ref| [m/s].
    dtheta_error_max : float
        max |θ̇ − θ̇_ref| [rad/s].
    flags : tuple of str
        One sentence per bound exceeded (also for a run that did not complete).
    """

    status: str
    maneuver_completed: bool
    limited_fraction: float
    dr_error_max: float
    dtheta_error_max: float
    flags: tuple[str, ...]

    def summary(self) -> dict[str, object]:
        """JSON-ready: the status, the flags, the figures and the bounds (deg/s for θ̇)."""
        return {
            "status": self.status,
            "maneuver_completed": self.maneuver_completed,
            "flags": list(self.flags),
            "limited_fraction": self.limited_fraction,
            "dr_error_max_mps": self.dr_error_max,
            "dtheta_error_max_degps": self.dtheta_error_max / DEG,
            "bounds": {
                "dr_error_mps": DR_ERROR_BOUND,
                "dtheta_error_degps": DTHETA_ERROR_BOUND / DEG,
                "limited_fraction": LIMITED_FRACTION_BOUND,
            },
        }


def _largest(values: np.ndarray) -> float:
    return skipna_max(np.abs(values)) if len(values) else math.nan


def dive_outcome(result: object) -> DiveOutcome:
    """Classify a dive's :class:`~orchestrator.cosim.results.RunResult` (see the module
    docstring). It needs the recorded ``monitor.dive_status``, ``controller.limited``,
    ``controller.dr_error`` and ``controller.dtheta_error`` (KeyError otherwise)."""
    d = result.columns  # type: ignore[attr-defined]
    status = str(result.status)  # type: ignore[attr-defined]
    rows = len(d["time"])
    ended = rows > 0 and float(d["monitor.dive_status"][-1]) == _END_OF_MANEUVER
    limited = skipna_mean(d["controller.limited"]) if rows else 0.0
    dr, dtheta = _largest(d["controller.dr_error"]), _largest(d["controller.dtheta_error"])
    tracking = []
    if dr > DR_ERROR_BOUND:
        tracking.append(f"max |dr - dr_ref| = {dr:.2f} m/s > {DR_ERROR_BOUND:g} m/s")
    if dtheta > DTHETA_ERROR_BOUND:
        tracking.append(
            f"max |dtheta - dtheta_ref| = {dtheta / DEG:.2f} deg/s "
            f"> {DTHETA_ERROR_BOUND / DEG:g} deg/s"
        )
    on_limits = []
    if limited > LIMITED_FRACTION_BOUND:
        on_limits.append(
            f"u_alpha or u_e on a limit {100 * limited:.0f} % of the run "
            f"> {100 * LIMITED_FRACTION_BOUND:g} %"
        )
    maneuver_completed = status == COMPLETED and ended
    if maneuver_completed and tracking:
        status = COMPLETED_UNTRACKED
    elif maneuver_completed and on_limits:
        status = COMPLETED_LIMITED
    return DiveOutcome(status, maneuver_completed, limited, dr, dtheta, (*tracking, *on_limits))


def label_dive_result(result: object) -> DiveOutcome:
    """Give a dive's result its outcome: its status (a flagged completion's label), its
    reason (the flags appended) and ``metadata["dive_outcome"]``; return the outcome."""
    outcome = dive_outcome(result)
    result.status = outcome.status  # type: ignore[attr-defined]
    if outcome.flags:
        result.reason = "; ".join([result.reason, *outcome.flags])  # type: ignore[attr-defined]
    result.metadata["dive_outcome"] = outcome.summary()  # type: ignore[attr-defined]
    return outcome

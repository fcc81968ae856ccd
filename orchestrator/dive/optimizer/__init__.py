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

The package: :mod:`~orchestrator.dive.optimizer.spec` (the settings),
:mod:`~orchestrator.dive.optimizer.slots` (the numpy slot model and the grid),
:mod:`~orchestrator.dive.optimizer.nlp` (the casadi NLP and its solves),
:mod:`~orchestrator.dive.optimizer.strategy` (steps 1–4, the cached optimiser),
:mod:`~orchestrator.dive.optimizer.result` (what is returned, the errors) and
:mod:`~orchestrator.dive.optimizer.result_cache` (the optimum of a row kept on disk, for
the verbs).
"""

from __future__ import annotations

from orchestrator.dive.optimizer.result import (
    JSON_KEYS,
    ROW_KEYS,
    InfeasibleError,
    OptimizerResult,
    SolverError,
    SolveStats,
)
from orchestrator.dive.optimizer.result_cache import cached_optimize
from orchestrator.dive.optimizer.slots import (
    GRID_SHAPE,
    SlotEvaluation,
    coarse_grid,
    evaluate_slots,
)
from orchestrator.dive.optimizer.spec import OptimizerError, PassivePhaseSpec
from orchestrator.dive.optimizer.strategy import SlotOptimizer, get_optimizer, optimize

__all__ = [
    "GRID_SHAPE",
    "JSON_KEYS",
    "ROW_KEYS",
    "InfeasibleError",
    "OptimizerError",
    "OptimizerResult",
    "PassivePhaseSpec",
    "SlotEvaluation",
    "SlotOptimizer",
    "SolveStats",
    "SolverError",
    "cached_optimize",
    "coarse_grid",
    "evaluate_slots",
    "get_optimizer",
    "optimize",
]

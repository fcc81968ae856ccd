"""θ-equilibria of the kite (Section 3, Fig. 4) and quasi-steady maps (Fig. 5).

Equilibria (Fig. 4)
-------------------
For a fixed base angle α0, reel speed ṙ and tether length r, with θ̇ = 0 and
the nominal wind, a θ-equilibrium θ̂ is a root of ``F_θ(θ, θ̇ = 0, α0) = 0``.
They are found by parametrising with θ: at every θ of a fine grid over the
wind window (−90°…90°, so θ < 0 is included) all total angles α inside the
polar with ``F_θ = 0`` are bracketed on the polar's knots and refined; each
gives one equilibrium ``(θ̂, α0 = α − Δα(θ̂))``. Their stability is that of
the θ-dynamics linearised with α0 fixed::

    d/dt [δθ, δθ̇] = [[0, 1], [a, b]] [δθ, δθ̇],  a = ∂θ̈/∂θ, b = ∂θ̈/∂θ̇

(exact casadi derivatives): a > 0 saddle; a < 0 and b < 0 stable (node when
b² + 4a ≥ 0, else focus); a < 0, b > 0 unstable. The *main stable node
segment* (MSNS) is the connected run of stable nodes on the branch that
reaches θ̂ → 90° (the attached-flow branch near zero lift), followed from the
largest θ down until the node stops being one or the branch folds. Along it
α̂, σ (eq. 6, with ‖W_e‖ = the equilibrium airspeed) and T̂ = F_r (r̈ = 0) are
reported. The wind-window edge θ† = min θ̂ is the lowest θ̂ that the stable
part of that branch (nodes and foci) reaches, i.e. where ∂θ̈/∂θ crosses zero:
the fold of the branch for slow reel-in (paper: two α̂0 near 5° < θ̂ < 10° at
ṙ = 0), the node turning into a saddle for fast reel-in. It is refined by
bisection in θ. (Mathematical equilibria of separate components far upwind,
near θ = −90° with negative Δα, are not part of the window.)

Maps (Fig. 5)
-------------
For given θ̇ and ṙ, at each θ the quasi-steady α (θ̈ = 0, the attached-flow
root of the slot model) gives T = F_r and σ: the quantities the optimiser
constrains and pays for.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from orchestrator.constants import DEG
from orchestrator.errors import EquilibriaError
from orchestrator.kite.aero.polar import DEFAULT_POLAR, Polar, read_polar
from orchestrator.kite.model import KiteModel, KiteParameters, robustness_index
from orchestrator.kite.quasi_steady import solve_quasi_steady_alpha
from orchestrator.kite.wind_profile import WindProfile, kite_height

__all__ = [
    "EquilibriaError",
    "EquilibriumSet",
    "default_model",
    "find_equilibria",
    "quasi_steady_map",
]

FloatArray = NDArray[np.float64]

STABLE_NODE = "stable node"
STABLE_FOCUS = "stable focus"
SADDLE = "saddle"
UNSTABLE = "unstable"


def _checked_profile(wind: float | WindProfile) -> WindProfile:
    """``wind`` as a profile; a number must be a finite W_n > 0 [m/s]."""
    if isinstance(wind, WindProfile):
        return wind
    if not (math.isfinite(wind) and wind > 0.0):
        raise EquilibriaError("wind", wind, "must be finite and > 0")
    return WindProfile.constant(wind)


def _wind_at(profile: WindProfile, theta: Any, r: Any) -> tuple[Any, float, float]:
    """The total wind (W_n(r cos θ), 0, 0) [m/s]; the float W_n for a constant profile."""
    return (profile.speed(kite_height(theta, r)), 0.0, 0.0)


def _f_theta_grid(
    model: KiteModel,
    theta: FloatArray,
    alpha: FloatArray,
    r: float,
    dr: float,
    wind: WindProfile,
    dtheta: float = 0.0,
) -> FloatArray:
    fb = model.numeric_balance(theta, dtheta, r, dr, _wind_at(wind, theta, r), alpha=alpha)
    return np.asarray(fb.f_theta)


def _refine_roots(
    model: KiteModel,
    theta: FloatArray,
    a_lo: FloatArray,
    a_hi: FloatArray,
    r: float,
    dr: float,
    wind: WindProfile,
    dtheta: float = 0.0,
    iterations: int = 60,
) -> FloatArray:
    """Bisection of F_θ(θ_k, α) on [a_lo_k, a_hi_k] (a sign change each)."""
    f_lo = _f_theta_grid(model, theta, a_lo, r, dr, wind, dtheta)
    lo, hi = a_lo.copy(), a_hi.copy()
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f_mid = _f_theta_grid(model, theta, mid, r, dr, wind, dtheta)
        same = np.sign(f_mid) == np.sign(f_lo)
        lo = np.where(same, mid, lo)
        f_lo = np.where(same, f_mid, f_lo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def _alpha_scan(model: KiteModel) -> FloatArray:
    knots = np.asarray(model.polar.alpha)
    # the knots plus midpoints: a root pair inside one knot interval is rare
    mids = 0.5 * (knots[1:] + knots[:-1])
    return np.sort(np.concatenate([knots, mids]))


def _roots_at(
    model: KiteModel,
    theta: FloatArray,
    r: float,
    dr: float,
    wind: WindProfile,
    dtheta: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """All (θ, α) with F_θ = 0 for the θ values given."""
    scan = _alpha_scan(model)
    th2, a2 = np.meshgrid(theta, scan, indexing="ij")
    f = _f_theta_grid(model, th2, a2, r, dr, wind, dtheta)
    change = np.sign(f[:, :-1]) * np.sign(f[:, 1:]) <= 0.0
    change &= ~((f[:, :-1] == 0.0) & (np.arange(scan.size - 1) > 0))  # count a 0 once
    i, j = np.nonzero(change)
    if i.size == 0:
        return np.empty(0), np.empty(0)
    roots = _refine_roots(model, theta[i], scan[j], scan[j + 1], r, dr, wind, dtheta)
    return theta[i], roots


def _stability_function(model: KiteModel) -> ca.Function:
    sx = ca.SX.sym
    th, dth, a0, r, dr = sx("th"), sx("dth"), sx("a0"), sx("r"), sx("dr")
    wind = sx("wind", 3)
    out = model.forces(th, dth, a0, r, dr, wind)
    f_theta, f_r = out[0], out[1]
    ddth = f_theta / (model.params.mass * r)
    jac = ca.jacobian(ddth, ca.vertcat(th, dth))
    return ca.Function("theta_stability", [th, dth, a0, r, dr, wind], [jac[0], jac[1], f_r])


@dataclass(frozen=True)
class EquilibriumSet:
    """All θ-equilibria for one reel speed.

    Attributes
    ----------
    reel_speed : float
        ṙ [m/s].
    tether_length : float
        r [m].
    table : pandas.DataFrame
        One row per equilibrium: ``theta_deg, alpha0_deg, alpha_deg,
        delta_alpha_deg, airspeed_mps, tension_N, sigma_deg, a_per_s2,
        b_per_s, eig1_re, eig1_im, eig2_re, eig2_im, stability, main_branch,
        msns`` (``a = ∂θ̈/∂θ`` [1/s²], ``b = ∂θ̈/∂θ̇`` [1/s]; ``main_branch``:
        the stable part of the branch reaching 90°; ``msns``: its stable
        nodes contiguous from the top).
    theta_edge : float
        θ† [rad], the wind-window edge: the lowest θ̂ of the main branch
        while stable (where ∂θ̈/∂θ crosses 0: the fold for ṙ = 0, −2 m/s, the
        node turning into a saddle for fast reel-in), refined to 1e-4°.
    alpha_crit : float
        α∘ used for σ [rad].
    """

    reel_speed: float
    tether_length: float
    table: pd.DataFrame
    theta_edge: float
    alpha_crit: float

    @property
    def msns(self) -> pd.DataFrame:
        """The main stable node segment, sorted by θ̂."""
        return self.table[self.table["msns"]].sort_values("theta_deg")


def _classify(a: FloatArray, b: FloatArray) -> NDArray[np.str_]:
    disc = b * b + 4.0 * a
    return np.where(
        a > 0.0,
        SADDLE,
        np.where(b < 0.0, np.where(disc >= 0.0, STABLE_NODE, STABLE_FOCUS), UNSTABLE),
    )


def _stable_at(
    model: KiteModel,
    stab: ca.Function,
    theta: float,
    alpha_prev: float,
    r: float,
    dr: float,
    wind: WindProfile,
) -> tuple[bool, float]:
    """Is the equilibrium nearest (in α) to ``alpha_prev`` at θ stable? And its α."""
    th, al = _roots_at(model, np.array([theta]), r, dr, wind)
    if th.size == 0:
        return False, math.nan
    k = int(np.argmin(np.abs(al - alpha_prev)))
    w = _wind_at(wind, theta, r)
    fb = model.numeric_balance(theta, 0.0, r, dr, w, alpha=al[k])
    a, b, _ = stab(theta, 0.0, float(fb.alpha0), r, dr, [float(c) for c in w])
    kind = _classify(np.array([float(a)]), np.array([float(b)]))[0]
    return kind in (STABLE_NODE, STABLE_FOCUS), float(al[k])


def _refine_edge(
    model: KiteModel,
    stab: ca.Function,
    theta_stable: float,
    alpha_stable: float,
    theta_beyond: float,
    r: float,
    dr: float,
    wind: WindProfile,
    tol: float = 1e-4 * DEG,
) -> float:
    """Bisect between the last stable θ of the main branch and the next grid θ."""
    hi, lo, alpha = theta_stable, theta_beyond, alpha_stable
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        ok, a_mid = _stable_at(model, stab, mid, alpha, r, dr, wind)
        if ok:
            hi, alpha = mid, a_mid
        else:
            lo = mid
    return hi


def find_equilibria(
    model: KiteModel,
    reel_speed: float,
    *,
    tether_length: float = 500.0,
    wind: float | WindProfile = 10.0,
    alpha_crit: float = -2.0 * DEG,
    theta_step: float = 0.25 * DEG,
) -> EquilibriumSet:
    """All θ-equilibria (θ̇ = 0) over the wind window, their stability and the MSNS.

    Parameters
    ----------
    model : KiteModel
        Kite model (full-range polar).
    reel_speed : float
        ṙ [m/s].
    tether_length : float, optional
        r [m] (500, Section 3).
    wind : float or WindProfile, optional
        Nominal wind W_n [m/s] (10), or its height profile W_n(z): each θ sees W_n at
        ``r cos θ``, and σ divides by it.
    alpha_crit : float, optional
        α∘ for σ [rad] (−2°, Section 3).
    theta_step : float, optional
        θ grid step [rad] (0.25°).

    Returns
    -------
    EquilibriumSet

    Raises
    ------
    EquilibriaError
        On a non-positive tether length, wind or grid step.
    """
    if not (math.isfinite(tether_length) and tether_length > 0.0):
        raise EquilibriaError("tether_length", tether_length, "must be finite and > 0")
    wind = _checked_profile(wind)
    if not (math.isfinite(reel_speed)):
        raise EquilibriaError("reel_speed", reel_speed, "must be finite")
    if not (theta_step > 0.0):
        raise EquilibriaError("theta_step", theta_step, "must be > 0")
    n = int(round(180.0 * DEG / theta_step))
    grid = np.linspace(-90.0 * DEG, 90.0 * DEG, n + 1)[1:-1]
    stab = _stability_function(model)
    table = _equilibrium_table(model, stab, grid, tether_length, reel_speed, wind, alpha_crit)
    main = _main_branch(table)
    table["main_branch"] = main
    nodes = main & (table["stability"].to_numpy() == STABLE_NODE)
    # the MSNS: the stable nodes of the main branch, contiguous from the top
    order = np.flatnonzero(main)[np.argsort(-table["theta_deg"].to_numpy()[main])]
    msns = np.zeros(len(table), dtype=bool)
    for k in order:
        if not nodes[k]:
            break
        msns[k] = True
    table["msns"] = msns
    edge = math.nan
    if order.size:
        last = order[-1]
        t_last = float(table["theta_deg"].iloc[last]) * DEG
        beyond = t_last - (grid[1] - grid[0])
        a_last = float(table["alpha_deg"].iloc[last]) * DEG
        edge = (
            t_last
            if beyond <= grid[0]
            else _refine_edge(model, stab, t_last, a_last, beyond, tether_length, reel_speed, wind)
        )
    return EquilibriumSet(reel_speed, tether_length, table, edge, alpha_crit)


def _equilibrium_table(
    model: KiteModel,
    stab: ca.Function,
    grid: FloatArray,
    tether_length: float,
    reel_speed: float,
    wind: WindProfile,
    alpha_crit: float,
) -> pd.DataFrame:
    """Every equilibrium on the θ grid with its α, forces, σ and linear stability."""
    th, alpha = _roots_at(model, grid, tether_length, reel_speed, wind)
    w_n = wind.speed(kite_height(th, tether_length)) if th.size else wind.reference_speed
    fb = model.numeric_balance(th, 0.0, tether_length, reel_speed, (w_n, 0.0, 0.0), alpha=alpha)
    alpha0 = np.asarray(fb.alpha0)
    if th.size:
        a, b, f_r = stab.map(th.size)(
            th.reshape(1, -1),
            0.0,
            alpha0.reshape(1, -1),
            tether_length,
            reel_speed,
            np.vstack([np.broadcast_to(w_n, th.shape), np.zeros((2, th.size))]),
        )
        a = np.asarray(a).ravel()
        b = np.asarray(b).ravel()
        f_r = np.asarray(f_r).ravel()
    else:
        a = b = f_r = np.empty(0)
    disc = b * b + 4.0 * a
    sq = np.sqrt(np.abs(disc))
    real = disc >= 0.0
    eig_im = np.where(real, 0.0, 0.5 * sq)
    airspeed = np.asarray(fb.airspeed)
    return pd.DataFrame(
        {
            "theta_deg": th / DEG,
            "alpha0_deg": alpha0 / DEG,
            "alpha_deg": alpha / DEG,
            "delta_alpha_deg": np.asarray(fb.delta_alpha) / DEG,
            "airspeed_mps": airspeed,
            "tension_N": f_r,
            "sigma_deg": robustness_index(airspeed, alpha, alpha_crit, w_n) / DEG,
            "a_per_s2": a,
            "b_per_s": b,
            "eig1_re": np.where(real, 0.5 * (b + sq), 0.5 * b),
            "eig1_im": eig_im,
            "eig2_re": np.where(real, 0.5 * (b - sq), 0.5 * b),
            "eig2_im": -eig_im,
            "stability": _classify(a, b),
        }
    )


def _main_branch(table: pd.DataFrame) -> NDArray[np.bool_]:
    """The stable part of the branch that reaches θ̂ → 90° (attached flow).

    Starts at the largest θ on the stable node with the smallest α (attached
    flow near zero lift), then steps down in θ to the equilibrium nearest in
    α0, while it stays stable (node or focus) and continuous.
    """
    mask = np.zeros(len(table), dtype=bool)
    if table.empty:
        return mask
    thetas = np.unique(table["theta_deg"].to_numpy())[::-1]
    step = float(np.median(-np.diff(thetas))) if thetas.size > 1 else 1.0
    groups = dict(tuple(table.groupby("theta_deg")))
    stable = (STABLE_NODE, STABLE_FOCUS)
    current: float | None = None
    prev_theta: float | None = None
    for t in thetas:
        g = groups[t]
        if current is None:
            nodes = g[g["stability"] == STABLE_NODE]
            if nodes.empty:
                continue
            k = nodes["alpha_deg"].idxmin()
        else:
            if prev_theta is not None and prev_theta - t > 1.5 * step:
                break
            k = (g["alpha0_deg"] - current).abs().idxmin()
            if abs(g.loc[k, "alpha0_deg"] - current) > 5.0 or g.loc[k, "stability"] not in stable:
                break
        mask[table.index.get_loc(k)] = True
        current = float(table.loc[k, "alpha0_deg"])
        prev_theta = float(t)
    return mask


def quasi_steady_map(
    model: KiteModel,
    dtheta_values: Sequence[float],
    reel_speeds: Sequence[float],
    *,
    tether_length: float = 500.0,
    wind: float | WindProfile = 10.0,
    alpha_crit: float = -2.0 * DEG,
    alpha_bracket: tuple[float, float] = (-8.0 * DEG, 10.0 * DEG),
    theta_values: FloatArray | None = None,
) -> pd.DataFrame:
    """T and σ as functions of θ for given θ̇ and ṙ (Fig. 5).

    Parameters
    ----------
    model : KiteModel
    dtheta_values : sequence of float
        θ̇ [rad/s].
    reel_speeds : sequence of float
        ṙ [m/s].
    tether_length : float, optional
        r [m].
    wind : float or WindProfile, optional
        W_n [m/s], or its height profile (W_n at ``r cos θ``, σ divided by it).
    alpha_crit : float, optional
        α∘ [rad].
    alpha_bracket : tuple of float, optional
        Attached-flow bracket of the quasi-steady α [rad] (the optimiser's).
    theta_values : ndarray, optional
        θ grid [rad] (default −30°…90° every 0.5°).

    Returns
    -------
    pandas.DataFrame
        ``reel_speed_mps, dtheta_degps, theta_deg, alpha_deg, alpha0_deg,
        airspeed_mps, tension_N, sigma_deg`` (NaN where no quasi-steady α
        exists in the bracket).
    """
    if not (math.isfinite(tether_length) and tether_length > 0.0):
        raise EquilibriaError("tether_length", tether_length, "must be finite and > 0")
    profile = _checked_profile(wind)
    theta = (
        np.arange(-30.0, 90.0 + 1e-9, 0.5) * DEG
        if theta_values is None
        else np.asarray(theta_values, dtype=float)
    )
    frames = []
    for dr in reel_speeds:
        for dth in dtheta_values:
            th = theta.copy()
            d = np.full_like(th, dth)
            rr = np.full_like(th, tether_length)
            drr = np.full_like(th, dr)
            w = _wind_at(profile, th, rr)
            a, ok = solve_quasi_steady_alpha(model, th, d, rr, drr, w, alpha_bracket)
            fb = model.numeric_balance(th, d, rr, drr, w, alpha=a)
            sigma = robustness_index(np.asarray(fb.airspeed), a, alpha_crit, w[0])
            frames.append(
                pd.DataFrame(
                    {
                        "reel_speed_mps": dr,
                        "dtheta_degps": dth / DEG,
                        "theta_deg": th / DEG,
                        "alpha_deg": np.where(ok, a / DEG, np.nan),
                        "alpha0_deg": np.where(ok, np.asarray(fb.alpha0) / DEG, np.nan),
                        "airspeed_mps": np.asarray(fb.airspeed),
                        "tension_N": np.where(ok, np.asarray(fb.f_r), np.nan),
                        "sigma_deg": np.where(ok, sigma / DEG, np.nan),
                    }
                )
            )
    return pd.concat(frames, ignore_index=True)


def default_model(
    polar: Polar | str | Path | None = None, params: KiteParameters | None = None
) -> KiteModel:
    """A full-range :class:`KiteModel` on a polar file (default: the KitePlant polar).

    Raises
    ------
    orchestrator.kite.aero.polar.PolarError
        If the file cannot be read.
    """
    if isinstance(polar, Polar):
        return KiteModel(polar, params)
    return KiteModel(read_polar(DEFAULT_POLAR if polar is None else polar), params)

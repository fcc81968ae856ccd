"""The quasi-steady angle of attack: the total α that holds θ̈ = 0 (``F_θ = 0``).

For a state ``(θ, θ̇, r, ṙ)`` and the wind, the θ-force balance of
:func:`orchestrator.kite.model.force_balance` with the total α given is a smooth
function of α on the attached-flow range; its root there is the angle the kite
flies at when θ̈ = 0. The slot model of the reference optimiser
(:mod:`orchestrator.dive.optimizer`) and the quasi-steady maps of
:mod:`orchestrator.kite.equilibria` (Fig. 5) solve for it with
:func:`solve_quasi_steady_alpha`, vectorised over many states at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from orchestrator.kite.model import KiteModel, force_balance

__all__ = ["solve_quasi_steady_alpha"]

FloatArray = NDArray[np.float64]
#: ``(α, which states) -> (F_θ, ∂F_θ/∂α)``: the balance on a subset of the states
_Balance = Callable[[FloatArray, "NDArray[np.intp] | slice"], tuple[FloatArray, FloatArray]]

#: Convergence of the Newton steps: |Δα| <= _TOL_ABS + _TOL_REL |α| [rad].
_TOL_ABS, _TOL_REL = 1e-15, 1e-13


def _f_theta_and_slope(
    model: KiteModel,
    state: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    wind: tuple[Any, Any, Any],
    alpha: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """F_θ [N] at the total angles α [rad] and its slope ∂F_θ/∂α [N/rad] (θ̇, ṙ fixed)."""
    p = model.params
    cl, dcl, cd, dcd = model.polar.segments(alpha)
    fb = force_balance(p, lambda _a: (cl, cd), *state, wind, alpha=alpha)
    qa = 0.5 * p.rho_air * p.area * fb.airspeed**2
    n_xz = np.sqrt(fb.we_theta**2 + fb.we_r**2)
    slope = qa * (dcd * fb.we_theta / fb.airspeed - dcl * fb.we_r / n_xz)
    return fb.f_theta, slope


def _newton_from_guess(
    f_and_slope: _Balance, guess: FloatArray, bracket: tuple[float, float]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Plain Newton from ``guess`` (8 steps at most); (α, converged inside the bracket)."""
    x = np.clip(np.where(np.isfinite(guess), guess, 0.0), bracket[0], bracket[1])
    converged = np.zeros(x.size, dtype=bool)
    for _ in range(8):
        fx, dfx = f_and_slope(x, slice(None))
        with np.errstate(divide="ignore", invalid="ignore"):
            x_new = x - fx / dfx
        ok = np.isfinite(x_new) & (x_new > bracket[0]) & (x_new < bracket[1])
        converged = ok & (np.abs(x_new - x) <= _TOL_ABS + _TOL_REL * np.abs(x))
        x = np.where(ok, x_new, x)
        if np.all(converged):
            break
    return x, converged


def _safeguarded_newton(
    f_and_slope: _Balance, k: NDArray[np.intp], bracket: tuple[float, float]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Newton on the bracket with bisection where it leaves it; (α, sign change on bracket)."""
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
        done = np.abs(x_new - x) <= _TOL_ABS + _TOL_REL * np.abs(x)
        x = x_new
        if np.all(done | ~has_root):
            break
    return x, has_root


def solve_quasi_steady_alpha(
    model: KiteModel,
    theta: FloatArray,
    dtheta: FloatArray,
    r: FloatArray,
    dr: FloatArray,
    wind: tuple[float | FloatArray, float | FloatArray, float | FloatArray],
    bracket: tuple[float, float],
    guess: FloatArray | None = None,
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Root of F_θ(α) = 0 in the bracket, for many states at once.

    With ``guess`` (e.g. the previous slot's α), plain Newton from it first; the
    points where it does not converge inside the bracket, and every point without
    a guess, get a safeguarded Newton on the bracket (bisection where Newton leaves
    it). The polar enters through its fast evaluator :attr:`Polar.segments
    <orchestrator.kite.aero.polar.Polar.segments>`.

    Parameters
    ----------
    model : KiteModel
        Parameters and polar.
    theta, dtheta, r, dr : ndarray, shape (K,)
        States: θ [rad], θ̇ [rad/s], r [m], ṙ [m/s].
    wind : tuple of 3 float or ndarray of shape (K,)
        Total wind (W_x, W_y, W_z) [m/s], per state where a component is an array
        (W_n at each state's height under shear).
    bracket : tuple of float
        Attached-flow range of the total α [rad], inside the polar.
    guess : ndarray, shape (K,), optional
        Start angles [rad] (NaN: none).

    Returns
    -------
    alpha : ndarray, shape (K,)
        The root [rad] (the bracket's middle or the last iterate where there is none).
    has_root : ndarray of bool, shape (K,)
        F_θ changes sign on the bracket, or Newton from the guess converged inside it.
    """

    def f_and_slope(a: FloatArray, k: NDArray[np.intp] | slice) -> tuple[FloatArray, FloatArray]:
        w = tuple(c[k] if np.ndim(c) else c for c in wind)
        return _f_theta_and_slope(model, (theta[k], dtheta[k], r[k], dr[k]), w, a)

    x_out = np.full_like(theta, 0.5 * (bracket[0] + bracket[1]))
    root_out = np.zeros(theta.shape, dtype=bool)
    todo = np.arange(theta.size)
    if guess is not None:
        x, converged = _newton_from_guess(f_and_slope, guess, bracket)
        x_out[converged] = x[converged]
        root_out[converged] = True
        todo = np.flatnonzero(~converged)
        if todo.size == 0:
            return x_out, root_out
    x_out[todo], root_out[todo] = _safeguarded_newton(f_and_slope, todo, bracket)
    return x_out, root_out

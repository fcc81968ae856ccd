"""Brent's root finder on a bracket, step for step as :func:`scipy.optimize.brentq`.

The dive's start state needs one root of a scalar function (the α that holds θ̈ = 0,
:func:`orchestrator.dive.control.equilibrium_alpha0`). Importing ``scipy.optimize``
for it costs about 0.4 s of every ``kitecosim dive`` (it loads ``scipy.linalg``,
``scipy.sparse`` and more); :func:`brentq` here is Brent's method (R. P. Brent,
*Algorithms for Minimization without Derivatives*, 1973, ch. 4) in the formulation of
scipy's C ``brentq``: the same steps in the same double-precision operations and order,
so it returns scipy's root bit for bit (``tests/dive/test_brent.py`` compares them).
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["RTOL", "brentq"]

#: scipy's smallest (and default) relative tolerance: 4 ulp of 1
RTOL = 4 * 2.220446049250313e-16


def brentq(
    f: Callable[[float], float],
    a: float,
    b: float,
    xtol: float = 2e-12,
    rtol: float = RTOL,
    maxiter: int = 100,
) -> float:
    """A root of ``f`` in the bracket ``[a, b]`` (``f(a)`` and ``f(b)`` of opposite signs).

    Parameters
    ----------
    f : callable
        The function, float -> float (same unit as its result throughout).
    a, b : float
        The ends of the bracket [the unit of x].
    xtol, rtol : float, optional
        The root is within ``xtol + rtol * |x|`` of the true one [the unit of x; 1].
    maxiter : int, optional
        Most iterations.

    Returns
    -------
    float
        The root, bit for bit :func:`scipy.optimize.brentq` with the same arguments.

    Raises
    ------
    ValueError
        If ``f(a)`` and ``f(b)`` have the same sign, ``f`` returns NaN, a tolerance is
        out of range, or the iteration does not converge within ``maxiter``.
    """
    if xtol <= 0 or rtol < RTOL:
        raise ValueError(f"brentq: xtol {xtol!r} must be > 0 and rtol {rtol!r} >= {RTOL!r}")
    x_prev, x_now = float(a), float(b)
    f_prev, f_now = _value(f, x_prev), _value(f, x_now)
    if f_prev * f_now > 0:
        raise ValueError("brentq: f(a) and f(b) must have different signs")
    if f_prev == 0:
        return x_prev
    if f_now == 0:
        return x_now
    x_blk = f_blk = step_prev = step_now = 0.0
    for _ in range(maxiter):
        if f_prev != 0 and f_now != 0 and math.copysign(1, f_prev) != math.copysign(1, f_now):
            x_blk, f_blk = x_prev, f_prev  # the bracket's other end
            step_prev = step_now = x_now - x_prev
        if abs(f_blk) < abs(f_now):  # x_now: the best estimate
            x_prev, x_now, x_blk = x_now, x_blk, x_now
            f_prev, f_now, f_blk = f_now, f_blk, f_now
        delta = (xtol + rtol * abs(x_now)) / 2
        bisection = (x_blk - x_now) / 2
        if f_now == 0 or abs(bisection) < delta:
            return x_now
        if abs(step_prev) > delta and abs(f_now) < abs(f_prev):
            trial = _trial_step(x_prev, x_now, x_blk, f_prev, f_now, f_blk)
            if 2 * abs(trial) < min(abs(step_prev), 3 * abs(bisection) - delta):
                step_prev, step_now = step_now, trial
            else:
                step_prev = step_now = bisection
        else:
            step_prev = step_now = bisection
        x_prev, f_prev = x_now, f_now
        x_now += step_now if abs(step_now) > delta else (delta if bisection > 0 else -delta)
        f_now = _value(f, x_now)
    raise ValueError(f"brentq: no convergence in {maxiter} iterations (last x {x_now!r})")


def _trial_step(
    x_prev: float, x_now: float, x_blk: float, f_prev: float, f_now: float, f_blk: float
) -> float:
    """Secant step (x_prev the bracket's end) or inverse quadratic interpolation."""
    if x_prev == x_blk:
        return -f_now * (x_now - x_prev) / (f_now - f_prev)
    d_prev = (f_prev - f_now) / (x_prev - x_now)
    d_blk = (f_blk - f_now) / (x_blk - x_now)
    return -f_now * (f_blk * d_blk - f_prev * d_prev) / (d_blk * d_prev * (f_blk - f_prev))


def _value(f: Callable[[float], float], x: float) -> float:
    value = float(f(x))
    if math.isnan(value):
        raise ValueError(f"brentq: f({x!r}) is NaN")
    return value

"""orchestrator.dive.brent: Brent's root finder gives scipy.optimize.brentq's root bit for
bit (the same steps in the same double-precision operations), on the dive's own start
equation and on functions that drive every branch (secant, inverse quadratic, bisection,
the minimum step), and refuses what scipy refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize
from support.dive_reference import OMEGA

from orchestrator.dive import brent
from orchestrator.dive.control import Reference, quasi_steady_alpha0

FUNCTIONS = {
    "cubic": lambda x: x**3 - 2 * x - 5,
    "cosine": lambda x: math.cos(x) - x,
    "steep": lambda x: math.tanh(50 * (x - 0.3)),
    "flat root": lambda x: (x - 0.7) ** 3,  # bisection most of the way
    "flatter root": lambda x: (x - 0.7) ** 5,  # too flat for 100 iterations at 2e-12
    "exponential": lambda x: math.exp(x) - 1e3,
    "step-like": lambda x: math.atan(1e6 * (x - 1e-3)),
    "polynomial root at an end": lambda x: x * (x - 2.5),
}
BRACKETS = [(-3.0, 3.0), (0.0, 1.0), (-1.0, 10.0), (0.1, 2.5), (-0.5, 7.25)]


def _brackets(f: object) -> list[tuple[float, float]]:
    return [(a, b) for a, b in BRACKETS if f(a) * f(b) <= 0]  # type: ignore[operator]


@pytest.mark.parametrize("name", FUNCTIONS)
@pytest.mark.parametrize("xtol", [2e-12, 1e-14, 1e-6, 0.1])
def test_the_root_is_scipys_bit_for_bit(name: str, xtol: float) -> None:
    f = FUNCTIONS[name]
    brackets = _brackets(f)
    assert brackets  # every function has a bracket here
    for a, b in brackets:
        for lo, hi in ((a, b), (b, a)):  # either orientation
            _assert_same_outcome(f, lo, hi, xtol)


def _assert_same_outcome(f: object, a: float, b: float, xtol: float) -> None:
    """The same root, or (where scipy does not converge) a refusal at scipy's last x."""
    theirs, info = scipy.optimize.brentq(f, a, b, xtol=xtol, full_output=True, disp=False)
    if info.converged:
        assert brent.brentq(f, a, b, xtol=xtol).hex() == theirs.hex(), (a, b, xtol)  # type: ignore[arg-type]
    else:
        with pytest.raises(ValueError, match=f"last x {theirs!r}"):
            brent.brentq(f, a, b, xtol=xtol)  # type: ignore[arg-type]


def test_random_polynomials_give_scipys_root_bit_for_bit() -> None:
    rng = np.random.default_rng(15)
    compared = 0
    for _ in range(300):
        coefficients = rng.normal(size=int(rng.integers(2, 7)))
        a, b = sorted(rng.uniform(-4, 4, size=2))

        def f(x: float, c: np.ndarray = coefficients) -> float:
            return float(np.polyval(c, x))

        if f(a) * f(b) > 0:
            continue
        compared += 1
        ours = brent.brentq(f, a, b, xtol=1e-14)
        assert ours.hex() == scipy.optimize.brentq(f, a, b, xtol=1e-14).hex()
    assert compared > 100


def test_the_dive_start_angle_is_scipys_bit_for_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    reference = Reference.from_paper_units(OMEGA)
    ours = quasi_steady_alpha0(reference, 500.0)
    import orchestrator.dive.control as control

    monkeypatch.setattr(control, "brentq", scipy.optimize.brentq)
    assert ours.hex() == quasi_steady_alpha0(reference, 500.0).hex()


@pytest.mark.parametrize(
    ("f", "a", "b", "kwargs", "match"),
    [
        (lambda x: x * x + 1, -1.0, 1.0, {}, "different signs"),
        (lambda x: math.nan if x > 0.5 else x - 0.7, 0.0, 1.0, {}, "NaN"),
        (lambda x: x - 0.3, 0.0, 1.0, {"xtol": 0.0}, "xtol"),
        (lambda x: x - 0.3, 0.0, 1.0, {"rtol": 1e-17}, "rtol"),
        (lambda x: (x - 0.7) ** 5, 0.0, 1.0, {"maxiter": 3}, "no convergence"),
    ],
)
def test_what_scipy_refuses_is_refused(
    f: object, a: float, b: float, kwargs: dict, match: str
) -> None:
    with pytest.raises(ValueError, match=match):
        brent.brentq(f, a, b, **kwargs)  # type: ignore[arg-type]
    with pytest.raises((ValueError, RuntimeError)):  # scipy: RuntimeError on no convergence
        scipy.optimize.brentq(f, a, b, **kwargs)  # type: ignore[arg-type]

"""Native twins of the dive's Python units (``native_blocks.c``), for the Gauss-Seidel kernel.

A :class:`NativeBlock` is a stateless Python unit's ``evaluate`` as a C function
``int evaluate(void *block, const double *u, double *y)`` with its parameters in
a C struct. :class:`orchestrator.dive.control.DiveReference`,
:class:`~orchestrator.dive.control.TrackingController` and
:class:`~orchestrator.dive.control.RobustnessMonitor` offer one through
``native_block()``; the kernel (:mod:`orchestrator.cosim.native.gauss_seidel`) then
calls it instead of the Python method. Both compute the same operations in the
same order: the outputs are bit-identical (``tests/cosim/test_gs_kernel.py``).
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from ctypes import POINTER, c_char, c_char_p, c_double, c_longlong, c_size_t, c_void_p
from pathlib import Path

import numpy as np

from orchestrator.cosim.native import NativeBlock, load_library

MESSAGE_SIZE = 1024  # KC_MESSAGE_SIZE in native_blocks.c


class KcReference(ctypes.Structure):
    """``KcReference`` of native_blocks.c."""

    _fields_ = [
        (name, c_double)
        for name in (
            "gamma_theta",
            "mu_theta",
            "gamma_r",
            "mu_r",
            "theta_start",
            "reel_speed_min",
            "reel_speed_max",
            "dtheta_max",
            "reel_speed_scale",
        )
    ] + [("message", c_char * MESSAGE_SIZE)]


class KcMonitor(ctypes.Structure):
    """``KcMonitor`` of native_blocks.c."""

    _fields_ = [
        ("alpha_crit", c_double),
        ("wind_nominal", c_double),
        ("message", c_char * MESSAGE_SIZE),
    ]


class KcCasadi(ctypes.Structure):
    """``KcCasadi`` of native_blocks.c: a casadi-generated function and its work buffers."""

    _fields_ = [
        ("function", c_void_p),
        ("arg", c_void_p),
        ("res", c_void_p),
        ("iw", POINTER(c_longlong)),
        ("w", POINTER(c_double)),
    ]


_TRACKING_NUMBERS = (
    "mass",
    "drum_inertia",
    "drum_radius",
    "torque_constant",
    "k_alpha",
    "omega",
    "zeta",
    "lambda_r",
    "b11_min",
    "u_alpha_max",
    "u_e_min",
    "u_e_max",
)


class KcTracking(ctypes.Structure):
    """``KcTracking`` of native_blocks.c."""

    _fields_ = (
        [
            ("angle", KcCasadi),
            ("terms", KcCasadi),
            ("knots", c_void_p),
            ("n_knots", c_size_t),
            ("cl", c_void_p),
            ("cd", c_void_p),
            ("polar_file", c_char_p),
        ]
        + [(name, c_double) for name in _TRACKING_NUMBERS]
        + [("message", c_char * MESSAGE_SIZE)]
    )


def _function(symbol: str) -> int | None:
    library = load_library("native_blocks", Path(__file__).resolve().parent)
    if library is None:
        return None
    return ctypes.cast(getattr(library, symbol), c_void_p).value


def reference_block(values: dict[str, float]) -> NativeBlock | None:
    """The native eq. (10) for the fields of :class:`orchestrator.dive.control.Reference` [SI]."""
    function = _function("kc_reference_evaluate")
    if function is None:
        return None
    struct = KcReference(**{name: float(values[name]) for name, _ in KcReference._fields_[:-1]})
    return NativeBlock(function, ctypes.addressof(struct), struct)


def monitor_block(alpha_crit: float, wind_nominal: float) -> NativeBlock | None:
    """The native σ of eq. (6): α∘ [rad], nominal wind [m/s]."""
    function = _function("kc_monitor_evaluate")
    if function is None:
        return None
    struct = KcMonitor(alpha_crit=alpha_crit, wind_nominal=wind_nominal)
    return NativeBlock(function, ctypes.addressof(struct), struct)


def _casadi(handle: Sequence[object] | None) -> KcCasadi | None:
    if handle is None:
        return None
    function, arg, res, iw, w = handle
    return KcCasadi(function=function, arg=arg, res=res, iw=iw, w=w)


def tracking_block(
    angle: object,
    terms: object,
    knots: np.ndarray,
    cl: np.ndarray,
    cd: np.ndarray,
    numbers: dict[str, float],
    polar_file: str,
) -> NativeBlock | None:
    """The native control law of :class:`orchestrator.dive.control.TrackingController`.

    Parameters
    ----------
    angle, terms : NativeFunction
        The controller's compiled casadi functions (``tracking_alpha``,
        ``tracking_terms``); None is returned when they run without native code.
    knots : ndarray
        The polar's knots [rad].
    cl, cd : ndarray
        ``(len(knots) - 1, 4)`` cubic coefficients per segment.
    numbers : dict
        The kite/winch parameters and controller gains named in ``KcTracking``.
    polar_file : str
        The polar's file, named when α leaves it.
    """
    function = _function("kc_tracking_evaluate")
    angle_c = _casadi(angle.c_handle())  # type: ignore[attr-defined]
    terms_c = _casadi(terms.c_handle())  # type: ignore[attr-defined]
    if function is None or angle_c is None or terms_c is None:
        return None
    knots = np.ascontiguousarray(knots, dtype=np.float64)
    cl = np.ascontiguousarray(cl, dtype=np.float64)
    cd = np.ascontiguousarray(cd, dtype=np.float64)
    if knots.ndim != 1 or knots.size < 2 or cl.shape != (knots.size - 1, 4) or cd.shape != cl.shape:
        raise ValueError("polar coefficients do not match the knots")
    struct = KcTracking(
        angle=angle_c,
        terms=terms_c,
        knots=knots.ctypes.data,
        n_knots=knots.size,
        cl=cl.ctypes.data,
        cd=cd.ctypes.data,
        polar_file=polar_file.encode(),
        **{name: float(numbers[name]) for name in _TRACKING_NUMBERS},
    )
    return NativeBlock(function, ctypes.addressof(struct), struct, (knots, cl, cd, angle, terms))


__all__ = ["NativeBlock", "monitor_block", "reference_block", "tracking_block"]

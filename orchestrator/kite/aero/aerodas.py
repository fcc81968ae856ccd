"""AERODAS: Spera's closed-form pre- and post-stall lift and drag model.

Source: D. A. Spera, *Models of Lift and Drag Coefficients of Stalled and
Unstalled Airfoils in Wind Turbines and Wind Tunnels*, NASA/CR-2008-215434
(Jacobs Technology / NASA Glenn, October 2008; errata July 2012). Spera fitted
the post-stall terms to, among others, Ostowari & Naik's NACA 44XX wind-tunnel
data (SERI/STR-217-2559; *Wind Engineering* 8:176-194, 1984), the source of
the paper's Fig. 2. Equation numbers below are the report's. This is our own
implementation of the published equations. The report's full text was not
at hand: the equations were read from two independent open implementations of
it (the AERODAS modules of the SUAVE aircraft-design code and of OpenCOPTER),
kept where both agree (where they differ, e.g. the ``G2`` constant 6.5 vs
0.65, and the ``ACL1`` correction using ``CL1max'`` vs ``CD1max'``, the
dimensionally and physically consistent reading is used), and the constants
were cross-checked against Spera's summary figure 2-16 of *Wind Turbine
Technology* (ed. Spera, 2nd ed., ASME Press, 2009: zero post-stall lift at 92
deg with slope −0.032/deg there, second lift peak ``CL2max`` at 41 deg =
92 − 51 deg).

The model, for a section of thickness ratio ``t/c`` on a blade of aspect ratio
``AR`` (``AR = inf`` is the 2-D section; all corrections then vanish):

Aspect-ratio corrections of the 2-D ("primed") inputs, eq. 5 (angles in deg
in the report, radians here; 18.2 deg ≈ 180/π² deg, the lifting-line factor)::

    ACL1   = ACL1'  + 18.2°·CL1max'·AR^−0.9
    S1     = S1' / (1 + 18.2°·S1'·AR^−0.9)
    ACD1   = ACD1'  + 18.2°·CL1max'·AR^−0.9
    CD1max = CD1max' + 0.280·CL1max'²·AR^−0.9
    CL1max = CL1max'·(0.67 + 0.33·exp(−(4.0/AR)²))

Pre-stall, eq. 6 and 7 (``A0`` zero-lift angle, ``M`` drag exponent)::

    RCL1 = S1·(ACL1 − A0) − CL1max,   N1 = 1 + CL1max/RCL1
    CL1  = S1·(α − A0) − RCL1·((α − A0)/(ACL1 − A0))^N1          α ≥ A0
    CL1  = S1·(α − A0) + RCL1·((A0 − α)/(ACL1 − A0))^N1          α < A0
    CD1  = CD0 + (CD1max − CD0)·((α − A0)/(ACD1 − A0))^M          2A0 − ACD1 ≤ α ≤ ACD1

(N1 makes ``CL1`` peak at ``(ACL1, CL1max)`` with zero slope.)

Post-stall, eq. 8-12::

    CL2max = F1·F2,  F1 = 1.190·(1 − (t/c)²),        F2 = 0.65 + 0.35·exp(−(9.0/AR)^2.3)
    CD2max = G1·G2,  G1 = 2.300·exp(−(0.65·t/c)^0.9), G2 = 0.52 + 0.48·exp(−(6.5/AR)^1.1)
    RCL2 = 1.632 − CL2max,   N2 = 1 + CL2max/RCL2
    CL2  = −0.032/°·(α − 92°) − RCL2·((92° − α)/51°)^N2         α ≤ 92°
    CL2  = −0.032/°·(α − 92°) + RCL2·((α − 92°)/51°)^N2         α > 92°
    CD2  = CD1max + (CD2max − CD1max)·sin((α − ACD1)/(90° − ACD1)·90°)   α > ACD1

Negative angles reflect about the zero-lift angle: with ``α' = 2A0 − α``,
``CL2(α) = −CL2(α')`` and ``CD2(α) = CD2(α')``. The coefficients are
``CL = max(CL1, CL2)`` above ``A0`` (``min`` below) and ``CD = max(CD1, CD2)``,
with ``CL2`` used beyond the stall angle only (``ACL1``, mirrored
``2A0 − ACL1``) and ``CD1 = 0`` outside its interval. Spera intends the model
for attack angles up to about 90 deg (and their mirror); it is not periodic.

With ``t/c = 0.15`` (NACA 4415) and ``AR = inf``: ``CD2max = 2.034``,
``CL2max = 1.163``; this is the ``C_d(90°) ≈ 2.0`` of the notes.

Every curve function here (:func:`pre_stall_cl`, :func:`pre_stall_cd`,
:func:`post_stall_cl`, :func:`post_stall_cd`, :func:`aerodas_cl`, :func:`aerodas_cd`)
takes ``alpha`` (array_like, the angle of attack [rad]; about ``[2·a0 − π/2, π/2]``
for the selected coefficients) and ``c`` (the model constants,
:class:`AerodasCoefficients`) and returns an ndarray of ``alpha``'s shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrator.errors import AerodasError

__all__ = [
    "AerodasCoefficients",
    "AerodasError",
    "AerodasSection",
    "aerodas_cd",
    "aerodas_cl",
    "aspect_ratio_correction",
    "cd2max",
    "cl2max",
    "post_stall_cd",
    "post_stall_cl",
    "pre_stall_cd",
    "pre_stall_cl",
]

FloatArray = NDArray[np.float64]

#: Angle of zero post-stall lift, eq. 11 [rad] (92 deg).
ALPHA_CL2_ZERO = math.radians(92.0)
#: Post-stall lift slope at 92 deg, eq. 11 [1/rad] (−0.032 per deg).
CL2_SLOPE_AT_ZERO = -0.032 * 180.0 / math.pi
#: Width of the post-stall lift hump, eq. 11 [rad] (51 deg: peak at 41 deg).
CL2_HUMP_WIDTH = math.radians(51.0)
#: Constant of eq. 11d, ``RCL2 = 1.632 − CL2max`` [-].
RCL2_BASE = 1.632
#: Lifting-line angle factor of eq. 5 [rad] (18.2 deg).
AR_ANGLE_FACTOR = math.radians(18.2)


@dataclass(frozen=True)
class AerodasSection:
    """Two-dimensional (infinite aspect ratio) inputs of AERODAS.

    Attributes
    ----------
    zero_lift_angle : float
        ``A0``, angle of zero lift [rad] (same for every aspect ratio).
    lift_slope : float
        ``S1'``, slope of the linear part of the lift curve [1/rad].
    stall_angle : float
        ``ACL1'``, angle of the pre-stall lift maximum [rad].
    cl_max : float
        ``CL1max'``, pre-stall lift maximum [-].
    stall_drag_angle : float
        ``ACD1'``, angle of the pre-stall drag maximum [rad] (usually the
        stall angle).
    cd_min : float
        ``CD0``, drag at the zero-lift angle [-].
    cd_stall : float
        ``CD1max'``, drag at ``ACD1'`` [-].
    thickness_ratio : float
        ``t/c``, maximum thickness over chord [-] (0.15 for NACA 4415).
    drag_exponent : float
        ``M`` of eq. 7 [-], default 2.
    """

    zero_lift_angle: float
    lift_slope: float
    stall_angle: float
    cl_max: float
    stall_drag_angle: float
    cd_min: float
    cd_stall: float
    thickness_ratio: float
    drag_exponent: float = 2.0


@dataclass(frozen=True)
class AerodasCoefficients:
    """AERODAS constants for one section and aspect ratio (eq. 5, 6, 8-11).

    Attributes
    ----------
    aspect_ratio : float
        ``AR`` [-] (``inf`` for the 2-D section).
    a0 : float
        Zero-lift angle [rad].
    s1 : float
        Linear lift slope [1/rad].
    acl1, cl1max : float
        Pre-stall lift maximum: angle [rad] and value [-].
    rcl1, n1 : float
        Eq. 6c and 6d [-].
    acd1, cd1max : float
        Pre-stall drag maximum: angle [rad] and value [-].
    cd0 : float
        Drag at ``a0`` [-].
    m : float
        Pre-stall drag exponent [-].
    cl2max, cd2max : float
        Post-stall maxima, eq. 8 [-].
    rcl2, n2 : float
        Eq. 11d and 11e [-].
    """

    aspect_ratio: float
    a0: float
    s1: float
    acl1: float
    cl1max: float
    rcl1: float
    n1: float
    acd1: float
    cd1max: float
    cd0: float
    m: float
    cl2max: float
    cd2max: float
    rcl2: float
    n2: float


def _check_aspect_ratio(aspect_ratio: float) -> None:
    if not (aspect_ratio > 0.0):  # also rejects NaN
        raise AerodasError("aspect_ratio", aspect_ratio, "must be > 0 (inf for 2-D)")


def _check_thickness(thickness_ratio: float) -> None:
    if not (0.0 <= thickness_ratio < 1.0):
        raise AerodasError("thickness_ratio", thickness_ratio, "must be in [0, 1)")


def cl2max(thickness_ratio: float, aspect_ratio: float = math.inf) -> float:
    """Post-stall lift maximum ``CL2max = F1·F2`` (Spera 2008, eq. 8a, 9).

    Parameters
    ----------
    thickness_ratio : float
        ``t/c`` [-].
    aspect_ratio : float, optional
        ``AR`` [-]; ``inf`` (default) for the 2-D section.

    Returns
    -------
    float
        ``CL2max`` [-], reached at 41 deg.

    Raises
    ------
    AerodasError
        If ``t/c`` is outside [0, 1) or ``AR <= 0``.
    """
    _check_thickness(thickness_ratio)
    _check_aspect_ratio(aspect_ratio)
    f1 = 1.190 * (1.0 - thickness_ratio**2)
    f2 = 1.0 if math.isinf(aspect_ratio) else 0.65 + 0.35 * math.exp(-((9.0 / aspect_ratio) ** 2.3))
    return f1 * f2


def cd2max(thickness_ratio: float, aspect_ratio: float = math.inf) -> float:
    """Post-stall drag maximum ``CD2max = G1·G2`` (Spera 2008, eq. 8b, 10) [-].

    Reached at 90 deg (2.034 for ``t/c = 0.15``, AR = inf); arguments and errors as
    :func:`cl2max`.
    """
    _check_thickness(thickness_ratio)
    _check_aspect_ratio(aspect_ratio)
    g1 = 2.300 * math.exp(-((0.65 * thickness_ratio) ** 0.9))
    g2 = 1.0 if math.isinf(aspect_ratio) else 0.52 + 0.48 * math.exp(-((6.5 / aspect_ratio) ** 1.1))
    return g1 * g2


def aspect_ratio_correction(
    section: AerodasSection, aspect_ratio: float = math.inf
) -> AerodasCoefficients:
    """Apply Spera's aspect-ratio corrections and derive the model constants.

    Parameters
    ----------
    section : AerodasSection
        Two-dimensional inputs (angles in rad, slope in 1/rad).
    aspect_ratio : float, optional
        ``AR`` [-]; ``inf`` (default, the paper's assumption) leaves the 2-D
        values unchanged.

    Returns
    -------
    AerodasCoefficients

    Raises
    ------
    AerodasError
        If an input is outside the model's domain: ``AR <= 0``, ``t/c`` not in
        [0, 1), a non-positive slope, maximum or drag, a stall angle not
        above ``A0`` or not below 90 deg, or a stall point on or above the
        linear lift line (``RCL1 <= 0``, so no peak exists).
    """
    s = section
    _check_aspect_ratio(aspect_ratio)
    _check_thickness(s.thickness_ratio)
    for name, value in (
        ("lift_slope", s.lift_slope),
        ("cl_max", s.cl_max),
        ("cd_min", s.cd_min),
        ("cd_stall", s.cd_stall),
        ("drag_exponent", s.drag_exponent),
    ):
        if not (value > 0.0 and math.isfinite(value)):
            raise AerodasError(name, value, "must be finite and > 0")
    if not math.isfinite(s.zero_lift_angle):
        raise AerodasError("zero_lift_angle", s.zero_lift_angle, "must be finite")
    for name, value in (("stall_angle", s.stall_angle), ("stall_drag_angle", s.stall_drag_angle)):
        if not (s.zero_lift_angle < value < math.pi / 2):
            raise AerodasError(name, value, "must lie between the zero-lift angle and pi/2 rad")

    k = 0.0 if math.isinf(aspect_ratio) else aspect_ratio**-0.9
    acl1 = s.stall_angle + AR_ANGLE_FACTOR * s.cl_max * k
    s1 = s.lift_slope / (1.0 + AR_ANGLE_FACTOR * s.lift_slope * k)
    acd1 = s.stall_drag_angle + AR_ANGLE_FACTOR * s.cl_max * k
    cd1max = s.cd_stall + 0.280 * s.cl_max**2 * k
    cl1max = s.cl_max * (
        1.0 if math.isinf(aspect_ratio) else 0.67 + 0.33 * math.exp(-((4.0 / aspect_ratio) ** 2))
    )
    if not acd1 < math.pi / 2:
        raise AerodasError(
            "stall_drag_angle", s.stall_drag_angle, "corrected ACD1 reaches pi/2 rad"
        )
    rcl1 = s1 * (acl1 - s.zero_lift_angle) - cl1max
    if not rcl1 > 0.0:
        raise AerodasError(
            "cl_max",
            s.cl_max,
            f"the stall point must lie below the linear lift line (RCL1 = {rcl1!r} <= 0)",
        )
    c2l = cl2max(s.thickness_ratio, aspect_ratio)
    c2d = cd2max(s.thickness_ratio, aspect_ratio)
    rcl2 = RCL2_BASE - c2l
    return AerodasCoefficients(
        aspect_ratio=aspect_ratio,
        a0=s.zero_lift_angle,
        s1=s1,
        acl1=acl1,
        cl1max=cl1max,
        rcl1=rcl1,
        n1=1.0 + cl1max / rcl1,
        acd1=acd1,
        cd1max=cd1max,
        cd0=s.cd_min,
        m=s.drag_exponent,
        cl2max=c2l,
        cd2max=c2d,
        rcl2=rcl2,
        n2=1.0 + c2l / rcl2,
    )


def pre_stall_cl(alpha: ArrayLike, c: AerodasCoefficients) -> FloatArray:
    """Pre-stall lift ``CL1`` (Spera 2008, eq. 6a, 6b), odd about ``A0``.

    Returns
    -------
    ndarray
        ``CL1`` [-]; it peaks at ``(acl1, cl1max)`` and falls steeply beyond,
        which is how AERODAS represents the stall drop.
    """
    a = np.asarray(alpha, dtype=np.float64)
    x = (a - c.a0) / (c.acl1 - c.a0)
    return c.s1 * (a - c.a0) - c.rcl1 * np.sign(x) * np.abs(x) ** c.n1


def pre_stall_cd(alpha: ArrayLike, c: AerodasCoefficients) -> FloatArray:
    """Pre-stall drag ``CD1`` (Spera 2008, eq. 7), zero outside its interval.

    Returns
    -------
    ndarray
        ``CD1`` [-] on ``[2·a0 − acd1, acd1]``, 0 elsewhere (so that
        ``max(CD1, CD2)`` selects the post-stall drag there).
    """
    a = np.asarray(alpha, dtype=np.float64)
    x = np.abs(a - c.a0) / (c.acd1 - c.a0)
    inside = (a >= 2.0 * c.a0 - c.acd1) & (a <= c.acd1)
    return np.where(inside, c.cd0 + (c.cd1max - c.cd0) * np.minimum(x, 1.0) ** c.m, 0.0)


def _post_stall_cl_branch(a: FloatArray, c: AerodasCoefficients) -> FloatArray:
    above = a > ALPHA_CL2_ZERO
    x = np.abs(a - ALPHA_CL2_ZERO) / CL2_HUMP_WIDTH
    hump = c.rcl2 * x**c.n2
    return CL2_SLOPE_AT_ZERO * (a - ALPHA_CL2_ZERO) + np.where(above, hump, -hump)


def post_stall_cl(alpha: ArrayLike, c: AerodasCoefficients) -> FloatArray:
    """Post-stall lift ``CL2`` (Spera 2008, eq. 11), reflected below ``A0``.

    The formula is evaluated wherever asked (no gating to the stall region),
    so it is a smooth function on each side of ``A0``; :func:`aerodas_cl`
    applies Spera's selection rules.

    Returns
    -------
    ndarray
        ``CL2`` [-]: zero at 92 deg, ``cl2max`` at 41 deg; for ``α < a0``,
        ``−CL2(2·a0 − α)``.
    """
    a = np.asarray(alpha, dtype=np.float64)
    neg = a < c.a0
    mirrored = np.where(neg, 2.0 * c.a0 - a, a)
    value = _post_stall_cl_branch(mirrored, c)
    return np.where(neg, -value, value)


def post_stall_cd(alpha: ArrayLike, c: AerodasCoefficients) -> FloatArray:
    """Post-stall drag ``CD2`` (Spera 2008, eq. 12), reflected below ``A0``.

    Evaluated wherever asked (no gating); below ``acd1`` the sine keeps
    falling, so ``CD2 < cd1max`` there and :func:`aerodas_cd` ignores it.

    Returns
    -------
    ndarray
        ``CD2`` [-]: ``cd1max`` at ``acd1``, ``cd2max`` at 90 deg; for
        ``α < a0`` the value at ``2·a0 − α``.
    """
    a = np.asarray(alpha, dtype=np.float64)
    mirrored = np.where(a < c.a0, 2.0 * c.a0 - a, a)
    phase = (mirrored - c.acd1) / (math.pi / 2 - c.acd1) * (math.pi / 2)
    return c.cd1max + (c.cd2max - c.cd1max) * np.sin(phase)


def aerodas_cl(alpha: ArrayLike, c: AerodasCoefficients) -> FloatArray:
    """AERODAS lift coefficient with Spera's selection rules.

    ``CL1`` between the stall angles ``2·a0 − acl1`` and ``acl1``; beyond,
    ``max(CL1, CL2)`` above ``a0`` and ``min(CL1, CL2)`` below. The result is
    continuous but has slope jumps where the branches cross (use
    :mod:`orchestrator.kite.aero.build_default_polar` for a C¹ polar).

    Returns
    -------
    ndarray
        ``C_l`` [-].
    """
    a = np.asarray(alpha, dtype=np.float64)
    cl1 = pre_stall_cl(a, c)
    cl2 = post_stall_cl(a, c)
    upper = np.where(a >= c.acl1, np.maximum(cl1, cl2), cl1)
    lower = np.where(a <= 2.0 * c.a0 - c.acl1, np.minimum(cl1, cl2), cl1)
    return np.where(a >= c.a0, upper, lower)


def aerodas_cd(alpha: ArrayLike, c: AerodasCoefficients) -> FloatArray:
    """AERODAS drag coefficient with Spera's selection rules.

    ``CD1`` on ``[2·a0 − acd1, acd1]``, ``CD2`` (reflected about ``a0``)
    outside; continuous at ``acd1`` where both equal ``cd1max``.

    Returns
    -------
    ndarray
        ``C_d`` [-].
    """
    a = np.asarray(alpha, dtype=np.float64)
    inside = (a >= 2.0 * c.a0 - c.acd1) & (a <= c.acd1)
    return np.where(inside, pre_stall_cd(a, c), post_stall_cd(a, c))

"""Aerodynamic polar of the kite section: file format and C¹ interpolation.

A polar file is UTF-8 text::

    # provenance comment lines (any number, each starting with '#')
    alpha_deg,cl,cd
    -90.000,-0.341221,1.998112
    ...

The header line is exactly ``alpha_deg,cl,cd``; every following line is one
row of three decimal numbers (angle of attack in degrees, lift and drag
coefficients, dimensionless) with strictly increasing ``alpha_deg``; at least
four rows. Anything else is a :class:`PolarError` naming the file, the line
number (1-based) and the offending text.

Interpolation rule (shared, bit for bit in intent, with the KitePlant C code;
do not change one without the other). Knots ``α_i`` are the file angles in
radians (``deg·π/180``), values ``y_i``. With ``h_i = α_{i+1} − α_i`` and
``d_i = (y_{i+1} − y_i)/h_i``, the knot slopes are Bessel's (the slope at
``α_i`` of the parabola through three neighbouring points)::

    m_i     = (h_i·d_{i−1} + h_{i−1}·d_i) / (h_{i−1} + h_i)              0 < i < n−1
    m_0     = ((2h_0 + h_1)·d_0 − h_0·d_1) / (h_0 + h_1)
    m_{n−1} = ((2h_{n−2} + h_{n−3})·d_{n−2} − h_{n−2}·d_{n−3}) / (h_{n−2} + h_{n−3})

and on ``[α_i, α_{i+1}]`` with ``t = (α − α_i)/h_i`` the cubic Hermite::

    y = (2t³−3t²+1)·y_i + (t³−2t²+t)·h_i·m_i + (−2t³+3t²)·y_{i+1} + (t³−t²)·h_i·m_{i+1}

The segment is found by binary search, ``searchsorted(knots, α, 'right') − 1``
clipped to ``[0, n−2]``: an angle on an interior knot uses the segment to its
right, ``α = α_{n−1}`` the last one. The interpolant passes through every knot,
is C¹ (value and slope continuous; the second derivative jumps at knots) and
reproduces any quadratic exactly. Angles outside ``[α_0, α_{n−1}]`` are an
error: no extrapolation, no clamping.

The slope formulas are the standard three-point (Bessel) derivative estimate
of piecewise cubic Hermite interpolation, e.g. C. de Boor, *A Practical Guide
to Splines* (Springer, 1978/2001), ch. IV.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from orchestrator.errors import KitecosimError
from orchestrator.paths import REPO_ROOT

__all__ = [
    "HEADER",
    "MIN_ROWS",
    "HermiteCoefficients",
    "Polar",
    "PolarError",
    "bessel_slopes",
    "hermite_coefficients",
    "read_polar",
    "write_polar",
]

#: The data header line of a polar file, exactly.
HEADER = "alpha_deg,cl,cd"

#: The KitePlant default polar (the file the FMU loads; built by
#: :mod:`orchestrator.kite.aero.build_default_polar`).
DEFAULT_POLAR = REPO_ROOT / "models" / "kite_plant" / "resources" / "naca4415.csv"

#: Fewest data rows a polar file may have (the end slopes need four knots'
#: worth of differences to be independent of each other).
MIN_ROWS = 4

# A plain decimal number: optional sign, digits with an optional fraction (or a
# bare fraction), optional exponent. Deliberately stricter than float(), which
# also accepts 'nan', 'inf', 'infinity' and digit separators like '1_0'.
_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")

FloatArray = NDArray[np.float64]


class PolarError(KitecosimError, ValueError):
    """A polar file, table or query that breaks the polar rules.

    Parameters
    ----------
    message : str
        What is wrong.
    file : str or os.PathLike or None
        The polar file concerned, if any.
    line : int or None
        1-based line number in ``file``, if the problem is on one line.
    value : object
        The offending text or number.

    Attributes
    ----------
    file : str or None
        As given, converted to ``str``.
    line : int or None
        As given.
    value : object
        As given.
    reason : str
        ``message`` without the location prefix.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        line: int | None = None,
        value: object = None,
    ) -> None:
        self.file = None if file is None else str(file)
        self.line = line
        self.value = value
        self.reason = message
        where = self.file if self.file is not None else "<polar>"
        if line is not None:
            where = f"{where}:{line}"
        super().__init__(f"{where}: {message} (value: {value!r})")


def bessel_slopes(x: FloatArray, y: FloatArray) -> FloatArray:
    """Knot slopes of the shared interpolation rule (Bessel, three-point).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Strictly increasing knots (any unit; the polar uses rad), ``n >= 3``.
    y : ndarray, shape (n,)
        Values at the knots.

    Returns
    -------
    ndarray, shape (n,)
        ``dy/dx`` estimate at each knot, in units of ``y`` per unit of ``x``
        (per rad for a polar): interior ones from the parabola through
        ``x_{i-1}, x_i, x_{i+1}``; end ones from the parabola through the first
        (last) three knots evaluated at the end knot.

    Raises
    ------
    PolarError
        If fewer than three knots are given or shapes differ.
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape or x.size < 3:
        raise PolarError(
            "slopes need two 1-D arrays of equal length >= 3",
            value=(x.shape, y.shape),
        )
    h = np.diff(x)
    d = np.diff(y) / h
    m = np.empty_like(x)
    m[1:-1] = (h[1:] * d[:-1] + h[:-1] * d[1:]) / (h[:-1] + h[1:])
    m[0] = ((2.0 * h[0] + h[1]) * d[0] - h[0] * d[1]) / (h[0] + h[1])
    m[-1] = ((2.0 * h[-1] + h[-2]) * d[-1] - h[-1] * d[-2]) / (h[-1] + h[-2])
    return m


def _read_only(a: ArrayLike) -> FloatArray:
    out = np.array(a, dtype=np.float64)  # always a private copy
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Polar:
    """A lift/drag polar with its precomputed C¹ Hermite slopes.

    Build one with :meth:`from_arrays` or :func:`read_polar`; evaluate it with
    :meth:`cl`, :meth:`cd`, :meth:`dcl`, :meth:`dcd` (angle of attack in rad,
    scalars or arrays). All arrays are read-only copies.

    Attributes
    ----------
    alpha : ndarray, shape (n,)
        Knots, angle of attack [rad], strictly increasing.
    cl_knots, cd_knots : ndarray, shape (n,)
        Lift and drag coefficients at the knots [-].
    cl_slopes, cd_slopes : ndarray, shape (n,)
        Bessel knot slopes ``dC/dα`` [1/rad] (see the module docstring).
    source : str
        Provenance text (the file's comment lines without their ``#``).
    file : str or None
        File the polar was read from, for error messages.
    """

    alpha: FloatArray
    cl_knots: FloatArray
    cd_knots: FloatArray
    cl_slopes: FloatArray = field(repr=False)
    cd_slopes: FloatArray = field(repr=False)
    source: str = ""
    file: str | None = None

    @classmethod
    def from_arrays(
        cls,
        alpha: ArrayLike,
        cl: ArrayLike,
        cd: ArrayLike,
        *,
        source: str = "",
        file: str | Path | None = None,
    ) -> Polar:
        """Build a polar from knot arrays, computing the Hermite slopes.

        Parameters
        ----------
        alpha : array_like, shape (n,)
            Angle of attack knots [rad], finite, strictly increasing, n >= 4.
        cl, cd : array_like, shape (n,)
            Lift and drag coefficients at the knots [-], finite.
        source : str, optional
            Provenance text.
        file : str or os.PathLike, optional
            File name used in error messages.

        Returns
        -------
        Polar

        Raises
        ------
        PolarError
            On wrong shapes, fewer than :data:`MIN_ROWS` knots, non-finite
            values or non-increasing angles (the message names the 1-based
            row; ``line`` is None since no file line is involved).
        """
        a = np.asarray(alpha, dtype=np.float64)
        y_l = np.asarray(cl, dtype=np.float64)
        y_d = np.asarray(cd, dtype=np.float64)
        if a.ndim != 1 or a.shape != y_l.shape or a.shape != y_d.shape:
            raise PolarError(
                "alpha, cl and cd must be 1-D arrays of one length",
                file=file,
                value=(a.shape, y_l.shape, y_d.shape),
            )
        if a.size < MIN_ROWS:
            raise PolarError(f"a polar needs at least {MIN_ROWS} rows", file=file, value=a.size)
        for name, arr in (("alpha", a), ("cl", y_l), ("cd", y_d)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise PolarError(
                    f"{name} is not finite in row {bad[0] + 1}",
                    file=file,
                    value=float(arr[bad[0]]),
                )
        steps = np.diff(a)
        bad = np.flatnonzero(~(steps > 0.0))
        if bad.size:
            k = int(bad[0]) + 1
            raise PolarError(
                f"alpha must be strictly increasing; row {k + 1} does not exceed row {k}",
                file=file,
                value=float(a[k]),
            )
        return cls(
            alpha=_read_only(a),
            cl_knots=_read_only(y_l),
            cd_knots=_read_only(y_d),
            cl_slopes=_read_only(bessel_slopes(a, y_l)),
            cd_slopes=_read_only(bessel_slopes(a, y_d)),
            source=source,
            file=None if file is None else str(file),
        )

    @property
    def alpha_min(self) -> float:
        """Smallest angle of attack covered [rad]."""
        return float(self.alpha[0])

    @property
    def alpha_max(self) -> float:
        """Largest angle of attack covered [rad]."""
        return float(self.alpha[-1])

    # -- evaluation ---------------------------------------------------------

    def _locate(self, alpha: ArrayLike) -> tuple[FloatArray, NDArray[np.intp], FloatArray]:
        """Check the range and return (angles, segment indices, local t)."""
        a = np.asarray(alpha, dtype=np.float64)
        knots = self.alpha
        bad = np.flatnonzero(~((a >= knots[0]) & (a <= knots[-1])).ravel())
        if bad.size:
            v = float(a.ravel()[bad[0]])
            raise PolarError(
                "angle of attack outside the polar range "
                f"[{knots[0]!r}, {knots[-1]!r}] rad = "
                f"[{math.degrees(knots[0]):.6g}, {math.degrees(knots[-1]):.6g}] deg "
                f"(got {math.degrees(v) if math.isfinite(v) else v:.6g} deg); "
                "the polar is never extrapolated",
                file=self.file,
                value=v,
            )
        i = np.clip(np.searchsorted(knots, a, side="right") - 1, 0, knots.size - 2)
        t = (a - knots[i]) / (knots[i + 1] - knots[i])
        return a, i, t

    def _value(self, alpha: ArrayLike, y: FloatArray, m: FloatArray) -> FloatArray:
        _, i, t = self._locate(alpha)
        h = self.alpha[i + 1] - self.alpha[i]
        t2 = t * t
        t3 = t2 * t
        return (
            (2.0 * t3 - 3.0 * t2 + 1.0) * y[i]
            + (t3 - 2.0 * t2 + t) * h * m[i]
            + (-2.0 * t3 + 3.0 * t2) * y[i + 1]
            + (t3 - t2) * h * m[i + 1]
        )

    def _slope(self, alpha: ArrayLike, y: FloatArray, m: FloatArray) -> FloatArray:
        _, i, t = self._locate(alpha)
        h = self.alpha[i + 1] - self.alpha[i]
        t2 = t * t
        # Same operation order as the C code (kp_hermite_eval), so both agree
        # to the last bit on IEEE doubles.
        return (
            (6.0 * t2 - 6.0 * t) * y[i]
            + (3.0 * t2 - 4.0 * t + 1.0) * h * m[i]
            + (-6.0 * t2 + 6.0 * t) * y[i + 1]
            + (3.0 * t2 - 2.0 * t) * h * m[i + 1]
        ) / h

    @overload
    def cl(self, alpha: float) -> float: ...
    @overload
    def cl(self, alpha: NDArray[np.floating]) -> FloatArray: ...
    def cl(self, alpha: ArrayLike) -> float | FloatArray:
        """Lift coefficient.

        Parameters
        ----------
        alpha : float or array_like
            Angle of attack [rad], inside ``[alpha_min, alpha_max]``.

        Returns
        -------
        float or ndarray
            ``C_l`` [-], same shape as ``alpha`` (a float for a scalar).

        Raises
        ------
        PolarError
            If any angle is outside the polar range or NaN.
        """
        return _scalar_or_array(alpha, self._value(alpha, self.cl_knots, self.cl_slopes))

    @overload
    def cd(self, alpha: float) -> float: ...
    @overload
    def cd(self, alpha: NDArray[np.floating]) -> FloatArray: ...
    def cd(self, alpha: ArrayLike) -> float | FloatArray:
        """Drag coefficient.

        Parameters
        ----------
        alpha : float or array_like
            Angle of attack [rad], inside ``[alpha_min, alpha_max]``.

        Returns
        -------
        float or ndarray
            ``C_d`` [-], same shape as ``alpha`` (a float for a scalar).

        Raises
        ------
        PolarError
            If any angle is outside the polar range or NaN.
        """
        return _scalar_or_array(alpha, self._value(alpha, self.cd_knots, self.cd_slopes))

    @overload
    def dcl(self, alpha: float) -> float: ...
    @overload
    def dcl(self, alpha: NDArray[np.floating]) -> FloatArray: ...
    def dcl(self, alpha: ArrayLike) -> float | FloatArray:
        """Lift slope ``dC_l/dα`` of the interpolant.

        Parameters
        ----------
        alpha : float or array_like
            Angle of attack [rad], inside ``[alpha_min, alpha_max]``.

        Returns
        -------
        float or ndarray
            ``dC_l/dα`` [1/rad], continuous in ``alpha``.

        Raises
        ------
        PolarError
            If any angle is outside the polar range or NaN.
        """
        return _scalar_or_array(alpha, self._slope(alpha, self.cl_knots, self.cl_slopes))

    @overload
    def dcd(self, alpha: float) -> float: ...
    @overload
    def dcd(self, alpha: NDArray[np.floating]) -> FloatArray: ...
    def dcd(self, alpha: ArrayLike) -> float | FloatArray:
        """Drag slope ``dC_d/dα`` of the interpolant.

        Parameters
        ----------
        alpha : float or array_like
            Angle of attack [rad], inside ``[alpha_min, alpha_max]``.

        Returns
        -------
        float or ndarray
            ``dC_d/dα`` [1/rad], continuous in ``alpha``.

        Raises
        ------
        PolarError
            If any angle is outside the polar range or NaN.
        """
        return _scalar_or_array(alpha, self._slope(alpha, self.cd_knots, self.cd_slopes))


def _scalar_or_array(alpha: ArrayLike, out: FloatArray) -> float | FloatArray:
    return float(out) if np.ndim(alpha) == 0 else out


# -- per-segment polynomial form ------------------------------------------------


@dataclass(frozen=True, eq=False)
class HermiteCoefficients:
    """Per-segment cubic coefficients of a polar's interpolant.

    On segment ``k`` (``knots[k] <= α < knots[k+1]``, the last one closed)
    with the local offset ``s = α − knots[k]`` [rad]::

        C_l(α) = cl[k, 0] + cl[k, 1]·s + cl[k, 2]·s² + cl[k, 3]·s³

    and likewise for ``C_d``; this is algebraically the Hermite form of
    :class:`Polar`. Units: column ``j`` is in ``1/rad**j``.

    For a symbolic model (e.g. casadi SX) select the segment with
    piecewise-constant functions over the interior knots, which follow the
    same right-continuous segment choice as :class:`Polar`::

        brk = knots[1:-1]
        s = alpha - casadi.pw_const(alpha, brk, knots[:-1])
        c = [casadi.pw_const(alpha, brk, cl[:, j]) for j in range(4)]
        cl_expr = c[0] + s * (c[1] + s * (c[2] + s * c[3]))

    (pw_const is constant per segment, so its derivative is zero and
    ``jacobian(cl_expr, alpha)`` is the interpolant's slope.) Outside the knot
    range such an expression extrapolates; keep ``alpha`` bounded there.

    Attributes
    ----------
    knots : ndarray, shape (n,)
        Angle of attack knots [rad].
    cl, cd : ndarray, shape (n-1, 4)
        Coefficients ``[c0, c1, c2, c3]`` per segment.
    """

    knots: FloatArray
    cl: FloatArray
    cd: FloatArray


def _segment_coefficients(x: FloatArray, y: FloatArray, m: FloatArray) -> FloatArray:
    # Expanding the Hermite basis in s = t·h gives
    #   y_i + m_i s + (3d − 2m_i − m_{i+1})/h s² + (m_i + m_{i+1} − 2d)/h² s³.
    h = np.diff(x)
    d = np.diff(y) / h
    c = np.empty((x.size - 1, 4))
    c[:, 0] = y[:-1]
    c[:, 1] = m[:-1]
    c[:, 2] = (3.0 * d - 2.0 * m[:-1] - m[1:]) / h
    c[:, 3] = (m[:-1] + m[1:] - 2.0 * d) / (h * h)
    return c


def hermite_coefficients(polar: Polar) -> HermiteCoefficients:
    """Cubic coefficients of each segment of ``polar``'s interpolant.

    Parameters
    ----------
    polar : Polar
        The polar.

    Returns
    -------
    HermiteCoefficients
        Knots [rad] and, for ``C_l`` and ``C_d``, an ``(n-1, 4)`` array of
        coefficients of ``1, s, s², s³`` with ``s = α − knots[k]`` [rad] on
        segment ``k``; see :class:`HermiteCoefficients` for use with casadi.
    """
    return HermiteCoefficients(
        knots=polar.alpha,
        cl=_read_only(_segment_coefficients(polar.alpha, polar.cl_knots, polar.cl_slopes)),
        cd=_read_only(_segment_coefficients(polar.alpha, polar.cd_knots, polar.cd_slopes)),
    )


# -- file I/O -------------------------------------------------------------------


def _parse_number(text: str, path: Path, lineno: int, column: str) -> float:
    token = text.strip()
    if not _NUMBER.fullmatch(token):
        raise PolarError(f"{column} is not a decimal number", file=path, line=lineno, value=text)
    value = float(token)
    if not math.isfinite(value):  # e.g. 1e999 overflows to inf
        raise PolarError(f"{column} is not finite", file=path, line=lineno, value=text)
    return value


def read_polar(path: str | Path) -> Polar:
    """Read and validate a polar file.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file (format in the module docstring).

    Returns
    -------
    Polar
        Knots converted to rad; ``source`` holds the comment lines.

    Raises
    ------
    PolarError
        On a missing or unreadable file, a wrong or missing header, a row
        without exactly three fields, a malformed or non-finite number, an
        angle not strictly above the previous one, or fewer than
        :data:`MIN_ROWS` rows; ``line`` is the 1-based line number.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PolarError(f"cannot read polar file: {exc}", file=p, value=str(p)) from exc
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # the newline that ends the last line

    comments: list[str] = []
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        comments.append(lines[k][1:].removeprefix(" ").rstrip("\r"))
        k += 1
    if k == len(lines):
        raise PolarError(f"missing header line {HEADER!r}", file=p, line=k + 1, value="")
    header = lines[k].rstrip("\r")
    if header != HEADER:
        raise PolarError(f"header must be exactly {HEADER!r}", file=p, line=k + 1, value=header)

    alpha_deg: list[float] = []
    cl: list[float] = []
    cd: list[float] = []
    for lineno, raw in enumerate(lines[k + 1 :], start=k + 2):
        row = raw.rstrip("\r")
        fields = row.split(",")
        if len(fields) != 3:
            raise PolarError(
                f"a row needs exactly 3 comma-separated fields, found {len(fields)}",
                file=p,
                line=lineno,
                value=row,
            )
        a = _parse_number(fields[0], p, lineno, "alpha_deg")
        if alpha_deg and not a > alpha_deg[-1]:
            raise PolarError(
                f"alpha_deg must be strictly increasing (previous row: {alpha_deg[-1]!r})",
                file=p,
                line=lineno,
                value=fields[0],
            )
        alpha_deg.append(a)
        cl.append(_parse_number(fields[1], p, lineno, "cl"))
        cd.append(_parse_number(fields[2], p, lineno, "cd"))

    if len(alpha_deg) < MIN_ROWS:
        raise PolarError(
            f"a polar needs at least {MIN_ROWS} data rows, found {len(alpha_deg)}",
            file=p,
            line=len(lines),
            value=len(alpha_deg),
        )
    alpha = np.asarray(alpha_deg) * (math.pi / 180.0)
    return Polar.from_arrays(alpha, cl, cd, source="\n".join(comments), file=p)


def _format_fixed(value: float, decimals: int) -> str:
    # round() first, then + 0.0, so that tiny negatives print as 0.000 not -0.000.
    return f"{round(value, decimals) + 0.0:.{decimals}f}"


def write_polar(
    path: str | Path,
    alpha_deg: ArrayLike,
    cl: ArrayLike,
    cd: ArrayLike,
    header_lines: Sequence[str],
    *,
    alpha_decimals: int = 3,
    value_decimals: int = 6,
) -> None:
    """Write a polar file with fixed-decimal formatting (byte-reproducible).

    Parameters
    ----------
    path : str or os.PathLike
        Output file; parent folders are created.
    alpha_deg : array_like, shape (n,)
        Angle of attack [deg], strictly increasing after rounding, n >= 4.
    cl, cd : array_like, shape (n,)
        Lift and drag coefficients [-], finite.
    header_lines : sequence of str
        Provenance lines, written as ``# <line>``; must not contain newlines.
    alpha_decimals : int, optional
        Decimals written for ``alpha_deg`` (default 3).
    value_decimals : int, optional
        Decimals written for ``cl`` and ``cd`` (default 6).

    Raises
    ------
    PolarError
        If the table would not read back as a valid polar (shape, count,
        non-finite value, non-increasing angle after rounding) or a header
        line holds a newline; ``line`` is the file line the row would take.
    """
    p = Path(path)
    a = np.asarray(alpha_deg, dtype=np.float64)
    y_l = np.asarray(cl, dtype=np.float64)
    y_d = np.asarray(cd, dtype=np.float64)
    if a.ndim != 1 or a.shape != y_l.shape or a.shape != y_d.shape:
        raise PolarError(
            "alpha_deg, cl and cd must be 1-D arrays of one length",
            file=p,
            value=(a.shape, y_l.shape, y_d.shape),
        )
    if a.size < MIN_ROWS:
        raise PolarError(f"a polar needs at least {MIN_ROWS} rows", file=p, value=a.size)
    out = []
    for n, text in enumerate(header_lines, start=1):
        if "\n" in text or "\r" in text:
            raise PolarError("header line contains a line break", file=p, line=n, value=text)
        out.append(f"# {text}".rstrip())
    out.append(HEADER)
    first = len(out) + 1
    previous: float | None = None
    for r in range(a.size):
        lineno = first + r
        for name, arr in (("alpha_deg", a), ("cl", y_l), ("cd", y_d)):
            if not math.isfinite(arr[r]):
                raise PolarError(f"{name} is not finite", file=p, line=lineno, value=float(arr[r]))
        a_txt = _format_fixed(float(a[r]), alpha_decimals)
        if previous is not None and not float(a_txt) > previous:
            raise PolarError(
                f"alpha_deg must be strictly increasing after rounding to "
                f"{alpha_decimals} decimals (previous row: {previous!r})",
                file=p,
                line=lineno,
                value=float(a[r]),
            )
        previous = float(a_txt)
        out.append(
            f"{a_txt},{_format_fixed(float(y_l[r]), value_decimals)},"
            f"{_format_fixed(float(y_d[r]), value_decimals)}"
        )
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write("\n".join(out) + "\n")

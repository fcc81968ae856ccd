"""Build the default NACA 4415 polar ``models/kite_plant/resources/naca4415.csv``.

Run ``python -m orchestrator.kite.aero.build_default_polar [--out PATH] [--check]``.

The paper (Saraiva et al. 2014, Fig. 2) uses Ostowari & Naik's NACA 4415 data
at infinite aspect ratio, which is not available as numbers
(``shared/notes/aero-data.md``). The default polar is therefore a model with
a few parameters (:class:`PolarParameters`), initialised from public data:

* attached-flow lift: zero-lift angle and lift slope from a straight line
  through the XFOIL 6.99 polar (Re 1e6, Ncrit 9) on 0...8 deg, bent over to the
  Ohio State University stall point (C_l,max = 1.354 at 14.3 deg, NREL/TP-442-
  7815, run 57) by Spera's AERODAS pre-stall lift law (eq. 6);
* attached-flow drag: a quadratic drag bucket
  ``C_d = cd_min + k·(α − α_dmin)²`` fitted to the same XFOIL polar on 0...10 deg;
* post-stall lift and drag: AERODAS (Spera 2008, eq. 8-12; Spera fitted these
  terms to Ostowari & Naik's NACA 44XX data), stall drag from the OSU point;
* joins: where the attached and the post-stall curves meet, a C¹ smooth
  maximum ``smax(a, b) = max(a, b) + (w − |a − b|)²/(4w)`` for ``|a − b| < w``
  (exactly ``max`` elsewhere) replaces AERODAS' plain ``max``, so the table has
  no slope jumps; negative angles follow AERODAS' reflection about the
  zero-lift angle (lift odd, post-stall drag even about ``A0``).

:func:`fit_attached_parameters` redoes the XFOIL fits, which are the initial
values (:data:`orchestrator.dive.polar_calibration.INITIAL_PARAMETERS`). Three
attached-flow defaults are *identified* on the paper's Table 1 instead (issue
4): the zero-lift angle, the lift slope and the minimum drag, fitted by
``python -m orchestrator.dive.polar_calibration`` to the printed P_cyc of the declared
rows (α∘, σ_ref) = (−3, 3), (−3, 8), (−2, 4) deg (P_cyc only; every other row
and column is validation, see ``docs/polar-sensitivity.md``). The drag-bucket
shape and the stall point keep their public-data values.
:func:`build_polar` is a pure function of the parameters (no file is read), so
the file is byte-identical on every rerun.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from orchestrator.errors import PolarParameterError
from orchestrator.kite.aero.aerodas import (
    AerodasCoefficients,
    AerodasSection,
    aspect_ratio_correction,
    post_stall_cd,
    post_stall_cl,
    pre_stall_cl,
)
from orchestrator.kite.aero.polar import Polar, read_polar, write_polar
from orchestrator.paths import REPO_ROOT

__all__ = [
    "DEFAULT_OUT",
    "GENERATOR_COMMAND",
    "PolarParameterError",
    "PolarParameters",
    "XFOIL_FILE",
    "build_polar",
    "fit_attached_parameters",
    "header_lines",
    "main",
    "write_default_polar",
]

FloatArray = NDArray[np.float64]

_REPO = REPO_ROOT
#: Where the default polar lives (a resource of the KitePlant FMU).
DEFAULT_OUT = _REPO / "models" / "kite_plant" / "resources" / "naca4415.csv"
#: The XFOIL polar the attached-flow parameters were fitted to (in shared/).
XFOIL_FILE = _REPO.parent / "shared" / "data" / "naca4415_xfoil_Re1e6_prioli04_AA209_VLM.csv"
#: The command written into the file header.
GENERATOR_COMMAND = "python -m orchestrator.kite.aero.build_default_polar"

#: Fit windows of :func:`fit_attached_parameters` [deg]: XFOIL's lift is straight
#: (within 1.5 %) up to 8 deg and its drag a clean bucket up to 10 deg.
LIFT_FIT_RANGE_DEG = (0.0, 8.0)
DRAG_FIT_RANGE_DEG = (0.0, 10.0)


@dataclass(frozen=True)
class PolarParameters:
    """Parameters of the default polar (degrees at this edge, named *_deg).

    Attributes
    ----------
    zero_lift_angle_deg : float
        ``A0`` [deg]. Calibrated on Table 1 (issue 4): −3.03 (fit −3.0321,
        rounded). XFOIL fit: −4.467.
    lift_slope_per_deg : float
        ``S1``, linear lift slope [1/deg]. Calibrated on Table 1 (issue 4):
        0.0872 (fit 0.087159, rounded). XFOIL fit (Re 1e6): 0.10686.
    stall_angle_deg : float
        ``ACL1``, angle of the lift maximum [deg]. OSU run 57: 14.3.
    cl_max : float
        ``CL1max`` [-]. OSU run 57: 1.354.
    cd_min : float
        Minimum of the drag bucket [-]. Calibrated on Table 1 (issue 4): 0.0250
        (fit 0.024994, rounded): an effective value that also carries whatever
        drag-like tension the paper's model has beyond ours. XFOIL fit (Re 1e6,
        2-D): 0.007158.
    cd_min_angle_deg : float
        Angle of the drag minimum [deg]. XFOIL fit: 1.968.
    cd_curvature_per_deg2 : float
        ``k`` of the bucket ``cd_min + k·(α − α_dmin)²`` [1/deg²]. XFOIL fit:
        1.0422e-4.
    stall_drag_angle_deg : float
        ``ACD1``, where the post-stall drag law starts [deg] (Spera: the
        stall angle).
    cd_stall : float
        ``CD1max``, drag at ``ACD1`` [-]. OSU run 57 pressure drag 0.08867
        (skin friction, of order 0.01, not added: the tunnel gave none).
    thickness_ratio : float
        ``t/c`` [-]: 0.15 for NACA 4415 (sets CL2max, CD2max).
    aspect_ratio : float
        ``AR`` [-] of Spera's corrections; ``inf`` as in the paper. A finite
        value corrects the AERODAS terms only; the drag bucket gets no
        induced drag.
    cl_join_width : float
        ``w`` of the smooth maximum joining attached and post-stall lift [-].
        0.6 (was 0.3): with the calibrated lift slope the AERODAS pre-stall law
        falls steeply after its peak (N1 ≈ 9.6) and crosses the post-stall law
        near 19°; a 0.6 join and the 0.25° grid keep the table within 7e-4 of
        the model. Attached flow (the passive phase) is unaffected.
    cd_join_width : float
        ``w`` of the smooth maximum joining the drag bucket and post-stall
        drag [-].
    alpha_min_deg, alpha_max_deg, alpha_step_deg : float
        Table grid [deg]: uniform, both ends included. AERODAS is meant for
        angles up to 90 deg and their reflection, hence ±90 deg.
    """

    zero_lift_angle_deg: float = -3.03
    lift_slope_per_deg: float = 0.0872
    stall_angle_deg: float = 14.3
    cl_max: float = 1.354
    cd_min: float = 0.0250
    cd_min_angle_deg: float = 1.97
    cd_curvature_per_deg2: float = 1.042e-4
    stall_drag_angle_deg: float = 14.3
    cd_stall: float = 0.0887
    thickness_ratio: float = 0.15
    aspect_ratio: float = math.inf
    cl_join_width: float = 0.6
    cd_join_width: float = 0.04
    alpha_min_deg: float = -90.0
    alpha_max_deg: float = 90.0
    alpha_step_deg: float = 0.25

    def validate(self) -> None:
        """Check each parameter's own range.

        Raises
        ------
        PolarParameterError
            Naming the first offending parameter and its value.
        """
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "aspect_ratio":
                if not v > 0.0:
                    raise PolarParameterError(f.name, v, "must be > 0 (inf for 2-D)")
            elif not math.isfinite(v):
                raise PolarParameterError(f.name, v, "must be finite")
        for name in (
            "lift_slope_per_deg",
            "cl_max",
            "cd_min",
            "cd_curvature_per_deg2",
            "cd_stall",
            "cl_join_width",
            "cd_join_width",
            "alpha_step_deg",
        ):
            if not getattr(self, name) > 0.0:
                raise PolarParameterError(name, getattr(self, name), "must be > 0")
        if not self.alpha_min_deg < self.zero_lift_angle_deg < self.alpha_max_deg:
            raise PolarParameterError(
                "zero_lift_angle_deg", self.zero_lift_angle_deg, "must lie inside the grid"
            )
        if not -90.0 <= self.alpha_min_deg < self.alpha_max_deg <= 90.0:
            raise PolarParameterError(
                "alpha_max_deg",
                self.alpha_max_deg,
                "grid must satisfy -90 <= alpha_min_deg < alpha_max_deg <= 90 (AERODAS range)",
            )
        span = (self.alpha_max_deg - self.alpha_min_deg) / self.alpha_step_deg
        if abs(span - round(span)) > 1e-9 or round(span) < 3:
            raise PolarParameterError(
                "alpha_step_deg",
                self.alpha_step_deg,
                "must divide alpha_max_deg - alpha_min_deg into at least 3 steps",
            )
        if not 2.0 * self.zero_lift_angle_deg - self.alpha_min_deg <= 90.0:
            raise PolarParameterError(
                "alpha_min_deg", self.alpha_min_deg, "its reflection about A0 exceeds 90 deg"
            )

    def grid_deg(self) -> FloatArray:
        """The table's angles of attack [deg] (integer multiples of the step).

        Returns
        -------
        ndarray
            ``alpha_min_deg + k·alpha_step_deg``, k = 0...N.
        """
        n = round((self.alpha_max_deg - self.alpha_min_deg) / self.alpha_step_deg)
        return self.alpha_min_deg + self.alpha_step_deg * np.arange(n + 1, dtype=np.float64)

    def aerodas(self) -> AerodasCoefficients:
        """AERODAS constants for these parameters.

        Returns
        -------
        AerodasCoefficients
            From the stall point, the lift line, the stall drag and ``t/c``,
            corrected to ``aspect_ratio``; ``cd0`` is the bucket's value at
            ``A0``.

        Raises
        ------
        orchestrator.kite.aero.aerodas.AerodasError
            If the combination is outside AERODAS' domain (e.g. the stall point
            is above the lift line).
        """
        a0 = math.radians(self.zero_lift_angle_deg)
        section = AerodasSection(
            zero_lift_angle=a0,
            lift_slope=self.lift_slope_per_deg * 180.0 / math.pi,
            stall_angle=math.radians(self.stall_angle_deg),
            cl_max=self.cl_max,
            stall_drag_angle=math.radians(self.stall_drag_angle_deg),
            cd_min=float(_drag_bucket(np.asarray(a0), self)),
            cd_stall=self.cd_stall,
            thickness_ratio=self.thickness_ratio,
        )
        return aspect_ratio_correction(section, self.aspect_ratio)


def _drag_bucket(alpha: FloatArray, p: PolarParameters) -> FloatArray:
    k = p.cd_curvature_per_deg2 * (180.0 / math.pi) ** 2  # 1/rad²
    return p.cd_min + k * (alpha - math.radians(p.cd_min_angle_deg)) ** 2


def _smooth_max(a: FloatArray, b: FloatArray, w: float) -> FloatArray:
    """C¹ maximum: ``max(a, b) + (w − |a − b|)²/(4w)`` where ``|a − b| < w``.

    At ``|a − b| = w`` value and both partial slopes match the plain maximum;
    at ``a = b`` each partial slope is 1/2. The excess is at most ``w/4``.
    """
    gap = np.abs(a - b)
    return np.maximum(a, b) + np.where(gap < w, (w - gap) ** 2 / (4.0 * w), 0.0)


def _lift_upper(alpha: FloatArray, c: AerodasCoefficients, w: float) -> FloatArray:
    """Lift for ``alpha >= A0``: attached law joined to the post-stall law."""
    return _smooth_max(pre_stall_cl(alpha, c), post_stall_cl(alpha, c), w)


def build_polar(params: PolarParameters | None = None) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Tabulate the default polar model.

    Parameters
    ----------
    params : PolarParameters, optional
        Model parameters; the defaults when omitted.

    Returns
    -------
    alpha_deg : ndarray
        Grid [deg].
    cl : ndarray
        Lift coefficient [-]: odd about ``A0``, zero there.
    cd : ndarray
        Drag coefficient [-], > 0.

    Raises
    ------
    PolarParameterError
        If a parameter is out of range, or the smooth joins would reach the
        zero-lift angle (where the reflection happens; widths too large).
    orchestrator.kite.aero.aerodas.AerodasError
        If the parameters are outside AERODAS' domain.
    """
    p = PolarParameters() if params is None else params
    p.validate()
    c = p.aerodas()
    a0 = c.a0
    # The reflection about A0 is only smooth if the joins are inactive there.
    a0_arr = np.asarray(a0)
    if abs(float(pre_stall_cl(a0_arr, c) - post_stall_cl(a0_arr, c))) <= p.cl_join_width:
        raise PolarParameterError("cl_join_width", p.cl_join_width, "lift join reaches A0")
    if abs(float(_drag_bucket(a0_arr, p) - post_stall_cd(a0_arr, c))) <= p.cd_join_width:
        raise PolarParameterError("cd_join_width", p.cd_join_width, "drag join reaches A0")

    alpha_deg = p.grid_deg()
    alpha = np.radians(alpha_deg)
    upper = alpha >= a0
    mirrored = np.where(upper, alpha, 2.0 * a0 - alpha)
    cl = _lift_upper(mirrored, c, p.cl_join_width)
    cl = np.where(upper, cl, -cl)
    cd = _smooth_max(_drag_bucket(alpha, p), post_stall_cd(alpha, c), p.cd_join_width)
    return alpha_deg, cl, cd


def _fmt(v: float) -> str:
    return "inf" if math.isinf(v) else repr(v)


def header_lines(params: PolarParameters | None = None) -> list[str]:
    """Provenance header of the polar file.

    Parameters
    ----------
    params : PolarParameters, optional
        The parameters the table was built with (defaults when omitted).

    Returns
    -------
    list of str
        Lines without the leading ``#``; no dates or paths of this machine, so
        the file is reproducible.
    """
    p = PolarParameters() if params is None else params
    c = p.aerodas()
    lines = [
        "NACA 4415 section polar for kitecosim's KitePlant FMU",
        "  (alpha in deg; cl, cd dimensionless; infinite aspect ratio unless stated below)",
        f"generator: {GENERATOR_COMMAND}",
        "  (orchestrator/kite/aero/build_default_polar.py; rerun gives identical bytes)",
        "model:",
        "  attached lift = AERODAS pre-stall law (Spera 2008, eq. 6) through the stall point",
        "  attached drag = quadratic bucket cd_min + k*(alpha - alpha_dmin)^2",
        "  post-stall lift and drag = AERODAS (Spera 2008, eq. 8-12)",
        "  joins: C1 smooth maximum max(a,b) + (w-|a-b|)^2/(4w) where |a-b| < w",
        "  negative side: lift odd, post-stall drag even about the zero-lift angle A0",
        "  (AERODAS reflection)",
        "  interpolate with the C1 Bessel-Hermite rule of orchestrator/kite/aero/polar.py",
        "  (the same rule as the KitePlant C code)",
        "sources:",
        "  XFOIL 6.99 polar, NACA 4415, Re 1e6, M 0, Ncrit 9 (computed, 2-D), file",
        "    shared/data/naca4415_xfoil_Re1e6_prioli04_AA209_VLM.csv:",
        "    zero-lift angle and lift slope = least-squares line on 0..8 deg",
        "      (A0 -4.467 deg, S1 0.10686/deg);",
        "    drag bucket = least-squares quadratic on 0..10 deg",
        "      (cd_min 0.007158 at 1.968 deg, k 1.0422e-4/deg^2)",
        "  Ohio State University 3x5 ft tunnel, NACA 4415 run 57, Re 1.01e6",
        "    (Hoffmann, Reuss Ramsay, Gregorek, NREL/TP-442-7815), file",
        "    shared/data/naca4415_osu_run57_Re1e6_point.csv:",
        "    stall point cl_max 1.354 at 14.3 deg; pressure drag 0.08867 there (cd_stall)",
        "  D. A. Spera, Models of Lift and Drag Coefficients of Stalled and Unstalled",
        "    Airfoils in Wind Turbines and Wind Tunnels, NASA/CR-2008-215434 (2008):",
        "    AERODAS; its post-stall terms were fitted by Spera to Ostowari & Naik's",
        "    NACA 44XX data (the data of the paper's Fig. 2)",
        "parameters (orchestrator.kite.aero.build_default_polar.PolarParameters):",
    ]
    lines += [f"  {k} = {_fmt(v)}" for k, v in asdict(p).items()]
    lines += [
        "derived AERODAS constants:",
        f"  RCL1 = {c.rcl1:.6f}, N1 = {c.n1:.6f}, CL2max = {c.cl2max:.6f}",
        f"  CD2max = {c.cd2max:.6f}, RCL2 = {c.rcl2:.6f}, N2 = {c.n2:.6f}",
        "calibration (issue 4): the defaults zero_lift_angle_deg = -3.03,",
        "  lift_slope_per_deg = 0.0872 and cd_min = 0.0250 are identified on the",
        "  paper's Table 1, not taken from the public data above (XFOIL: -4.467 deg,",
        "  0.10686/deg, 0.007158): least squares on the relative P_cyc error of the",
        "  rows (alpha_crit, sigma_ref) = (-3, 3), (-3, 8), (-2, 4) deg, P_cyc only,",
        "  by python -m orchestrator.dive.polar_calibration (fit -3.0321 deg, 0.087159/deg,",
        "  0.024994; residuals < 1e-6); every other row and column of Table 1 is",
        "  validation (docs/polar-sensitivity.md). cd_min_angle_deg,",
        "  cd_curvature_per_deg2 and the stall point keep their public-data values;",
        "  cl_join_width 0.6 and the 0.25 deg grid resolve the sharper stall drop.",
        "  The parameters actually used for this table are listed above.",
    ]
    return lines


def write_default_polar(out: Path, params: PolarParameters | None = None) -> None:
    """Build the polar and write it with its provenance header.

    Parameters
    ----------
    out : pathlib.Path
        Output CSV path.
    params : PolarParameters, optional
        Model parameters; defaults when omitted.

    Raises
    ------
    PolarParameterError, orchestrator.kite.aero.aerodas.AerodasError
        On invalid parameters.
    orchestrator.kite.aero.polar.PolarError
        If the table would not be a valid polar file.
    """
    alpha_deg, cl, cd = build_polar(params)
    write_polar(out, alpha_deg, cl, cd, header_lines(params))


def fit_attached_parameters(xfoil_csv: Path = XFOIL_FILE) -> dict[str, float]:
    """Redo the attached-flow fits to the XFOIL polar.

    Parameters
    ----------
    xfoil_csv : pathlib.Path, optional
        XFOIL polar in the polar file format (default: the shared data file).

    Returns
    -------
    dict of str to float
        ``zero_lift_angle_deg`` and ``lift_slope_per_deg`` (least-squares line
        on :data:`LIFT_FIT_RANGE_DEG`), ``cd_min``, ``cd_min_angle_deg`` and
        ``cd_curvature_per_deg2`` (least-squares quadratic on
        :data:`DRAG_FIT_RANGE_DEG`), unrounded.

    Raises
    ------
    orchestrator.kite.aero.polar.PolarError
        If the file is missing or malformed.
    PolarParameterError
        If the fitted bucket opens downwards.
    """
    xf: Polar = read_polar(xfoil_csv)
    a_deg = np.degrees(xf.alpha)
    lo, hi = LIFT_FIT_RANGE_DEG
    m = (a_deg >= lo) & (a_deg <= hi)
    slope, cl0 = np.polyfit(a_deg[m], xf.cl_knots[m], 1)
    lo, hi = DRAG_FIT_RANGE_DEG
    m = (a_deg >= lo) & (a_deg <= hi)
    k2, k1, k0 = np.polyfit(a_deg[m], xf.cd_knots[m], 2)
    if not k2 > 0.0:
        raise PolarParameterError("cd_curvature_per_deg2", float(k2), "XFOIL fit is not convex")
    a_min = -k1 / (2.0 * k2)
    return {
        "zero_lift_angle_deg": float(-cl0 / slope),
        "lift_slope_per_deg": float(slope),
        "cd_min": float(k0 - k1 * k1 / (4.0 * k2)),
        "cd_min_angle_deg": float(a_min),
        "cd_curvature_per_deg2": float(k2),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry point.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``): ``--out PATH`` (default
        :data:`DEFAULT_OUT`), ``--check`` (do not write; exit 1 if the file
        differs from a fresh build).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(
        prog=GENERATOR_COMMAND, description="Build the default NACA 4415 polar file."
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output CSV path")
    parser.add_argument(
        "--check", action="store_true", help="compare with a fresh build instead of writing"
    )
    args = parser.parse_args(argv)
    if args.check:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            fresh = Path(tmp) / "fresh.csv"
            write_default_polar(fresh)
            same = args.out.is_file() and args.out.read_bytes() == fresh.read_bytes()
        print(f"{args.out}: {'up to date' if same else 'DIFFERS from a fresh build'}")
        return 0 if same else 1
    write_default_polar(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Identify the polar's attached-flow parameters on declared Table 1 rows (P_cyc only).

Run ``python -m orchestrator.dive.polar_calibration [--sensitivity] [--out DIR]``.

The paper's Fig. 2 polar is not available as numbers, so the attached-flow
parameters of :class:`~orchestrator.kite.aero.build_default_polar.PolarParameters`
that Table 1 depends on are identified from the table itself: the optimiser
(:mod:`orchestrator.dive.optimizer`) is run on the rows of
:data:`orchestrator.dive.table1.CALIBRATION_ROWS` and the parameters of
:data:`CALIBRATED_PARAMETERS` are adjusted until its P_cyc matches the printed
P_cyc of those rows (least squares on the relative error, three equations, three
unknowns). No other column and no other row is used: the remaining twelve rows
and every other column are validation.

``--sensitivity`` prints (and writes) the finite-difference sensitivity of
every Table 1 optimiser column of every row to each attached-flow parameter
(the numbers behind ``docs/polar-sensitivity.md``).

The result is written into the defaults of ``PolarParameters`` by hand (with
this module named in the file header), then the default polar file is rebuilt
with ``python -m orchestrator.kite.aero.build_default_polar``: the generator stays
the only way the CSV is made, and it reads no calibration output.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from orchestrator.constants import DEG
from orchestrator.dive.table1 import PAPER_COLUMN
from orchestrator.errors import CalibrationError
from orchestrator.kite.aero.build_default_polar import PolarParameters, build_polar
from orchestrator.kite.aero.polar import Polar

__all__ = [
    "CALIBRATABLE_BOUNDS",
    "CALIBRATED_PARAMETERS",
    "CalibrationError",
    "INITIAL_PARAMETERS",
    "SENSITIVITY_STEPS",
    "calibrate",
    "main",
    "polar_from_parameters",
    "sensitivity",
    "table_columns",
]

FloatArray = NDArray[np.float64]

#: Search boxes of the parameters that may be calibrated (paper-edge units).
CALIBRATABLE_BOUNDS: dict[str, tuple[float, float]] = {
    "zero_lift_angle_deg": (-5.0, -1.0),
    "lift_slope_per_deg": (0.06, 0.12),
    "cd_min": (0.004, 0.06),
}

#: The parameters identified by default: the three attached-flow parameters
#: Table 1 depends on (docs/polar-sensitivity.md), fitted exactly to the three
#: declared rows. Two-parameter variants (zero-lift angle with minimum drag, or
#: with lift slope) were run on the same rows too; their validation is reported
#: beside this one in docs/polar-sensitivity.md.
CALIBRATED_PARAMETERS: tuple[str, ...] = ("zero_lift_angle_deg", "lift_slope_per_deg", "cd_min")

#: Public-data values the calibration starts from (XFOIL/OSU, see
#: build_default_polar's provenance): the pre-calibration defaults.
INITIAL_PARAMETERS = PolarParameters(
    zero_lift_angle_deg=-4.47,
    lift_slope_per_deg=0.1069,
    cd_min=0.00716,
    cd_min_angle_deg=1.97,
    cd_curvature_per_deg2=1.042e-4,
    stall_angle_deg=14.3,
    cl_max=1.354,
)

#: Central-difference steps of :func:`sensitivity` (parameter units).
SENSITIVITY_STEPS: dict[str, float] = {
    "zero_lift_angle_deg": 0.1,
    "lift_slope_per_deg": 0.005,
    "cd_min": 0.002,
    "cd_min_angle_deg": 1.0,
    "cd_curvature_per_deg2": 2e-5,
}

#: Optimiser columns compared with the paper (JSON keys), in Table 1's order.
_COLUMNS = tuple(PAPER_COLUMN)


def polar_from_parameters(params: PolarParameters) -> Polar:
    """The polar the generator would write for ``params`` (without the file).

    Parameters
    ----------
    params : PolarParameters

    Returns
    -------
    Polar
        Knots rounded as the file rounds them (3 decimals of a degree, 6 of
        the coefficients), so the calibrated polar is the file's polar.
    """
    a_deg, cl, cd = build_polar(params)
    return Polar.from_arrays(
        np.radians(np.round(a_deg, 3)), np.round(cl, 6) + 0.0, np.round(cd, 6) + 0.0
    )


def table_columns(params: PolarParameters, rows: Sequence[tuple[float, float]]) -> FloatArray:
    """Optimiser columns of the given Table 1 rows for a polar parameter set.

    Parameters
    ----------
    params : PolarParameters
        Polar parameters.
    rows : sequence of (α∘ [deg], σ_ref [deg])
        Rows to solve.

    Returns
    -------
    ndarray (len(rows), 7)
        The columns of ``_COLUMNS`` (paper units); NaN for an infeasible row.
    """
    from orchestrator.dive.optimizer import InfeasibleError, SlotOptimizer

    opt = SlotOptimizer(polar_from_parameters(params))
    out = np.full((len(rows), len(_COLUMNS)), np.nan)
    for k, (a, s) in enumerate(rows):
        try:
            j = opt.optimize(a * DEG, s * DEG).to_json_dict()
        except InfeasibleError:
            continue
        out[k] = [j[c] for c in _COLUMNS]
    return out


def calibrate(
    rows: Sequence[tuple[float, float]] | None = None,
    start: PolarParameters = INITIAL_PARAMETERS,
    names: Sequence[str] = CALIBRATED_PARAMETERS,
    *,
    verbose: bool = False,
) -> tuple[PolarParameters, dict[str, object]]:
    """Fit ``names`` so the optimiser's P_cyc matches the paper on ``rows``.

    Parameters
    ----------
    rows : sequence of (α∘ [deg], σ_ref [deg]), optional
        Calibration rows (default :data:`orchestrator.dive.table1.CALIBRATION_ROWS`).
    start : PolarParameters, optional
        Start values (default :data:`INITIAL_PARAMETERS`).
    names : sequence of str, optional
        Parameters to fit (default :data:`CALIBRATED_PARAMETERS`; any of
        :data:`CALIBRATABLE_BOUNDS`).
    verbose : bool, optional
        Print every evaluation.

    Returns
    -------
    params : PolarParameters
        Fitted parameters (the others as in ``start``).
    report : dict
        ``rows``, ``p_cyc_paper_kW``, ``p_cyc_fit_kW``, ``relative_error``,
        ``values``, ``evaluations``, ``seconds``, ``status``.

    Raises
    ------
    CalibrationError
        If a name is not calibratable.
    """
    from orchestrator.dive.table1 import CALIBRATION_ROWS, paper_row

    rows = tuple(CALIBRATION_ROWS if rows is None else rows)
    for n in names:
        if n not in CALIBRATABLE_BOUNDS:
            raise CalibrationError(f"parameter {n!r} is not calibratable")
    target = np.array([paper_row(a, s).p_cyc_kw for a, s in rows])
    lo = np.array([CALIBRATABLE_BOUNDS[n][0] for n in names])
    hi = np.array([CALIBRATABLE_BOUNDS[n][1] for n in names])
    scale = hi - lo
    x0 = (np.array([getattr(start, n) for n in names]) - lo) / scale
    count = [0]

    def params_of(x: FloatArray) -> PolarParameters:
        values = lo + scale * np.asarray(x)
        return dataclasses.replace(
            start, **{n: float(v) for n, v in zip(names, values, strict=True)}
        )

    def residual(x: FloatArray) -> FloatArray:
        count[0] += 1
        p = params_of(x)
        cols = table_columns(p, rows)
        got = cols[:, 0]
        # an infeasible row counts as a large miss (keeps the solver away)
        res = np.where(np.isfinite(got), got / target - 1.0, 1.0)
        if verbose:
            vals = ", ".join(f"{n}={getattr(p, n):.6g}" for n in names)
            print(f"[{count[0]:3d}] {vals}: P_cyc {np.round(got, 3)} -> {np.round(res, 4)}")
        return res

    t0 = time.perf_counter()
    fit = least_squares(residual, x0, bounds=(0.0, 1.0), diff_step=2e-3, xtol=1e-6, ftol=1e-8)
    best = params_of(fit.x)
    cols = table_columns(best, rows)
    report: dict[str, object] = {
        "rows": [list(r) for r in rows],
        "p_cyc_paper_kW": target.tolist(),
        "p_cyc_fit_kW": cols[:, 0].tolist(),
        "relative_error": (cols[:, 0] / target - 1.0).tolist(),
        "values": {n: float(getattr(best, n)) for n in names},
        "evaluations": count[0],
        "seconds": time.perf_counter() - t0,
        "status": str(fit.message),
    }
    return best, report


def sensitivity(
    params: PolarParameters,
    names: Sequence[str] = tuple(SENSITIVITY_STEPS),
    rows: Sequence[tuple[float, float]] | None = None,
) -> dict[str, object]:
    """Central-difference sensitivity of every optimiser column to each parameter.

    Parameters
    ----------
    params : PolarParameters
        Point of the derivative.
    names : sequence of str, optional
        Parameters (default all of :data:`SENSITIVITY_STEPS`).
    rows : sequence of (α∘, σ_ref) [deg], optional
        Default all 15 Table 1 rows.

    Returns
    -------
    dict
        ``rows``, ``columns``, ``base`` (rows × columns) and per parameter
        ``{"step": h, "derivative": rows × columns}`` (column units per
        parameter unit; NaN where a row is infeasible on either side).
    """
    from orchestrator.dive.table1 import PAPER_TABLE1

    rows = tuple(r.key for r in PAPER_TABLE1) if rows is None else tuple(rows)
    base = table_columns(params, rows)
    out: dict[str, object] = {
        "rows": [list(r) for r in rows],
        "columns": list(_COLUMNS),
        "base": base.tolist(),
    }
    for n in names:
        h = SENSITIVITY_STEPS[n]
        plus = table_columns(dataclasses.replace(params, **{n: getattr(params, n) + h}), rows)
        minus = table_columns(dataclasses.replace(params, **{n: getattr(params, n) - h}), rows)
        out[n] = {"step": h, "derivative": ((plus - minus) / (2.0 * h)).tolist()}
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: calibrate (default) or print the sensitivity table.

    Parameters
    ----------
    argv : sequence of str, optional
        ``--sensitivity`` (at the current defaults), ``--out DIR`` (write
        ``calibration.json`` / ``sensitivity.json`` there), ``--quiet``.

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(
        prog="python -m orchestrator.dive.polar_calibration",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument(
        "--sensitivity",
        action="store_true",
        help="finite-difference sensitivity at the current defaults",
    )
    parser.add_argument("--out", type=Path, default=None, help="folder for the JSON output")
    parser.add_argument("--quiet", action="store_true", help="no per-evaluation lines")
    args = parser.parse_args(argv)
    if args.sensitivity:
        result = sensitivity(PolarParameters())
        name = "sensitivity.json"
        for n in SENSITIVITY_STEPS:
            d = np.asarray(result[n]["derivative"])  # type: ignore[index]
            print(f"{n} (step {SENSITIVITY_STEPS[n]:g}):")
            for r, row in zip(result["rows"], d, strict=True):  # type: ignore[arg-type]
                print(f"  {r}: " + " ".join(f"{v:9.3g}" for v in row))
    else:
        best, result = calibrate(verbose=not args.quiet)
        name = "calibration.json"
        print(json.dumps(result, indent=2))
        print("PolarParameters defaults to write into build_default_polar.py:")
        for n in CALIBRATED_PARAMETERS:
            print(f"  {n}: float = {getattr(best, n):.6g}")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / name).write_text(json.dumps(result, indent=2), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

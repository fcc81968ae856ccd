"""Run results: a DataFrame of recorded signals plus the run's metadata, writers and a reader.

Tables are written at full precision: every float as the shortest text that reads back
to the same double (Python's ``repr``), so ``read_results`` of a run folder gives the
same numbers as the run. The SI unit of each column is kept in ``summary.json``
(``units``) and, for Parquet, in the file's own metadata; :func:`read_results` puts
it in ``frame.attrs["units"]``.

Columns have the dtype of their variable's kind: float64 for Real/Float, int64 for
Integer, Enumeration and FMI 3's Int/UInt types, bool for Boolean, str for String (and
FMI 3 Binary, as hexadecimal text). The FMI type of each column is kept beside its unit
(``types``), and :func:`read_results` gives every column its dtype back.
"""

from __future__ import annotations

import json
import math
import platform
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.cosim.units import kind_of
from orchestrator.errors import ResultWriteError

SUMMARY_FILE = "summary.json"
CSV_FILE = "results.csv"
PARQUET_FILE = "results.parquet"


def parquet_engine_problem() -> str | None:
    """Why ``--parquet`` cannot work here (no engine installed), or None when it can."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return (
            "writing Parquet needs pyarrow, which is not installed: "
            "pip install pyarrow (make setup installs it)"
        )
    return None


def write_table(frame: pd.DataFrame, path: Path) -> Path:
    """Write ``frame`` as CSV at full precision, atomically (temporary name, then rename).

    Floats are written as the shortest text that reads back to the same double, so
    ``pandas.read_csv`` returns the values bit for bit.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    frame.to_csv(tmp, index=False)  # no float_format: pandas writes repr(), which round-trips
    tmp.replace(path)
    return path


def versions() -> dict[str, str]:
    """Versions of kitecosim and the libraries that shape a result."""
    import fmpy
    import scipy

    from orchestrator import __version__

    return {
        "kitecosim": __version__,
        "fmpy": fmpy.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "pandas": pd.__version__,
        "python": platform.python_version(),
    }


class ColumnTexts(dict):
    """A column -> text table kept in a frame's ``attrs`` (units, FMI types): a dict whose
    deep copy is a flat one (its values are strings). pandas deep-copies a frame's attrs
    into every column and frame taken from it; a metrics function reading a dozen columns
    would otherwise copy these tables key by key a dozen times."""

    def __deepcopy__(self, memo: dict) -> ColumnTexts:
        return ColumnTexts(self)


@dataclass
class RunResult:
    """What one run produced.

    Attributes
    ----------
    data : pandas.DataFrame
        Column ``time`` [s] and one column per recorded signal ``unit.variable``;
        ``data.attrs["units"]`` maps each column to its SI unit.
    status : str
        ``completed`` (the stop time reached), ``error`` (a unit failed) or the status label
        of the stop condition that ended the run (see :mod:`orchestrator.cosim.scenario`).
    reason : str
        The stop condition (or error) that ended the run.
    end_time : float
        Time of the last consistent communication point [s].
    end_values : dict
        Every Real output at ``end_time``.
    error : str or None
        The error message for status ``error``.
    metadata : dict
        Scenario, seeds, algorithm, step, loop statistics, versions, wall time.
    """

    data: pd.DataFrame
    status: str
    reason: str
    end_time: float
    end_values: dict[str, float]
    error: str | None = None
    metadata: dict = field(default_factory=dict)

    @classmethod
    def build(
        cls,
        times: np.ndarray,
        values: np.ndarray,
        names: list[str],
        other: list[list[object]],
        other_names: list[str],
        units: dict[str, str],
        types: dict[str, str] | None = None,
        **kwargs: object,
    ) -> RunResult:
        """Assemble a result from the master's record arrays; ``types`` gives the FMI type
        of the recorded columns (default Real), which sets each column's dtype."""
        types = types or {}
        columns: dict[str, object] = {"time": times}
        for j, name in enumerate(names):
            columns[name] = values[:, j]
        for j, name in enumerate(other_names):
            columns[name] = [row[j] for row in other]
        frame = typed_frame(pd.DataFrame(columns), types)
        frame.attrs["units"] = ColumnTexts(
            {"time": "s", **{n: units_of(n, units) for n in names + other_names}}
        )
        frame.attrs["types"] = ColumnTexts({n: types.get(n, "Real") for n in names + other_names})
        metadata = dict(kwargs.pop("metadata", {}))  # type: ignore[arg-type]
        metadata["versions"] = versions()
        return cls(data=frame, metadata=metadata, **kwargs)  # type: ignore[arg-type]

    def summary(self) -> dict:
        """A JSON-ready summary (no time series)."""
        return {
            "status": self.status,
            "reason": self.reason,
            "error": self.error,
            "end_time_s": self.end_time,
            "end_values": {k: _json_number(v) for k, v in self.end_values.items()},
            "rows": int(len(self.data)),
            "units": self.data.attrs.get("units", {}),
            "types": self.data.attrs.get("types", {}),
            **self.metadata,
        }

    def write(self, out_dir: Path, parquet: bool = False) -> list[Path]:
        """Write ``summary.json`` and ``results.csv`` (or ``results.parquet``).

        Each file is written to a temporary name and renamed, so a reader never sees
        half a file. The summary is written first; if the Parquet writer fails, the
        table is written as CSV instead and :class:`ResultWriteError` is raised after
        both files are in place (a finished run is never lost to a writer).
        """
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        summary = out_dir / SUMMARY_FILE
        tmp = summary.with_name(summary.name + ".tmp")
        tmp.write_text(json.dumps(self.summary(), indent=2, default=str) + "\n")
        tmp.replace(summary)
        failure: str | None = None
        if parquet:
            target = out_dir / PARQUET_FILE
            tmp = target.with_name(target.name + ".tmp")
            try:
                self.data.to_parquet(tmp)  # pandas keeps frame.attrs (the units) in the file
                tmp.replace(target)
                return [target, summary]
            except (ImportError, ValueError, OSError) as exc:
                tmp.unlink(missing_ok=True)
                failure = f"Parquet writer failed ({type(exc).__name__}: {exc})"
        target = write_table(self.data, out_dir / CSV_FILE)
        if failure:
            raise ResultWriteError(out_dir / PARQUET_FILE, f"{failure}; wrote {target} instead")
        return [target, summary]


def read_results(folder: Path) -> pd.DataFrame:
    """The recorded signals of a run folder, as written: every double bit for bit.

    Parameters
    ----------
    folder : Path
        A folder written by :meth:`RunResult.write` (``kitecosim run``/``dive``).

    Returns
    -------
    pandas.DataFrame
        Column ``time`` [s] and one per signal; ``attrs["units"]`` maps each column to
        its SI unit (from ``summary.json``, or the Parquet file's metadata).
    """
    folder = Path(folder)
    parquet, csv = folder / PARQUET_FILE, folder / CSV_FILE
    if parquet.exists():
        frame = pd.read_parquet(parquet)
    elif csv.exists():
        # pandas >= 3 parses floats exactly by default (and deprecates the option)
        exact = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        frame = pd.read_csv(csv, **exact)
    else:
        raise ResultWriteError(csv, f"no {CSV_FILE} or {PARQUET_FILE} in {folder}")
    summary = folder / SUMMARY_FILE
    if summary.exists():
        written = json.loads(summary.read_text())
        units, types = written.get("units"), written.get("types")
        if isinstance(types, dict):
            frame = typed_frame(frame, types)
            frame.attrs["types"] = types
        if isinstance(units, dict):
            frame.attrs["units"] = units
    return frame


#: the dtype of a column of each kind of variable
_KIND_DTYPES = {"integer": "int64", "boolean": "bool", "string": "str", "binary": "str"}


def typed_frame(frame: pd.DataFrame, types: dict[str, str]) -> pd.DataFrame:
    """``frame`` with each column of ``types`` (column -> FMI type) in its kind's dtype
    (float64 columns stay as they are)."""
    casts = {}
    for column, type_name in types.items():
        dtype = _KIND_DTYPES.get(kind_of(type_name))
        if dtype is not None and column in frame.columns:
            casts[column] = dtype
    return frame.astype(casts) if casts else frame


def _json_number(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def units_of(column: str, units: dict[str, str]) -> str:
    """The SI unit of a recorded column, from the master's unit table."""
    return units.get(column, "")

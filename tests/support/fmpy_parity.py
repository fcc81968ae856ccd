"""One FMU run by ``fmpy.simulate_fmu`` and by kitecosim's Master, compared bit for bit.

:func:`fmpy_run` simulates an FMU (FMI 2.0 or 3.0 co-simulation) with fmpy: given start
values, output interval = the communication step, every output recorded.
:func:`kitecosim_run` writes a one-component SSP system (component ``u``) and a scenario
(``[run]`` times, ``[units.u.parameters]``, ``[record] signals = "all"`` unless told
otherwise) and runs it with :class:`~orchestrator.cosim.master.Master`.
:func:`assert_parity` asserts that kitecosim recorded the same columns as fmpy, each
with the type kitecosim gives it, and the same values bit for bit (NaN equal to NaN,
strings by ``==``).

Sampling convention: fmpy's recorder samples every output right after initialisation
and right after each doStep; kitecosim records each communication point after its
point solve (inputs set, outputs read). For outputs without direct feedthrough the two
are the same sample; for feedthrough outputs they are too while the inputs stay
constant (unconnected, set once as start values), as these helpers run an FMU.

Times: fmpy passes ``t_k = t_0 + k * h`` and ``h_k = t_{k+1} - t_k``; kitecosim passes
``t_k = (t0_ns + k * h_ns) / 1e9`` from integer nanoseconds. With a power-of-two step
such as :data:`STEP` (0.125 s) and start time both are exact, so the FMU sees the same
doubles from either master; parity runs use such steps (at 0.1 s they differ in the last
bits: 3 * 0.1 != 0.3).

fmpy records no String variables: :func:`fmpy_run` adds them, read with ``getString``
at the very points fmpy samples the others (fmpy's Recorder, extended for the call).
"""

from __future__ import annotations

from pathlib import Path
from unittest import mock

import fmpy
import fmpy.simulation
import numpy as np
import pandas as pd
from fmpy import read_model_description

from orchestrator.cosim.master import Master
from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import dump_scenario, load_scenario
from orchestrator.cosim.ssp_writer import Component, Connector, SystemSpec, write_system

#: a power-of-two communication step [s]: t_0 + k * h and k * h_ns / 1e9 are the same doubles
STEP = 0.125
#: the instance name of the FMU in the systems written here
UNIT = "u"
#: FMI 2 / FMI 3 variable types -> the SSP connector type (types SSP has no plain
#: connector element for, Enumeration and Binary, get no connector: the reader ignores them)
_SSP_TYPES = {
    "Real": "Real",
    "Float32": "Real",
    "Float64": "Real",
    "Integer": "Integer",
    **{f"{u}Int{n}": "Integer" for u in ("", "U") for n in (8, 16, 32, 64)},
    "Boolean": "Boolean",
    "String": "String",
}


def output_names(fmu: Path) -> list[str]:
    """Every output of ``fmu``, in the order of its model description."""
    return [
        v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "output"
    ]


class _StringRecorder(fmpy.simulation.Recorder):
    """fmpy's Recorder, plus the String variables asked for, sampled with the others."""

    def __init__(self, fmu, modelDescription, variableNames=None, interval=None) -> None:  # noqa: N803 - fmpy's names
        super().__init__(fmu, modelDescription, variableNames, interval)
        names = set(variableNames or ())
        self.strings = [
            (v.name, v.valueReference)
            for v in modelDescription.modelVariables
            if v.type == "String" and v.name in names
        ]
        self.cols += [(name, object) for name, _ in self.strings]

    def sample(self, time, force=False) -> None:
        super().sample(time, force)
        if self.strings:
            values = self.fmu.getString([vr for _, vr in self.strings])
            text = tuple(v.decode() if isinstance(v, bytes) else str(v) for v in values)
            self.rows[-1] = self.rows[-1] + text


def fmpy_run(
    fmu: Path,
    stop_time: float,
    *,
    step: float = STEP,
    start_values: dict[str, object] | None = None,
    start_time: float = 0.0,
    input: np.ndarray | None = None,  # noqa: A002 - fmpy's name
) -> np.ndarray:
    """``fmpy.simulate_fmu`` of ``fmu`` from ``start_time`` to ``stop_time`` [s], output
    interval (= communication step) ``step`` [s], every output recorded (String ones too).

    Returns
    -------
    numpy.ndarray
        fmpy's structured array: ``time`` and one field per output (String fields hold
        Python ``str``).
    """
    with mock.patch.object(fmpy.simulation, "Recorder", _StringRecorder):
        return fmpy.simulate_fmu(
            str(fmu),
            start_time=start_time,
            stop_time=stop_time,
            output_interval=step,
            start_values=dict(start_values or {}),
            input=input,
            output=output_names(fmu),
        )


def write_scenario(
    folder: Path,
    fmus: dict[str, Path],
    stop_time: float,
    *,
    step: float = STEP,
    parameters: dict[str, dict[str, object]] | None = None,
    start_time: float = 0.0,
    retries: int = 0,
    record: str | list[str] = "all",
    connections: list[tuple[str, str]] | None = None,
) -> Path:
    """A system of ``fmus`` (instance name -> FMU) and a scenario running it.

    Parameters
    ----------
    folder : Path
        Where ``system/`` (the ``.ssd`` and copies of the FMUs) and ``scenario.toml`` go.
    stop_time, step, start_time : float
        ``[run]`` times [s].
    parameters : dict, optional
        Instance -> ``[units.<instance>.parameters]``.
    retries : int
        ``run.max_step_retries`` (0 by default: fmpy retries no step either).
    record : str or list of str
        ``record.signals``.
    connections : list of (str, str), optional
        ``[[connections]]`` (``"a.y"``, ``"b.u"``) of the scenario.

    Returns
    -------
    Path
        The scenario file.
    """
    folder = Path(folder)
    components = []
    for name, fmu in fmus.items():
        variables = read_model_description(str(fmu), validate=False).modelVariables
        connectors = [
            Connector(v.name, v.causality, _SSP_TYPES[v.type])
            for v in variables
            if v.causality in ("input", "output") and v.type in _SSP_TYPES
        ]
        components.append(Component(name, Path(fmu), connectors))
    write_system(SystemSpec("parity", components), folder / "system")
    data: dict[str, object] = {
        "name": "parity",
        "system": "system",
        "run": {
            "start_time": float(start_time),
            "stop_time": float(stop_time),
            "step": float(step),
            "max_step_retries": retries,
        },
        "record": {"signals": record},
    }
    if parameters:
        data["units"] = {name: {"parameters": dict(values)} for name, values in parameters.items()}
    if connections:
        data["connections"] = [{"from": a, "to": b} for a, b in connections]
    path = folder / "scenario.toml"
    path.write_text(dump_scenario(data))
    return path


def run_scenario(path: Path, kernel: bool = True) -> RunResult:
    """Run a scenario file with :class:`Master` (``kernel=False``: the Python path)."""
    with Master(load_scenario(path)) as master:
        master.use_gs_kernel = master.use_jacobi_kernel = kernel
        return master.run(progress=False)


def kitecosim_run(
    folder: Path,
    fmu: Path,
    stop_time: float,
    *,
    step: float = STEP,
    parameters: dict[str, object] | None = None,
    start_time: float = 0.0,
    retries: int = 0,
    record: str | list[str] = "all",
) -> RunResult:
    """``fmu`` as the one component ``u`` of a system, run by kitecosim: the counterpart
    of :func:`fmpy_run` (``parameters`` as ``[units.u.parameters]``); its ``data`` is the
    recorded table."""
    path = write_scenario(
        folder,
        {UNIT: fmu},
        stop_time,
        step=step,
        parameters={UNIT: parameters} if parameters else None,
        start_time=start_time,
        retries=retries,
        record=record,
    )
    return run_scenario(path)


def _kind(series: pd.Series) -> str:
    """The kind of a recorded column: ``f``, ``i``, ``b`` or ``str``."""
    if pd.api.types.is_bool_dtype(series):
        return "b"
    if pd.api.types.is_integer_dtype(series):
        return "i"
    if pd.api.types.is_float_dtype(series):
        return "f"
    if pd.api.types.is_string_dtype(series) and all(isinstance(v, str) for v in series):
        return "str"
    return str(series.dtype)


#: fmpy's field kind -> the column kind kitecosim gives it (float64, int64, bool, str;
#: unsigned integers too go to int64)
_KITECOSIM_KIND = {"f": "f", "i": "i", "u": "i", "b": "b", "O": "str"}


def column_kinds(data: pd.DataFrame) -> dict[str, str]:
    """Column -> kind (``f`` float, ``i`` integer, ``b`` bool, ``str`` Python strings)."""
    return {name: _kind(data[name]) for name in data.columns}


def assert_parity(
    data: pd.DataFrame,
    reference: np.ndarray,
    unit: str = UNIT,
    columns: list[str] | None = None,
    rows: int | None = None,
) -> None:
    """Assert that kitecosim's ``data`` equals fmpy's ``reference`` bit for bit.

    Parameters
    ----------
    data : pandas.DataFrame
        ``RunResult.data``: ``time`` and ``<unit>.<variable>`` columns.
    reference : numpy.ndarray
        :func:`fmpy_run`'s result.
    columns : list of str, optional
        The variables compared; by default every field of ``reference``, and ``data``
        must then hold exactly those of ``unit`` (``record = "all"`` keeps every output).
    rows : int, optional
        Compare the first ``rows`` rows of ``reference`` (``data`` must have that many);
        by default all of them.

    Every column has the kind kitecosim gives its type (float64 for reals, int64 for every
    integer and enumeration, bool, Python ``str``) and fmpy's values: floats and integers
    by ``np.array_equal`` (NaN equal to NaN), strings by ``==``.
    """
    names = [n for n in reference.dtype.names if n != "time"]
    if columns is None:
        recorded = sorted(c.partition(".")[2] for c in data.columns if c.startswith(f"{unit}."))
        assert recorded == sorted(names), f"kitecosim recorded {recorded}, fmpy {sorted(names)}"
        columns = names
    n = len(reference) if rows is None else rows
    assert len(data) == n, f"kitecosim has {len(data)} rows, fmpy {n}"
    np.testing.assert_array_equal(data["time"].to_numpy(), reference["time"][:n])
    for name in columns:
        column, want = data[f"{unit}.{name}"], reference[name][:n]
        kind = _KITECOSIM_KIND[want.dtype.kind]
        assert _kind(column) == kind, f"{unit}.{name} is {column.dtype}, expected kind {kind}"
        if kind == "str":
            assert list(column) == list(want), f"{unit}.{name}: {list(column)} != {list(want)}"
        else:
            got = column.to_numpy()
            same = np.array_equal(got, want, equal_nan=kind == "f")
            assert same, f"{unit}.{name}: kitecosim {got.tolist()} != fmpy {want.tolist()}"

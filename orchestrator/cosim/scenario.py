"""Scenario files (TOML): which system, what to override, how to run, when to stop.

Example (``scenarios/open_loop_reel_in.toml``)::

    name = "open_loop_reel_in"
    system = "../systems/kite_plant"        # an SSP .ssd (file or folder)

    [run]
    stop_time = 20.0                       # [s]
    step = 0.01                            # communication step [s]
    algorithm = "gauss-seidel"             # or "jacobi"
    solve_loops = true
    input_extrapolation = true             # inputs ramp over a step from the last two points
    seed = 1                               # master seed of every unit's `seed`

    [units.kite.parameters]                # parameters and start values;
    theta_start_deg = 70.0                 # `<name>_deg` converts degrees to rad

    [units.winch]
    fmu = "other/WinchMotor.fmu"           # swap a unit: one line

    [python_units.inputs]
    class = "constant"                     # builtin or "module:Class"
    options = { values = { u_alpha = 0.0, u_e = 150.0 } }

    [[connections]]
    from = "inputs.u_e"
    to = "winch.u_e"

    [[stop]]                               # eq. (13) and the end of the maneuver
    signal = "kite.alpha"
    below_deg = -2.0
    status = "collapsed"                   # a label the scenario chooses

    [record]
    signals = "all"                        # or a list of "unit.variable"
    every = 1                              # record every n-th communication point

Values the system itself binds (its ``.ssd``'s ParameterBindings) and its
DefaultExperiment's start and stop time apply first; the scenario's ``[units]``
parameters and ``[run]`` times override them. A start time, stop time or step that
neither gives is taken from the FMUs' own DefaultExperiments when those that declare one
agree (when they differ, the scenario must set it). Times are whole nanoseconds (the
master's clock, :meth:`RunSettings.point_time`). ``[run] strict = true`` refuses an FMU
whose modelDescription fails fmpy's validation (by default: one warning, and it runs).

A stop condition's ``status`` is a label of the scenario's own, a short word of letters,
digits and ``_``; the core has three of its own: ``completed``, a run that reached its stop
time (a stop condition may give it too), ``terminated``, a run a unit asked to end (FMI 2
``fmi2Terminated``), and ``error``, a failed run (no stop condition gives it).

Every path is relative to the scenario file: ``system``, ``units.<u>.fmu``, Python
unit options whose name ends in ``_file``, and String parameters written as
``"./name"`` or ``"../name"`` (a file beside the scenario; other strings go to the
FMU as they are). A scenario beside a ``SHA256SUMS`` (a run folder, see
:mod:`orchestrator.cosim.bundle`) is checked against it when loaded. Unknown keys, wrong types and
impossible values raise :class:`~orchestrator.errors.ScenarioError` naming the
file and the key.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.cosim.bundle import FILE_OPTION_SUFFIX, is_file_parameter, verify_bundle
from orchestrator.cosim.scenario_toml import dump_scenario as dump_scenario  # the scenario API
from orchestrator.cosim.ssp import SystemDescription, read_ssd
from orchestrator.errors import ScenarioError

#: the status of a run that reached its stop time; a stop condition may give it too (the end
#: of a maneuver). Any other status is a label the scenario's stop conditions give.
COMPLETED = "completed"
#: the status of a run that failed (a unit, or a campaign's metrics); no stop condition gives it
ERROR = "error"
#: the status of a run that a unit ended by its own request (FMI 2 ``fmi2Terminated``)
TERMINATED = "terminated"
#: the most characters of a stop condition's status
STATUS_MAX_LENGTH = 32
#: a stop condition's status: a word of letters, digits and ``_`` (``collapsed``)
STATUS_LABEL = re.compile(rf"[A-Za-z_][A-Za-z0-9_]{{0,{STATUS_MAX_LENGTH - 1}}}")
ALGORITHMS = ("gauss-seidel", "jacobi")
#: the top-level keys of a scenario file
TOP_KEYS = frozenset(
    {
        "name",
        "description",
        "system",
        "run",
        "units",
        "python_units",
        "connections",
        "stop",
        "record",
    }
)
#: the master's clock: communication times are integer nanoseconds
NANOSECONDS = 1_000_000_000
#: the bounds of a ``[[stop]]`` table (SI, or degrees converted to rad)
STOP_BOUNDS = ("below", "above", "below_deg", "above_deg")


@dataclass
class RunSettings:
    """How the master runs (all times in s)."""

    start_time: float = 0.0
    stop_time: float = 20.0
    step: float = 0.01
    algorithm: str = "gauss-seidel"
    solve_loops: bool = True
    loop_tolerance: float = 1e-9
    loop_max_iterations: int = 20
    max_step_retries: int = 2
    input_extrapolation: bool = True
    seed: int = 0
    #: refuse an FMU whose modelDescription fails fmpy's validation (default: one warning)
    strict: bool = False

    @property
    def start_ns(self) -> int:
        """The start time in integer nanoseconds."""
        return round(self.start_time * NANOSECONDS)

    @property
    def step_ns(self) -> int:
        """The communication step in integer nanoseconds."""
        return round(self.step * NANOSECONDS)

    @property
    def n_steps(self) -> int:
        """Communication steps from the start to the stop time."""
        return round((round(self.stop_time * NANOSECONDS) - self.start_ns) / self.step_ns)

    def point_time(self, k: int) -> float:
        """Time of communication point ``k`` [s]: ``(start_ns + k * step_ns) / 1e9``, the
        integer-nanosecond clock libcosim uses too (the step from t_k is t_{k+1} - t_k)."""
        return (self.start_ns + k * self.step_ns) / NANOSECONDS


@dataclass
class UnitOverride:
    """Changes to one component of the system, and the values its system binds.

    Attributes
    ----------
    parameters : dict
        Variable (or ``<angle>_deg``) -> value: the system's bound values, then the
        scenario's own over them.
    origins : dict
        For each of ``parameters`` bound by the system and not given by the scenario:
        where the system binds it (:attr:`SystemDescription.parameter_origins`); a key
        missing here is the scenario's own.
    overridden : dict
        Each scenario key that replaces a value the system binds -> that value's origin.
    bound_units : dict
        The unit a system's ``ssv:Real`` gives its value in, where it says.
    """

    fmu: Path | None = None
    parameters: dict[str, object] = field(default_factory=dict)
    origins: dict[str, str] = field(default_factory=dict)
    overridden: dict[str, str] = field(default_factory=dict)
    bound_units: dict[str, str] = field(default_factory=dict)


@dataclass
class PythonUnitSpec:
    """A Python unit added by the scenario."""

    class_name: str
    options: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class StopCondition:
    """End the run with ``status`` when ``signal`` goes below/above a bound (SI)."""

    signal: str
    status: str
    below: float | None = None
    above: float | None = None

    def describe(self) -> str:
        bound = f"< {self.below:.6g}" if self.below is not None else f"> {self.above:.6g}"
        return f"{self.signal} {bound}"


@dataclass
class Scenario:
    """A parsed, checked scenario (see the module docstring for the format)."""

    name: str
    path: Path | None
    system: Path
    run: RunSettings = field(default_factory=RunSettings)
    units: dict[str, UnitOverride] = field(default_factory=dict)
    python_units: dict[str, PythonUnitSpec] = field(default_factory=dict)
    connections: list[tuple[str, str]] = field(default_factory=list)
    stop: list[StopCondition] = field(default_factory=list)
    record: list[str] | str = "all"
    record_every: int = 1
    description: str = ""

    @property
    def file(self) -> str:
        return str(self.path) if self.path else "<scenario>"


def _type_name(value: object) -> str:
    return type(value).__name__


class _Checker:
    def __init__(self, file: str) -> None:
        self.file = file

    def fail(self, key: str, problem: str) -> ScenarioError:
        return ScenarioError(self.file, key, problem)

    def table(self, value: object, key: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {_type_name(value)}")
        return value

    def only(self, table: dict, allowed: Collection[str], key: str) -> None:
        for k in table:
            if k not in allowed:
                where = f"{key}.{k}" if key else k
                raise self.fail(where, f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def number(self, value: object, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, got {_type_name(value)} {value!r}")
        if not math.isfinite(value):
            raise self.fail(key, f"must be finite, got {value!r}")
        return float(value)

    def integer(self, value: object, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(key, f"must be an integer, got {_type_name(value)} {value!r}")
        return value

    def boolean(self, value: object, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, got {_type_name(value)} {value!r}")
        return value

    def string(self, value: object, key: str) -> str:
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"must be a non-empty string, got {_type_name(value)} {value!r}")
        return value

    def signal(self, value: object, key: str) -> str:
        text = self.string(value, key)
        unit, dot, var = text.partition(".")
        if not dot or not unit or not var:
            raise self.fail(key, f"'{text}' is not of the form unit.variable")
        return text

    def status(self, value: object, key: str) -> str:
        label = self.string(value, key)
        if not STATUS_LABEL.fullmatch(label):
            raise self.fail(
                key,
                f"'{label}' is not a status label (letters, digits and _, at most"
                f" {STATUS_MAX_LENGTH}, not starting with a digit)",
            )
        if label == ERROR:
            raise self.fail(key, f"'{ERROR}' is the status of a failed run, not of a stop")
        return label

    def named_tables(
        self, value: object, key: str, allowed: Collection[str]
    ) -> Iterator[tuple[str, str, dict]]:
        """(name, dotted key, table) of each table in table ``key`` (``[units.<name>]``)."""
        for name, table in self.table(value, key).items():
            where = f"{key}.{name}"
            table = self.table(table, where)
            self.only(table, allowed, where)
            yield name, where, table

    def array_of_tables(
        self, value: object, key: str, allowed: Collection[str]
    ) -> Iterator[tuple[str, dict]]:
        """(indexed key, table) of each table of the array ``key`` (``[[stop]]``)."""
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of tables ([[{key}]]), got {_type_name(value)}")
        for i, table in enumerate(value):
            where = f"{key}[{i}]"
            table = self.table(table, where)
            self.only(table, allowed, where)
            yield where, table

    def path(self, value: object, key: str, base: Path, must_exist: bool = True) -> Path:
        text = self.string(value, key)
        path = (base / text).resolve()
        if must_exist and not path.exists():
            raise self.fail(key, f"file not found: {path}")
        return path


def parse_scenario(data: dict, path: Path | None = None) -> Scenario:
    """Check a scenario given as a dict (as read from TOML) and build it.

    Parameters
    ----------
    data : dict
        The TOML document.
    path : Path, optional
        The scenario file; relative paths resolve against its folder.
    """
    base = path.parent if path else Path.cwd()
    c = _Checker(str(path) if path else "<scenario>")
    c.only(data, TOP_KEYS, "")
    if "system" not in data:
        raise c.fail("system", "missing: the system (.ssd) to run")
    system = c.path(data["system"], "system", base)
    described = read_ssd(system)
    name = c.string(data.get("name", path.stem if path else "scenario"), "name")
    # the tables in the order of the file format: the first bad key found is the one told
    run = _run_settings(c, data.get("run", {}), described)
    units = _unit_overrides(c, data.get("units", {}), base)
    _fmu_default_experiment(c, run, data.get("run", {}), described, units)
    _check_run_settings(c, run)
    for component, values in described.parameters.items():
        # the system's ParameterBindings first: the scenario's own values are set after them
        override = units.setdefault(component, UnitOverride())
        origins = described.parameter_origins.get(component, {})
        own = set(override.parameters)
        for key in values:
            if key in own or f"{key}_deg" in own:
                override.overridden[key if key in own else f"{key}_deg"] = origins.get(key, "")
            else:
                override.origins[key] = origins.get(key, str(described.source))
                unit = described.parameter_units.get(component, {}).get(key)
                if unit:
                    override.bound_units[key] = unit
        override.parameters = {
            **{k: v for k, v in values.items() if f"{k}_deg" not in own},
            **override.parameters,
        }
    python_units = _python_units(c, data.get("python_units", {}), base)
    connections = _connections(c, data.get("connections", []))
    stop = _stop_conditions(c, data.get("stop", []))
    record, record_every = _record(c, data.get("record", {}))
    return Scenario(
        name=name,
        path=path,
        system=system,
        run=run,
        units=units,
        python_units=python_units,
        connections=connections,
        stop=stop,
        record=record,
        record_every=record_every,
        description=str(data.get("description", "")),
    )


def _run_settings(c: _Checker, value: object, system: SystemDescription) -> RunSettings:
    """The ``[run]`` table; start and stop time default to the system's DefaultExperiment."""
    run = c.table(value, "run")
    c.only(run, set(RunSettings.__dataclass_fields__), "run")
    settings = RunSettings()
    if system.start_time is not None:
        settings.start_time = system.start_time
    if system.stop_time is not None:
        settings.stop_time = system.stop_time
    for key in ("start_time", "stop_time", "step", "loop_tolerance"):
        if key in run:
            setattr(settings, key, c.number(run[key], f"run.{key}"))
    for key in ("loop_max_iterations", "max_step_retries", "seed"):
        if key in run:
            setattr(settings, key, c.integer(run[key], f"run.{key}"))
    for key in ("solve_loops", "input_extrapolation", "strict"):
        if key in run:
            setattr(settings, key, c.boolean(run[key], f"run.{key}"))
    if "algorithm" in run:
        settings.algorithm = c.string(run["algorithm"], "run.algorithm")
        if settings.algorithm not in ALGORITHMS:
            raise c.fail(
                "run.algorithm", f"'{settings.algorithm}' is not one of {', '.join(ALGORITHMS)}"
            )
    return settings


def _check_run_settings(c: _Checker, settings: RunSettings) -> RunSettings:
    """The ``[run]`` settings' ranges, once every default is in."""
    if settings.step <= 0:
        raise c.fail("run.step", f"must be positive, got {settings.step!r}")
    for key in ("start_time", "step"):
        value = getattr(settings, key)
        if abs(value * NANOSECONDS - round(value * NANOSECONDS)) > 1e-3:
            raise c.fail(
                f"run.{key}",
                f"{value!r} s is not a whole number of nanoseconds (the master's clock counts "
                "integer nanoseconds)",
            )
    if settings.stop_time <= settings.start_time:
        raise c.fail(
            "run.stop_time",
            f"must be after run.start_time ({settings.stop_time!r} <= {settings.start_time!r})",
        )
    if settings.loop_tolerance <= 0:
        raise c.fail("run.loop_tolerance", f"must be positive, got {settings.loop_tolerance!r}")
    if settings.loop_max_iterations < 1:
        raise c.fail("run.loop_max_iterations", f"must be >= 1, got {settings.loop_max_iterations}")
    if settings.max_step_retries < 0:
        raise c.fail("run.max_step_retries", f"must be >= 0, got {settings.max_step_retries}")
    if (settings.stop_time - settings.start_time) / settings.step > 1e8:
        raise c.fail("run.step", f"{settings.step!r} s gives more than 1e8 communication steps")
    return settings


#: RunSettings field -> the DefaultExperiment attribute of an FMU's modelDescription
_DEFAULT_EXPERIMENT = {"start_time": "startTime", "stop_time": "stopTime", "step": "stepSize"}


def _fmu_default_experiment(
    c: _Checker,
    settings: RunSettings,
    run: dict,
    system: SystemDescription,
    units: dict[str, UnitOverride],
) -> None:
    """Take start, stop time and step that neither ``[run]`` nor the system's
    DefaultExperiment gives from the FMUs' DefaultExperiments, when those that declare one
    agree; when they differ the scenario must say (an error naming the key)."""
    given = {"start_time": system.start_time, "stop_time": system.stop_time, "step": None}
    missing = [key for key in _DEFAULT_EXPERIMENT if key not in run and given[key] is None]
    if not missing:
        return
    declared: dict[str, dict[str, float]] = {key: {} for key in missing}
    for name, fmu in system.components.items():
        override = units.get(name)
        experiment = _default_experiment(override.fmu if override and override.fmu else fmu)
        for key in missing:
            if experiment.get(key) is not None:
                declared[key][name] = experiment[key]
    for key in missing:
        values = set(declared[key].values())
        if len(values) == 1:
            setattr(settings, key, values.pop())
        elif len(values) > 1:
            listing = ", ".join(f"{n}: {v!r}" for n, v in sorted(declared[key].items()))
            raise c.fail(
                f"run.{key}", f"not given, and the FMUs' DefaultExperiments differ ({listing})"
            )


_EXPERIMENTS: dict[tuple[str, float], dict[str, float | None]] = {}


def _default_experiment(fmu: Path) -> dict[str, float | None]:
    """An FMU's DefaultExperiment (start_time, stop_time, step; None where not declared),
    read once per file version; an unreadable FMU declares none (loading it reports why)."""
    try:
        key = (str(fmu), fmu.stat().st_mtime)
    except OSError:
        return {}
    if key not in _EXPERIMENTS:
        from fmpy import read_model_description

        from orchestrator.cosim.fmi_description import LOAD_LOCK

        try:
            with LOAD_LOCK:  # lxml's parsers, one thread at a time (fmi_description)
                experiment = read_model_description(str(fmu), validate=False).defaultExperiment
        except Exception:  # noqa: BLE001 - the FMU's own load names the problem
            experiment = None
        _EXPERIMENTS[key] = {
            field_name: (
                float(getattr(experiment, attribute))
                if experiment is not None and getattr(experiment, attribute) is not None
                else None
            )
            for field_name, attribute in _DEFAULT_EXPERIMENT.items()
        }
    return _EXPERIMENTS[key]


#: the keys of a ``[units.<unit>]`` table
_UNIT_KEYS = frozenset({"fmu", "parameters"})


def flat_unit_tables(value: object) -> object:
    """The ``[units]`` table with the tables of units of nested systems by their flat name:
    ``[units.inner.b.parameters]`` (TOML: ``{"inner": {"b": {...}}}``) is unit ``inner.b``,
    as ``[units."inner.b".parameters]`` is. A table is a unit's if it is empty or holds a
    key of a unit's table; one that holds only tables of other names is a system's."""
    if not isinstance(value, dict):
        return value
    flat: dict[str, object] = {}

    def visit(prefix: str, table: dict) -> None:
        for name, sub in table.items():
            is_system = (
                isinstance(sub, dict)
                and sub
                and not set(sub) & _UNIT_KEYS
                and all(isinstance(v, dict) for v in sub.values())
            )
            if is_system:
                visit(f"{prefix}{name}.", sub)  # type: ignore[arg-type]
            else:
                flat[f"{prefix}{name}"] = sub

    visit("", value)
    return flat


def _unit_overrides(c: _Checker, value: object, base: Path) -> dict[str, UnitOverride]:
    """The ``[units.<unit>]`` tables (a nested system's unit by its flat name)."""
    overrides = {}
    for unit, key, table in c.named_tables(flat_unit_tables(value), "units", _UNIT_KEYS):
        override = UnitOverride()
        if "fmu" in table:
            override.fmu = c.path(table["fmu"], f"{key}.fmu", base)
            if override.fmu.suffix != ".fmu":
                raise c.fail(f"{key}.fmu", f"{override.fmu} is not an .fmu file")
        params = c.table(table.get("parameters", {}), f"{key}.parameters")
        for name, param in params.items():
            where = f"{key}.parameters.{name}"
            if isinstance(param, dict) or (isinstance(param, list) and not _scalars(param)):
                raise c.fail(
                    where,
                    f"must be a scalar (or, for an FMI 3 array, a list of scalars), got "
                    f"{_type_name(param)}",
                )
            if isinstance(param, list):  # an FMI 3 array (its size is the FMU's to check)
                override.parameters[name] = param
                continue
            # "./x.csv": a file beside the scenario, given to the FMU as an absolute path
            override.parameters[name] = (
                str(c.path(param, where, base)) if is_file_parameter(param) else param
            )
        overrides[unit] = override
    return overrides


def _scalars(values: list) -> bool:
    """True for a non-empty list of scalars, or of such lists (an array by dimension)."""
    return bool(values) and all(
        _scalars(v) if isinstance(v, list) else not isinstance(v, dict) for v in values
    )


def _python_units(c: _Checker, value: object, base: Path) -> dict[str, PythonUnitSpec]:
    """The ``[python_units.<unit>]`` tables."""
    specs = {}
    for unit, key, table in c.named_tables(value, "python_units", {"class", "options"}):
        if "class" not in table:
            raise c.fail(f"{key}.class", "missing: a builtin name or module:Class")
        options = dict(c.table(table.get("options", {}), f"{key}.options"))
        for name, option in options.items():
            if name.endswith(FILE_OPTION_SUFFIX) and isinstance(option, str):
                options[name] = str(c.path(option, f"{key}.options.{name}", base))
        specs[unit] = PythonUnitSpec(c.string(table["class"], f"{key}.class"), options)
    return specs


def _connections(c: _Checker, value: object) -> list[tuple[str, str]]:
    """The ``[[connections]]`` tables: (from, to) signal pairs."""
    connections = []
    for key, conn in c.array_of_tables(value, "connections", {"from", "to"}):
        for end in ("from", "to"):
            if end not in conn:
                raise c.fail(f"{key}.{end}", "missing")
        connections.append(
            (c.signal(conn["from"], f"{key}.from"), c.signal(conn["to"], f"{key}.to"))
        )
    return connections


def _stop_conditions(c: _Checker, value: object) -> list[StopCondition]:
    """The ``[[stop]]`` tables."""
    stops = []
    for key, stop in c.array_of_tables(value, "stop", {"signal", "status", *STOP_BOUNDS}):
        if "signal" not in stop or "status" not in stop:
            raise c.fail(key, "needs 'signal' and 'status'")
        status = c.status(stop["status"], f"{key}.status")
        bounds = [k for k in STOP_BOUNDS if k in stop]
        if len(bounds) != 1:
            raise c.fail(key, f"needs exactly one of {', '.join(STOP_BOUNDS)} (got {bounds})")
        bound = bounds[0]
        limit = c.number(stop[bound], f"{key}.{bound}")
        if bound.endswith("_deg"):
            limit = math.radians(limit)
        side = bound.removesuffix("_deg")
        stops.append(
            StopCondition(
                c.signal(stop["signal"], f"{key}.signal"),
                status,
                below=limit if side == "below" else None,
                above=limit if side == "above" else None,
            )
        )
    return stops


def _record(c: _Checker, value: object) -> tuple[list[str] | str, int]:
    """The ``[record]`` table: the recorded signals (or ``"all"``) and every how many points."""
    record = c.table(value, "record")
    c.only(record, {"signals", "every"}, "record")
    signals = record.get("signals", "all")
    if signals != "all":
        if not isinstance(signals, list) or not signals:
            raise c.fail("record.signals", 'must be "all" or a non-empty list of unit.variable')
        signals = [c.signal(s, f"record.signals[{i}]") for i, s in enumerate(signals)]
    every = 1
    if "every" in record:
        every = c.integer(record["every"], "record.every")
        if every < 1:
            raise c.fail("record.every", f"must be >= 1, got {every}")
    return signals, every


def read_scenario_document(path: Path | str) -> tuple[dict, Path]:
    """The TOML document of a scenario file, unchecked, and the file's absolute path.

    A scenario beside a ``SHA256SUMS`` (a run folder) has its files checked first.

    Raises
    ------
    ScenarioError
        For a missing file, a TOML syntax error, or a run-folder file that changed.
    """
    path = Path(path).resolve()
    if not path.exists():
        raise ScenarioError(str(path), "", "no such scenario file")
    if not path.is_file():
        raise ScenarioError(str(path), "", "not a file (a scenario is a TOML file)")
    verify_bundle(path)  # a run folder's files are the ones that ran
    try:
        return tomllib.loads(path.read_text()), path
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), "", f"TOML syntax error: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "", f"cannot read: {exc}") from exc


def load_scenario(path: Path | str) -> Scenario:
    """Read and check a scenario TOML file.

    Raises
    ------
    ScenarioError
        For a missing file, a TOML syntax error, or any invalid key or value.
    """
    data, path = read_scenario_document(path)
    return parse_scenario(data, path)

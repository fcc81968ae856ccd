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
    status = "collapsed"

    [record]
    signals = "all"                        # or a list of "unit.variable"
    every = 1                              # record every n-th communication point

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
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.cosim.bundle import FILE_OPTION_SUFFIX, is_file_parameter, verify_bundle
from orchestrator.errors import ScenarioError

STATUSES = ("completed", "collapsed", "slack", "ground", "error")
ALGORITHMS = ("gauss-seidel", "jacobi")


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


@dataclass
class UnitOverride:
    """Changes to one component of the system."""

    fmu: Path | None = None
    parameters: dict[str, object] = field(default_factory=dict)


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

    def only(self, table: dict, allowed: set[str], key: str) -> None:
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
    file = str(path) if path else "<scenario>"
    base = path.parent if path else Path.cwd()
    c = _Checker(file)
    c.only(
        data,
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
        },
        "",
    )
    if "system" not in data:
        raise c.fail("system", "missing: the system (.ssd) to run")
    system = c.path(data["system"], "system", base)
    scenario = Scenario(
        name=c.string(data.get("name", path.stem if path else "scenario"), "name"),
        path=path,
        system=system,
        description=str(data.get("description", "")),
    )

    run = c.table(data.get("run", {}), "run")
    c.only(run, set(RunSettings.__dataclass_fields__), "run")
    settings = RunSettings()
    for key in ("start_time", "stop_time", "step", "loop_tolerance"):
        if key in run:
            setattr(settings, key, c.number(run[key], f"run.{key}"))
    for key in ("loop_max_iterations", "max_step_retries", "seed"):
        if key in run:
            setattr(settings, key, c.integer(run[key], f"run.{key}"))
    for key in ("solve_loops", "input_extrapolation"):
        if key in run:
            setattr(settings, key, c.boolean(run[key], f"run.{key}"))
    if "algorithm" in run:
        settings.algorithm = c.string(run["algorithm"], "run.algorithm")
        if settings.algorithm not in ALGORITHMS:
            raise c.fail(
                "run.algorithm", f"'{settings.algorithm}' is not one of {', '.join(ALGORITHMS)}"
            )
    if settings.step <= 0:
        raise c.fail("run.step", f"must be positive, got {settings.step!r}")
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
    scenario.run = settings

    for unit, table in c.table(data.get("units", {}), "units").items():
        key = f"units.{unit}"
        table = c.table(table, key)
        c.only(table, {"fmu", "parameters"}, key)
        override = UnitOverride()
        if "fmu" in table:
            override.fmu = c.path(table["fmu"], f"{key}.fmu", base)
            if override.fmu.suffix != ".fmu":
                raise c.fail(f"{key}.fmu", f"{override.fmu} is not an .fmu file")
        params = c.table(table.get("parameters", {}), f"{key}.parameters")
        for name, value in params.items():
            where = f"{key}.parameters.{name}"
            if isinstance(value, dict | list):
                raise c.fail(where, f"must be a scalar, got {_type_name(value)}")
            # "./x.csv": a file beside the scenario, given to the FMU as an absolute path
            override.parameters[name] = (
                str(c.path(value, where, base)) if is_file_parameter(value) else value
            )
        scenario.units[unit] = override

    for unit, table in c.table(data.get("python_units", {}), "python_units").items():
        key = f"python_units.{unit}"
        table = c.table(table, key)
        c.only(table, {"class", "options"}, key)
        if "class" not in table:
            raise c.fail(f"{key}.class", "missing: a builtin name or module:Class")
        options = dict(c.table(table.get("options", {}), f"{key}.options"))
        for name, value in options.items():
            if name.endswith(FILE_OPTION_SUFFIX) and isinstance(value, str):
                options[name] = str(c.path(value, f"{key}.options.{name}", base))
        scenario.python_units[unit] = PythonUnitSpec(
            c.string(table["class"], f"{key}.class"), options
        )

    connections = data.get("connections", [])
    if not isinstance(connections, list):
        raise c.fail("connections", f"must be an array of tables, got {_type_name(connections)}")
    for i, conn in enumerate(connections):
        key = f"connections[{i}]"
        conn = c.table(conn, key)
        c.only(conn, {"from", "to"}, key)
        for end in ("from", "to"):
            if end not in conn:
                raise c.fail(f"{key}.{end}", "missing")
        scenario.connections.append(
            (c.signal(conn["from"], f"{key}.from"), c.signal(conn["to"], f"{key}.to"))
        )

    stops = data.get("stop", [])
    if not isinstance(stops, list):
        raise c.fail("stop", f"must be an array of tables ([[stop]]), got {_type_name(stops)}")
    for i, stop in enumerate(stops):
        key = f"stop[{i}]"
        stop = c.table(stop, key)
        c.only(stop, {"signal", "status", "below", "above", "below_deg", "above_deg"}, key)
        if "signal" not in stop or "status" not in stop:
            raise c.fail(key, "needs 'signal' and 'status'")
        status = c.string(stop["status"], f"{key}.status")
        if status not in STATUSES[:-1]:
            raise c.fail(f"{key}.status", f"'{status}' is not one of {', '.join(STATUSES[:-1])}")
        bounds = [k for k in ("below", "above", "below_deg", "above_deg") if k in stop]
        if len(bounds) != 1:
            raise c.fail(
                key, f"needs exactly one of below, above, below_deg, above_deg (got {bounds})"
            )
        bound = bounds[0]
        value = c.number(stop[bound], f"{key}.{bound}")
        if bound.endswith("_deg"):
            value = math.radians(value)
        side = bound.removesuffix("_deg")
        scenario.stop.append(
            StopCondition(
                c.signal(stop["signal"], f"{key}.signal"),
                status,
                below=value if side == "below" else None,
                above=value if side == "above" else None,
            )
        )

    record = c.table(data.get("record", {}), "record")
    c.only(record, {"signals", "every"}, "record")
    signals = record.get("signals", "all")
    if signals != "all":
        if not isinstance(signals, list) or not signals:
            raise c.fail("record.signals", 'must be "all" or a non-empty list of unit.variable')
        signals = [c.signal(s, f"record.signals[{i}]") for i, s in enumerate(signals)]
    scenario.record = signals
    if "every" in record:
        scenario.record_every = c.integer(record["every"], "record.every")
        if scenario.record_every < 1:
            raise c.fail("record.every", f"must be >= 1, got {scenario.record_every}")
    return scenario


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


def _toml_value(value: object, key: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ScenarioError("<scenario>", key, f"{value!r} cannot be written to TOML")
        return repr(value)  # shortest text that reads back to the same double
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v, key) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{ "
            + ", ".join(f"{k} = {_toml_value(v, f'{key}.{k}')}" for k, v in value.items())
            + " }"
        )
    raise ScenarioError("<scenario>", key, f"{type(value).__name__} cannot be written to TOML")


def dump_scenario(data: dict) -> str:
    """TOML text of a scenario document (the inverse of reading it with tomllib).

    Tables become ``[a.b]`` sections, lists of tables ``[[a]]``; floats are written
    with ``repr`` so that every value reads back bit for bit.
    """
    lines: list[str] = []

    def table(prefix: str, body: dict) -> None:
        scalars = {
            k: v
            for k, v in body.items()
            if not isinstance(v, dict)
            and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))
        }
        if prefix and (scalars or not body):
            lines.append(f"\n[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {_toml_value(v, f'{prefix}.{k}' if prefix else k)}")
        for k, v in body.items():
            name = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                table(name, v)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    for ik, iv in item.items():
                        lines.append(f"{ik} = {_toml_value(iv, f'{name}.{ik}')}")

    table("", data)
    return "\n".join(lines).lstrip("\n") + "\n"

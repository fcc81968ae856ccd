"""System structure: components (FMUs), connections and parameter values, read from
SSP 1.0 ``.ssd``.

The plant's ``systems/kite_plant/SystemStructure.ssd`` is the same file that
libcosim loads. Read are: components with their ``source``, connections between
connectors, each component's ``ssd:ParameterBindings`` (inline
``ssd:ParameterValues`` or an ``.ssv`` file beside the ``.ssd``, applied in the
order given) and the ``ssd:DefaultExperiment``. A scenario's own parameter values
and ``[run]`` times take precedence over the system's
(:func:`orchestrator.cosim.scenario.parse_scenario`). What kitecosim cannot honour
(a parameter mapping, a binding with a ``prefix``, system-level bindings, an
enumeration or binary value) is an error, never ignored.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.errors import ScenarioError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_NS = {"ssd": SSD_NS, "ssv": SSV_NS}
#: the texts of an ``ssv:Boolean`` value (XML Schema's boolean)
_BOOLEANS = {"true": True, "1": True, "false": False, "0": False}


@dataclass(frozen=True)
class Connection:
    """``source_unit.source_var -> target_unit.target_var``."""

    source_unit: str
    source_var: str
    target_unit: str
    target_var: str

    def __str__(self) -> str:
        return f"{self.source_unit}.{self.source_var} -> {self.target_unit}.{self.target_var}"


@dataclass
class SystemDescription:
    """Components (instance name -> FMU path), connections and bound parameter values.

    Attributes
    ----------
    parameters : dict
        Component -> {variable: value} of its ``ParameterBindings`` (SI, as
        written; float, int, bool or str by the ``ssv`` type).
    start_time, stop_time : float or None
        The ``DefaultExperiment`` [s]; None where not given.
    """

    name: str
    components: dict[str, Path] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    source: Path | None = None
    parameters: dict[str, dict[str, object]] = field(default_factory=dict)
    start_time: float | None = None
    stop_time: float | None = None


#: resolved .ssd path -> (versions of the files it was read from, the description): a
#: campaign worker reads its system three times per run (scenario, units, master)
_READ: dict[Path, tuple[tuple[tuple[str, int, int], ...], SystemDescription]] = {}


def _version(path: Path) -> tuple[str, int, int]:
    stat = path.stat()
    return str(path), stat.st_mtime_ns, stat.st_size


def _copy(desc: SystemDescription) -> SystemDescription:
    return dataclasses.replace(
        desc,
        components=dict(desc.components),
        connections=list(desc.connections),
        parameters={name: dict(values) for name, values in desc.parameters.items()},
    )


def read_ssd(path: Path) -> SystemDescription:
    """Read an SSP 1.0 SystemStructure.ssd (a file, or a folder holding one).

    A file read before and unchanged since (neither the .ssd nor an .ssv it binds) is
    not parsed again; every call returns a description of its own.

    Raises
    ------
    ScenarioError
        Naming the file and the element for every problem found.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "SystemStructure.ssd"
    if not path.exists():
        raise ScenarioError(str(path), "", "no such system file")
    key = path.resolve()
    cached = _READ.get(key)
    if cached is not None:
        try:
            if all(_version(Path(version[0])) == version for version in cached[0]):
                return _copy(cached[1])
        except OSError:
            pass
    files = [path]
    desc = _read_ssd(path, files)
    _READ[key] = (tuple(_version(f) for f in files), desc)
    return _copy(desc)


def _read_ssd(path: Path, files: list[Path]) -> SystemDescription:
    root = _parse_xml(path)
    system = root.find("ssd:System", _NS)
    if root.tag != f"{{{SSD_NS}}}SystemStructureDescription" or system is None:
        raise ScenarioError(
            str(path), "", "not an SSP 1.0 SystemStructureDescription with a System"
        )
    desc = SystemDescription(name=system.get("name", path.stem), source=path)
    if system.find("ssd:ParameterBindings", _NS) is not None:
        raise ScenarioError(
            str(path), f"System {desc.name}", "system-level ParameterBindings are not supported"
        )
    for comp in system.findall("ssd:Elements/ssd:Component", _NS):
        name, source = comp.get("name"), comp.get("source")
        if not name or not source:
            raise ScenarioError(str(path), "Component", "needs 'name' and 'source'")
        if name in desc.components:
            raise ScenarioError(str(path), f"Component {name}", "duplicate component name")
        desc.components[name] = (path.parent / source).resolve()
        values = _bound_values(path, name, comp, files)
        if values:
            desc.parameters[name] = values
    for conn in system.findall("ssd:Connections/ssd:Connection", _NS):
        keys = ("startElement", "startConnector", "endElement", "endConnector")
        values = [conn.get(k) for k in keys]
        if not all(values):
            raise ScenarioError(str(path), "Connection", f"needs {', '.join(keys)}")
        c = Connection(*values)  # type: ignore[arg-type]
        for unit in (c.source_unit, c.target_unit):
            if unit not in desc.components:
                raise ScenarioError(str(path), f"Connection {c}", f"unknown component '{unit}'")
        desc.connections.append(c)
    experiment = root.find("ssd:DefaultExperiment", _NS)
    if experiment is not None:
        for attribute in ("startTime", "stopTime"):
            text = experiment.get(attribute)
            if text is not None:
                value = _number(path, "DefaultExperiment", attribute, text)
                setattr(desc, "start_time" if attribute == "startTime" else "stop_time", value)
    return desc


def _parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(str(path), "", f"not valid XML: {exc}") from exc
    except OSError as exc:
        raise ScenarioError(str(path), "", f"cannot read: {exc}") from exc


def _number(path: Path, element: str, attribute: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ScenarioError(str(path), f"{element} {attribute}", f"not a finite number: {text!r}")
    return value


def _bound_values(
    path: Path, component: str, element: ET.Element, files: list[Path]
) -> dict[str, object]:
    """{variable: value} of a component's ParameterBindings, later bindings winning (the
    .ssv files read are added to ``files``)."""
    values: dict[str, object] = {}
    for i, binding in enumerate(element.findall("ssd:ParameterBindings/ssd:ParameterBinding", _NS)):
        where = f"Component {component} ParameterBinding[{i}]"
        if binding.get("prefix"):
            raise ScenarioError(str(path), where, "a 'prefix' is not supported")
        if binding.find("ssd:ParameterMapping", _NS) is not None:
            raise ScenarioError(str(path), where, "a ParameterMapping is not supported")
        inline = binding.find("ssd:ParameterValues", _NS)
        source = binding.get("source")
        if inline is not None and source:
            raise ScenarioError(str(path), where, "has both 'source' and ParameterValues")
        if inline is not None:
            values_file, parameter_set = path, inline.find("ssv:ParameterSet", _NS)
        elif source:
            values_file = (path.parent / source).resolve()
            if not values_file.is_file():
                raise ScenarioError(str(path), where, f"no such parameter file: {values_file}")
            files.append(values_file)
            parameter_set = _parse_xml(values_file)
            if parameter_set.tag != f"{{{SSV_NS}}}ParameterSet":
                parameter_set = None
        else:
            raise ScenarioError(str(path), where, "needs 'source' or ParameterValues")
        if parameter_set is None:
            raise ScenarioError(str(values_file), where, "no ssv:ParameterSet")
        for parameter in parameter_set.findall("ssv:Parameters/ssv:Parameter", _NS):
            name = parameter.get("name")
            if not name:
                raise ScenarioError(str(values_file), where, "a Parameter needs 'name'")
            values[name] = _parameter_value(values_file, f"{where} {name}", parameter)
    return values


def _parameter_value(path: Path, where: str, parameter: ET.Element) -> object:
    """The value of one ``ssv:Parameter`` (Real, Integer, Boolean or String)."""
    for typed in parameter:
        kind = typed.tag.rpartition("}")[2]
        if typed.tag.partition("}")[0] != "{" + SSV_NS:
            continue  # annotations and other namespaces
        text = typed.get("value")
        if text is None:
            raise ScenarioError(str(path), where, f"ssv:{kind} needs 'value'")
        if kind == "Real":
            return _number(path, where, "value", text)
        if kind == "Integer":
            try:
                return int(text)
            except ValueError:
                raise ScenarioError(str(path), where, f"not an integer: {text!r}") from None
        if kind == "Boolean":
            if text.strip() not in _BOOLEANS:
                raise ScenarioError(str(path), where, f"not a boolean: {text!r}")
            return _BOOLEANS[text.strip()]
        if kind == "String":
            return text
        raise ScenarioError(str(path), where, f"ssv:{kind} values are not supported")
    raise ScenarioError(str(path), where, "no value (ssv:Real, Integer, Boolean or String)")

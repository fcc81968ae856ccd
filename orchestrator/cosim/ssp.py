"""System structure: components (FMUs), connections and parameter values, read from
SSP 1.0 ``.ssd``.

The plant's ``systems/kite_plant/SystemStructure.ssd`` is the same file that
libcosim loads. Read are: components with their ``source``, connections between
connectors, each component's ``ssd:ParameterBindings`` (inline
``ssd:ParameterValues`` or an ``.ssv`` file beside the ``.ssd``, applied in the
order given) and the ``ssd:DefaultExperiment``. A scenario's own parameter values
and ``[run]`` times take precedence over the system's
(:func:`orchestrator.cosim.scenario.parse_scenario`). An ``.ssp`` archive is read from
its unpacked copy (once per archive version). What kitecosim cannot honour is an error
naming the element and the file, never ignored (:func:`check_supported`): a nested
system, system connectors, signal dictionaries, a connection transformation, a unit
conversion on a connection, a source that is no file (``proxyfmu://``), a component that
is no FMU or is model exchange, a parameter mapping, a binding with a ``prefix``,
system-level bindings, an enumeration or binary value. Annotations are skipped with one
warning naming their types; layout (geometry, graphical elements) does not change a run
and is read past. ``docs/ssp-support.md`` is the feature table.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tempfile
import warnings
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.cosim.units import XML_BOOLEANS
from orchestrator.errors import ScenarioError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
_NS = {"ssd": SSD_NS, "ssv": SSV_NS}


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
    if path.suffix == ".ssp":
        path = unpacked_archive(path) / "SystemStructure.ssd"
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


def unpacked_archive(archive: Path) -> Path:
    """The folder an ``.ssp`` archive is unpacked into (the system, its FMUs and resources,
    with their relative paths), once per archive content: a folder named by its sha256
    under the system's temporary folder."""
    try:
        digest = hashlib.sha256(archive.read_bytes()).hexdigest()[:16]
        folder = Path(tempfile.gettempdir()) / "kitecosim-ssp" / f"{archive.stem}-{digest}"
        if not (folder / "SystemStructure.ssd").is_file():
            with zipfile.ZipFile(archive) as zipped:
                names = zipped.namelist()
                if "SystemStructure.ssd" not in names:
                    raise ScenarioError(str(archive), "", "an .ssp without SystemStructure.ssd")
                for name in names:  # no member may leave the folder
                    if name.startswith("/") or ".." in Path(name).parts:
                        raise ScenarioError(str(archive), name, "a path outside the archive")
                partial = folder.with_name(folder.name + ".partial")
                zipped.extractall(partial)
                partial.replace(folder)
    except zipfile.BadZipFile:
        raise ScenarioError(str(archive), "", "not an SSP archive (not a zip file)") from None
    except OSError as exc:
        if (folder / "SystemStructure.ssd").is_file():  # unpacked by a concurrent reader
            return folder
        raise ScenarioError(str(archive), "", f"cannot unpack: {exc}") from exc
    return folder


def _read_ssd(path: Path, files: list[Path]) -> SystemDescription:
    root = _parse_xml(path)
    system = root.find("ssd:System", _NS)
    if root.tag != f"{{{SSD_NS}}}SystemStructureDescription" or system is None:
        raise ScenarioError(
            str(path), "", "not an SSP 1.0 SystemStructureDescription with a System"
        )
    skipped = check_supported(path, root)
    if skipped:
        warnings.warn(
            f"{path}: annotations not understood, skipped: {', '.join(sorted(skipped))}",
            RuntimeWarning,
            stacklevel=4,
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
        if values[1] and values[3] and not (values[0] and values[2]):
            raise ScenarioError(
                str(path),
                f"Connection {values[0] or '(system)'}.{values[1]} -> "
                f"{values[2] or '(system)'}.{values[3]}",
                "a connection to the system's own connector is not supported",
            )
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


#: elements that do not change what runs (layout): read past
_LAYOUT = frozenset(
    {"SystemGeometry", "ElementGeometry", "ConnectorGeometry", "ConnectionGeometry"}
    | {"GraphicalElements"}
)
#: the connector types of SSP 1.0 (ssc:)
_CONNECTOR_TYPES = frozenset({"Real", "Integer", "Boolean", "String", "Enumeration", "Binary"})
#: what each element may hold, as kitecosim reads it
_CHILDREN = {
    "SystemStructureDescription": {"System", "Enumerations", "Units", "DefaultExperiment"},
    "System": {"Elements", "Connections", "ParameterBindings"},
    "Elements": {"Component"},
    "Component": {"Connectors", "ParameterBindings"},
    "Connectors": {"Connector"},
    "Connector": _CONNECTOR_TYPES,
    "Connections": {"Connection"},
    "Connection": set(),
    "DefaultExperiment": set(),
}
#: why an element kitecosim does not run is refused
_REFUSED = {
    "System": "a nested system is not supported (flatten it into one system)",
    "SignalDictionaries": "signal dictionaries are not supported",
    "SignalDictionaryReference": "signal dictionaries are not supported",
    "LinearTransformation": "connection transformations are not supported",
    "BooleanMappingTransformation": "connection transformations are not supported",
    "IntegerMappingTransformation": "connection transformations are not supported",
    "EnumerationMappingTransformation": "connection transformations are not supported",
}


def _local(element: ET.Element) -> str:
    return element.tag.rpartition("}")[2]


def check_supported(path: Path, root: ET.Element) -> set[str]:
    """Refuse, naming the element and ``path``, what a run of the system could not honour;
    return the types of the annotations found (to be skipped with a warning)."""
    skipped: set[str] = set()

    def walk(element: ET.Element, where: str) -> None:
        name = _local(element)
        for child in element:
            child_name = _local(child)
            label = f"{where}/{child_name}" + (f" {child.get('name')}" if child.get("name") else "")
            if child_name == "Annotations":
                skipped.update(a.get("type", "?") for a in child)
                continue
            if child_name in _LAYOUT or name in ("Enumerations", "Units", "ParameterBindings"):
                continue  # layout; definitions; bindings (checked where they are read)
            if child_name in _REFUSED and not (name == "SystemStructureDescription"):
                raise ScenarioError(str(path), label, _REFUSED[child_name])
            if child_name == "Connectors" and name == "System" and len(child):
                raise ScenarioError(
                    str(path), label, "system connectors are not supported (a system's own "
                    "inputs and outputs: connect its components directly)"
                )
            if child_name not in _CHILDREN.get(name, set()) and name != "Connector":
                raise ScenarioError(str(path), label, "not an element kitecosim reads")
            if child_name == "Component":
                _check_component(path, child, label)
            if child_name == "Connection":
                _check_connection(path, child, label, root)
            walk(child, label)

    walk(root, "")
    return skipped


def _check_component(path: Path, component: ET.Element, where: str) -> None:
    kind = component.get("type", "application/x-fmu-sharedlibrary")
    if kind != "application/x-fmu-sharedlibrary":
        raise ScenarioError(str(path), where, f"type {kind!r}: only FMU components are supported")
    if component.get("implementation", "CoSimulation") == "ModelExchange":
        raise ScenarioError(str(path), where, "implementation 'ModelExchange' is not supported")
    source = component.get("source", "")
    scheme = source.partition("://")[0] if "://" in source else ""
    if scheme and scheme != "file":
        raise ScenarioError(
            str(path), where, f"source {source!r}: a {scheme}:// source is not a file we can load"
        )


def _connector_unit(root: ET.Element, element: str | None, connector: str | None) -> str | None:
    """The unit an .ssd declares for a component's connector (ssc:Real unit), if any."""
    for component in root.iterfind("ssd:System/ssd:Elements/ssd:Component", _NS):
        if component.get("name") != element:
            continue
        for item in component.iterfind("ssd:Connectors/ssd:Connector", _NS):
            if item.get("name") == connector:
                for typed in item:
                    if _local(typed) == "Real":
                        return typed.get("unit")
    return None


def _check_connection(path: Path, connection: ET.Element, where: str, root: ET.Element) -> None:
    """A connection whose ends declare different units needs a conversion: refused unless
    the file asks for none (``suppressUnitConversion="true"``)."""
    if connection.get("suppressUnitConversion", "false") in ("true", "1"):
        return
    start = _connector_unit(root, connection.get("startElement"), connection.get("startConnector"))
    end = _connector_unit(root, connection.get("endElement"), connection.get("endConnector"))
    if start and end and start != end:
        raise ScenarioError(
            str(path),
            where,
            f"the units differ ({start} -> {end}): unit conversion is not supported (set "
            "suppressUnitConversion=\"true\" to pass the values as they are)",
        )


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
            if text.strip() not in XML_BOOLEANS:
                raise ScenarioError(str(path), where, f"not a boolean: {text!r}")
            return XML_BOOLEANS[text.strip()]
        if kind == "String":
            return text
        raise ScenarioError(str(path), where, f"ssv:{kind} values are not supported")
    raise ScenarioError(str(path), where, "no value (ssv:Real, Integer, Boolean or String)")

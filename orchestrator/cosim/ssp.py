"""System structure: components (FMUs), connections and parameter values, read from
SSP 1.0 (``.ssd`` files, folders holding one, ``.ssp`` archives).

The plant's ``systems/kite_plant/SystemStructure.ssd`` is the same file that libcosim
loads. The reader flattens a system into what the master runs: a set of FMU components
and connections between their variables (:class:`SystemDescription`).

- **Nested systems** (an ``ssd:System`` among the elements, or a component whose source
  is another ``.ssd`` or ``.ssp``) are flattened: a component ``pump`` of the subsystem
  ``hydraulics`` is the unit ``hydraulics.pump``, and its variable ``p`` the signal
  ``hydraulics.pump.p``. A connection through system connectors (a subsystem's, or the
  system's own) becomes a connection of the two FMU variables at its ends; one output
  may feed several inputs through them. The top-level system's own connectors are its
  interface to the outside: in a run nothing drives them (a component input fed only by
  one keeps its start value, or the value bound to the connector).
- **ParameterBindings** in every form of SSP 1.0: inline ``ssd:ParameterValues`` or a
  ``source`` file (``.ssv``; ``sourceBase="component"``: a file inside the component's
  FMU), on components and on systems (names relative to the system: ``element.variable``,
  ``subsystem.element.variable``, or a connector of the system, whose value goes to the
  variables it feeds), with a ``prefix`` prepended to every name and an ``ssd:ParameterMapping``
  (inline, or an ``.ssm`` file) renaming names and transforming values. Precedence is the
  standard's: later bindings of an element over earlier ones; a system's over those of
  its elements (the higher level wins); a component that references another SSD binds
  after that SSD's own top-level bindings. A name that matches no variable of a system is
  ignored as the standard says, with one warning naming it
  (:attr:`SystemDescription.unmatched`); a component's own names are checked against its
  FMU when the units are built (:func:`orchestrator.cosim.assembly.apply_parameters`).
  Every value remembers where it was bound (:attr:`SystemDescription.parameter_origins`).
- **Connections** carry the steps a value takes on its way
  (:mod:`orchestrator.cosim.ssp_transforms`): the conversion between the units the
  connectors declare (the file's ``ssd:Units``; none with ``suppressUnitConversion``),
  then the connection's transformation.
- The ``ssd:DefaultExperiment``'s start and stop time. A scenario's own parameter values
  and ``[run]`` times take precedence over the system's
  (:func:`orchestrator.cosim.scenario.parse_scenario`).

What kitecosim cannot honour is an error naming the element and the file, never ignored
(:func:`check_supported`): signal dictionaries, a source that is no file (``proxyfmu://``,
``http://``), a component that is no FMU, SSD or SSP or is model exchange, a binding of
another MIME type. Annotations are skipped with one warning naming their types; layout
(geometry, graphical elements) does not change a run and is read past.
``docs/ssp-support.md`` is the feature table.
"""

from __future__ import annotations

import dataclasses
import hashlib
import tempfile
import urllib.parse
import warnings
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.cosim.physical_units import UnitDefinition
from orchestrator.cosim.ssp_bindings import BindingReader, BoundValue
from orchestrator.cosim.ssp_transforms import (
    TRANSFORMATIONS,
    Step,
    read_transformation,
    read_units,
    unit_conversion,
)
from orchestrator.cosim.ssp_xml import (
    NAMESPACES,
    SSC_NS,
    SSD_NS,
    SSM_NS,
    SSV_NS,
    finite_number,
    local_name,
    parse_xml,
    resolve_source,
)
from orchestrator.errors import ScenarioError

_NS = NAMESPACES
SYSTEM_FILE = "SystemStructure.ssd"
#: the MIME types of components and bindings (SSP 1.0)
FMU_TYPE = "application/x-fmu-sharedlibrary"
SSD_TYPE = "application/x-ssp-definition"
SSP_TYPE = "application/x-ssp-package"
#: where .ssp archives are unpacked (:func:`unpacked_archive`)
UNPACKED_ROOT = Path(tempfile.gettempdir()).resolve() / "kitecosim-ssp"
#: the kinds of system connector that take a bound value (a start value of what they feed)
_BINDABLE_KINDS = frozenset({"input", "parameter", "inout"})


@dataclass(frozen=True)
class Connection:
    """``source_unit.source_var -> target_unit.target_var``, with the steps a value takes
    on its way (:mod:`~orchestrator.cosim.ssp_transforms`: unit conversions and
    transformations, in order).

    Attributes
    ----------
    units : tuple of (str or None)
        The units the system declares for the two connectors (None: not declared).
    suppress_unit_conversion : bool
        The system asks for no conversion on the way (values passed as they are).
    origin : str
        The file and element the connection comes from ("" for a scenario's).
    """

    source_unit: str
    source_var: str
    target_unit: str
    target_var: str
    steps: tuple[Step, ...] = ()
    units: tuple[str | None, str | None] = field(default=(None, None), compare=False)
    suppress_unit_conversion: bool = field(default=False, compare=False)
    origin: str = field(default="", compare=False)

    def __str__(self) -> str:
        return f"{self.source_unit}.{self.source_var} -> {self.target_unit}.{self.target_var}"


@dataclass
class SystemDescription:
    """Components (unit name -> FMU path), connections and bound parameter values.

    Attributes
    ----------
    parameters : dict
        Unit -> {variable: value} of the ``ParameterBindings`` that apply to it, after
        precedence (SI as written; float, int, bool or str by the ``ssv`` type: an
        Enumeration by its item's name, a Binary as bytes).
    parameter_origins : dict
        Unit -> {variable: where its value was bound (file, element, parameter file)}.
    parameter_units : dict
        Unit -> {variable: the unit an ``ssv:Real`` gives} where one is given.
    unmatched : list of str
        Names of system-level bindings that matched no variable (each with its origin).
    interface : dict
        The top-level system's own connectors: name -> kind.
    files : list of Path
        Every file read (the .ssd, referenced .ssd, .ssp, .ssv and .ssm files, FMUs read
        for parameter sets inside them).
    declared_in : dict
        Unit -> (the .ssd file that declares its component, the position of that
        ``ssd:Component`` among the file's components in document order).
    start_time, stop_time : float or None
        The ``DefaultExperiment`` [s]; None where not given.
    """

    name: str
    components: dict[str, Path] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    source: Path | None = None
    parameters: dict[str, dict[str, object]] = field(default_factory=dict)
    parameter_origins: dict[str, dict[str, str]] = field(default_factory=dict)
    parameter_units: dict[str, dict[str, str]] = field(default_factory=dict)
    unmatched: list[str] = field(default_factory=list)
    interface: dict[str, str] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    declared_in: dict[str, tuple[Path, int]] = field(default_factory=dict)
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
        parameter_origins={n: dict(v) for n, v in desc.parameter_origins.items()},
        parameter_units={n: dict(v) for n, v in desc.parameter_units.items()},
        unmatched=list(desc.unmatched),
        interface=dict(desc.interface),
        files=list(desc.files),
        declared_in=dict(desc.declared_in),
    )


def system_file(path: Path) -> Path:
    """The ``.ssd`` of a system given as a file, a folder holding ``SystemStructure.ssd``,
    or an ``.ssp`` archive (its unpacked copy)."""
    path = Path(path)
    if path.is_dir():
        path = path / SYSTEM_FILE
    if not path.exists():
        raise ScenarioError(str(path), "", "no such system file")
    if path.suffix == ".ssp":
        path = unpacked_archive(path) / SYSTEM_FILE
    return path


def read_ssd(path: Path) -> SystemDescription:
    """Read an SSP 1.0 system (an ``.ssd``, a folder holding one, or an ``.ssp``).

    A system read before and unchanged since (none of the files it was read from) is not
    parsed again; every call returns a description of its own. Names of system-level
    bindings that match nothing give one warning.

    Raises
    ------
    ScenarioError
        Naming the file and the element for every problem found.
    """
    path = system_file(path)
    key = path.resolve()
    cached = _READ.get(key)
    if cached is not None:
        try:
            if all(_version(Path(version[0])) == version for version in cached[0]):
                return _copy(cached[1])
        except OSError:
            pass
    desc = _Reader().read(path)
    _READ[key] = (tuple(_version(f) for f in desc.files), desc)
    return _copy(desc)


def unpacked_archive(archive: Path) -> Path:
    """The folder an ``.ssp`` archive is unpacked into (the system, its FMUs and resources,
    with their relative paths), once per archive content: a folder named by its sha256
    under the system's temporary folder."""
    try:
        digest = hashlib.sha256(archive.read_bytes()).hexdigest()[:16]
        folder = UNPACKED_ROOT / f"{archive.stem}-{digest}"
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


#: an end of a connection: ("leaf", unit, variable) of an FMU component, or ("sys",
#: system prefix, connector) of a system's own connector ("" is the top-level system)
_Endpoint = tuple[str, str, str]


@dataclass
class _Scope:
    """One system as its bindings see it: its prefix in the flat names, its elements
    (name -> the flat unit name of a component, or the subsystem's scope) and its own
    connectors (name -> kind)."""

    prefix: str
    elements: dict[str, str | _Scope] = field(default_factory=dict)
    connectors: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class _Hop:
    """One ``ssd:Connection`` as written, between two endpoints."""

    start: _Endpoint
    end: _Endpoint
    transformation: Step | None
    suppress: bool
    file: Path
    origin: str


class _Reader:
    """One read of a system: the files read, the flat components, the connections as
    written (hops), connector units, bound values."""

    def __init__(self) -> None:
        self.files: list[Path] = []
        self.binding_reader = BindingReader(self.files)
        self.components: dict[str, Path] = {}
        self.declared_in: dict[str, tuple[Path, int]] = {}
        #: each ssd:Component read -> its position among its file's components
        self.component_index: dict[ET.Element, int] = {}
        self.hops: list[_Hop] = []
        self.out_hops: dict[_Endpoint, list[_Hop]] = {}
        self.endpoint_units: dict[_Endpoint, str] = {}
        self.units: dict[str, UnitDefinition] = {}
        self.values: dict[str, dict[str, BoundValue]] = {}
        self.unmatched: list[str] = []
        self.skipped: dict[Path, set[str]] = {}

    # ------------------------------------------------------------------ files

    def read(self, path: Path) -> SystemDescription:
        root, system = self._system_root(path, "")
        top = self._system(path, system, "", [path.resolve()])
        desc = SystemDescription(name=system.get("name", path.stem), source=path)
        desc.components = dict(self.components)
        desc.declared_in = dict(self.declared_in)
        desc.connections = self._flatten()
        for unit, values in self.values.items():
            desc.parameters[unit] = {v: b.value for v, b in values.items()}
            desc.parameter_origins[unit] = {v: b.origin for v, b in values.items()}
            units = {v: b.unit for v, b in values.items() if b.unit}
            if units:
                desc.parameter_units[unit] = units
        desc.unmatched = list(self.unmatched)
        desc.interface = dict(top.connectors)
        desc.files = list(dict.fromkeys(self.files))
        experiment = root.find("ssd:DefaultExperiment", _NS)
        if experiment is not None:
            for attribute in ("startTime", "stopTime"):
                text = experiment.get(attribute)
                if text is not None:
                    value = finite_number(path, f"DefaultExperiment {attribute}", text)
                    setattr(desc, "start_time" if attribute == "startTime" else "stop_time", value)
        for file, skipped in self.skipped.items():
            warnings.warn(
                f"{file}: annotations not understood, skipped: {', '.join(sorted(skipped))}",
                RuntimeWarning,
                stacklevel=4,
            )
        if self.unmatched:
            warnings.warn(
                f"{path}: bound values that match no variable of the system, ignored as SSP "
                f"1.0 says: {'; '.join(self.unmatched)}",
                RuntimeWarning,
                stacklevel=4,
            )
        return desc

    def _system_root(self, path: Path, where: str) -> tuple[ET.Element, ET.Element]:
        """The checked root of an .ssd and its System."""
        self.files.append(path)
        root = parse_xml(path)
        system = root.find("ssd:System", _NS)
        if root.tag != f"{{{SSD_NS}}}SystemStructureDescription" or system is None:
            raise ScenarioError(
                str(path), where, "not an SSP 1.0 SystemStructureDescription with a System"
            )
        for i, element in enumerate(root.iter(f"{{{SSD_NS}}}Component")):
            self.component_index[element] = i
        skipped = check_supported(path, root)
        if skipped:
            self.skipped.setdefault(path, set()).update(skipped)
        for name, unit in read_units(path, root.find("ssd:Units", _NS)).items():
            known = self.units.get(name)
            if known is not None and known != unit:
                raise ScenarioError(
                    str(path),
                    f"Units/Unit {name}",
                    f"defined as {unit} here and as {known} in another file of the system",
                )
            self.units[name] = unit
        return root, system

    # ------------------------------------------------------------------ systems

    def _system(
        self, path: Path, system: ET.Element, prefix: str, stack: list[Path], parent: str = ""
    ) -> _Scope:
        """Read one system (and, depth first, the systems in it) at ``prefix``; its
        bindings are applied after those of its elements (the higher level wins).
        ``parent``: the label of the enclosing system in the same file."""
        scope = _Scope(prefix)
        label = f"{parent}System {system.get('name', '')}".rstrip()
        for connector in system.findall("ssd:Connectors/ssd:Connector", _NS):
            name = connector.get("name")
            if not name:
                raise ScenarioError(str(path), f"{label}/Connectors", "a Connector needs 'name'")
            scope.connectors[name] = connector.get("kind", "")
            self._connector_unit(("sys", prefix, name), connector)
        elements = system.find("ssd:Elements", _NS)
        for element in [] if elements is None else list(elements):
            kind = local_name(element)
            if kind not in ("Component", "System"):
                continue  # refused or read past by check_supported
            name = element.get("name")
            where = f"{label}/{kind} {name or ''}".rstrip()
            if not name:
                raise ScenarioError(str(path), where, "needs 'name'")
            if name in scope.elements:
                raise ScenarioError(str(path), where, "duplicate element name")
            if kind == "System":
                scope.elements[name] = self._system(
                    path, element, f"{prefix}{name}.", stack, f"{label}/"
                )
            else:
                scope.elements[name] = self._component(path, element, prefix, where, stack)
        for i, connection in enumerate(system.findall("ssd:Connections/ssd:Connection", _NS)):
            self._hop(path, scope, connection, f"{label}/Connection[{i}]")
        self._bind_system(path, system, scope, label, None)
        return scope

    def _component(
        self, path: Path, component: ET.Element, prefix: str, where: str, stack: list[Path]
    ) -> str | _Scope:
        source = component.get("source")
        if not source:
            raise ScenarioError(str(path), where, "needs 'source'")
        name = component.get("name", "")
        kind = component.get("type", FMU_TYPE)
        if kind == FMU_TYPE:
            flat = prefix + name
            fmu = resolve_source(path, source, where)
            self.components[flat] = fmu
            self.declared_in[flat] = (path, self.component_index[component])
            for connector in component.findall("ssd:Connectors/ssd:Connector", _NS):
                self._connector_unit(("leaf", flat, connector.get("name", "")), connector)
            for bound in self.binding_reader.bindings(path, component, where, fmu):
                self._set(flat, bound.name, bound)
            return flat
        # another SSD or SSP: its top-level system in place of the component
        file = resolve_source(path, source, where)
        fragment = urllib.parse.urlparse(source).fragment
        if not file.exists():
            raise ScenarioError(str(path), where, f"no such system file: {file}")
        if kind == SSP_TYPE or file.suffix == ".ssp":
            self.files.append(file)
            file = unpacked_archive(file) / (fragment or SYSTEM_FILE)
        if file.resolve() in stack:
            raise ScenarioError(str(path), where, f"{file} includes itself")
        _, system = self._system_root(file, where)
        scope = self._system(file, system, f"{prefix}{name}.", [*stack, file.resolve()])
        # the component's own bindings: as if in the referenced top-level system, after its own
        self._bind_system(path, component, scope, where, None)
        return scope

    def _connector_unit(self, endpoint: _Endpoint, connector: ET.Element) -> None:
        for typed in connector:
            if local_name(typed) == "Real" and typed.get("unit"):
                self.endpoint_units[endpoint] = typed.get("unit")  # type: ignore[assignment]

    def _endpoint(
        self, path: Path, scope: _Scope, element: str | None, connector: str, where: str
    ) -> _Endpoint:
        if not element:
            if connector not in scope.connectors:
                raise ScenarioError(str(path), where, f"the system has no connector '{connector}'")
            return ("sys", scope.prefix, connector)
        target = scope.elements.get(element)
        if target is None:
            raise ScenarioError(str(path), where, f"unknown component '{element}'")
        if isinstance(target, str):
            return ("leaf", target, connector)
        if connector not in target.connectors:
            raise ScenarioError(
                str(path), where, f"system '{element}' has no connector '{connector}'"
            )
        return ("sys", target.prefix, connector)

    def _hop(self, path: Path, scope: _Scope, connection: ET.Element, where: str) -> None:
        keys = ("startElement", "startConnector", "endElement", "endConnector")
        start_element, start, end_element, end = (connection.get(k) for k in keys)
        if not start or not end:
            raise ScenarioError(str(path), where, "needs startConnector and endConnector")
        label = (
            f"Connection {start_element or '(system)'}.{start} -> {end_element or '(system)'}.{end}"
        )
        hop = _Hop(
            self._endpoint(path, scope, start_element, start, label),
            self._endpoint(path, scope, end_element, end, label),
            read_transformation(path, connection, label),
            connection.get("suppressUnitConversion", "false").strip() in ("true", "1"),
            path,
            label,
        )
        self.hops.append(hop)
        self.out_hops.setdefault(hop.start, []).append(hop)

    def _flatten(self) -> list[Connection]:
        """Every connection between two FMU variables, through any system connectors,
        with the unit conversions and transformations on its way."""
        flat: list[Connection] = []
        for hop in self.hops:
            if hop.start[0] == "leaf":
                unit = self.endpoint_units.get(hop.start)
                self._walk(hop.start, hop, unit, (), False, {hop.start}, flat)
        return flat

    def _walk(
        self,
        source: _Endpoint,
        hop: _Hop,
        unit: str | None,
        steps: tuple[Step, ...],
        suppressed: bool,
        seen: set[_Endpoint],
        out: list[Connection],
    ) -> None:
        end_unit = self.endpoint_units.get(hop.end)
        if not hop.suppress and unit and end_unit and unit != end_unit:
            conversion = unit_conversion(hop.file, hop.origin, self.units, unit, end_unit)
            if conversion is not None:
                steps = (*steps, conversion)
        if hop.transformation is not None:
            steps = (*steps, hop.transformation)
        suppressed = suppressed or hop.suppress
        unit = end_unit or unit
        if hop.end[0] == "leaf":
            out.append(
                Connection(
                    source[1],
                    source[2],
                    hop.end[1],
                    hop.end[2],
                    steps,
                    (self.endpoint_units.get(source), end_unit),
                    suppressed,
                    f"{hop.file}: {hop.origin}",
                )
            )
            return
        if hop.end in seen:
            raise ScenarioError(
                str(hop.file), hop.origin, "the connections through system connectors form a cycle"
            )
        for following in self.out_hops.get(hop.end, []):
            self._walk(source, following, unit, steps, suppressed, seen | {hop.end}, out)

    # ------------------------------------------------------------------ bindings

    def _set(self, unit: str, variable: str, bound: BoundValue) -> None:
        self.values.setdefault(unit, {})[variable] = bound

    def _bind_system(
        self, path: Path, element: ET.Element, scope: _Scope, where: str, fmu: Path | None
    ) -> None:
        """Apply the bindings of a system (or of a component referencing one) in ``scope``."""
        for bound in self.binding_reader.bindings(path, element, where, fmu):
            targets = self._resolve(path, scope, bound)
            if not targets:
                self.unmatched.append(f"{bound.name} ({bound.origin})")
            for unit, variable in targets:
                self._set(unit, variable, bound)

    def _resolve(self, path: Path, scope: _Scope, bound: BoundValue) -> list[tuple[str, str]]:
        """The (unit, variable) pairs a system-level name binds: ``element.variable``, a
        subsystem's names behind its name and a dot, or a connector of the system (the
        inputs and parameters it feeds)."""
        name = bound.name
        if name in scope.connectors:
            kind = scope.connectors[name]
            if kind not in _BINDABLE_KINDS:
                raise ScenarioError(
                    str(path),
                    bound.origin,
                    f"'{name}' is a connector of kind {kind!r}: only input, parameter and "
                    "inout connectors take a bound value",
                )
            return self._fed(("sys", scope.prefix, name), set())
        for element in sorted(scope.elements, key=len, reverse=True):
            if name.startswith(element + ".") and len(name) > len(element) + 1:
                rest = name[len(element) + 1 :]
                target = scope.elements[element]
                if isinstance(target, str):
                    return [(target, rest)]
                return self._resolve(path, target, dataclasses.replace(bound, name=rest))
        return []

    def _fed(self, endpoint: _Endpoint, seen: set[_Endpoint]) -> list[tuple[str, str]]:
        """The FMU variables a system connector feeds (through further connectors)."""
        fed = []
        for hop in self.out_hops.get(endpoint, []):
            if hop.end[0] == "leaf":
                fed.append((hop.end[1], hop.end[2]))
            elif hop.end not in seen:
                fed += self._fed(hop.end, seen | {endpoint})
        return fed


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
    "System": {"Connectors", "Elements", "Connections", "ParameterBindings"},
    "Elements": {"Component", "System"},
    "Component": {"Connectors", "ParameterBindings"},
    "Connectors": {"Connector"},
    "Connector": _CONNECTOR_TYPES,
    "Connections": {"Connection"},
    "Connection": set(TRANSFORMATIONS),
    "LinearTransformation": set(),
    "BooleanMappingTransformation": {"MapEntry"},
    "IntegerMappingTransformation": {"MapEntry"},
    "EnumerationMappingTransformation": {"MapEntry"},
    "MapEntry": set(),
    "DefaultExperiment": set(),
}
#: why an element kitecosim does not run is refused
_REFUSED = {
    "SignalDictionaries": "signal dictionaries are not supported",
    "SignalDictionaryReference": "signal dictionaries are not supported",
}


def check_supported(path: Path, root: ET.Element) -> set[str]:
    """Refuse, naming the element and ``path``, what a run of the system could not honour;
    return the types of the annotations found (to be skipped with a warning)."""
    skipped: set[str] = set()

    def walk(element: ET.Element, where: str) -> None:
        name = local_name(element)
        for child in element:
            child_name = local_name(child)
            label = f"{where}/{child_name}" + (f" {child.get('name')}" if child.get("name") else "")
            if child_name == "Annotations":
                skipped.update(a.get("type", "?") for a in child)
                continue
            if child_name in _LAYOUT or name in ("Enumerations", "Units", "ParameterBindings"):
                continue  # layout; definitions; bindings (checked where they are read)
            if child_name in _REFUSED:
                raise ScenarioError(str(path), label, _REFUSED[child_name])
            if child_name not in _CHILDREN.get(name, set()) and name != "Connector":
                raise ScenarioError(str(path), label, "not an element kitecosim reads")
            if child_name == "Component":
                _check_component(path, child, label)
            walk(child, label)

    walk(root, "")
    return skipped


def _check_component(path: Path, component: ET.Element, where: str) -> None:
    kind = component.get("type", FMU_TYPE)
    if kind not in (FMU_TYPE, SSD_TYPE, SSP_TYPE):
        raise ScenarioError(
            str(path), where, f"type {kind!r}: only FMU, SSD and SSP components are supported"
        )
    if component.get("implementation", "CoSimulation") == "ModelExchange":
        raise ScenarioError(str(path), where, "implementation 'ModelExchange' is not supported")
    source = component.get("source", "")
    scheme = source.partition("://")[0] if "://" in source else ""
    if scheme and scheme != "file":
        raise ScenarioError(
            str(path), where, f"source {source!r}: a {scheme}:// source is not a file we can load"
        )


__all__ = [
    "Connection",
    "SSC_NS",
    "SSD_NS",
    "SSM_NS",
    "SSV_NS",
    "SystemDescription",
    "check_supported",
    "read_ssd",
    "system_file",
    "unpacked_archive",
]

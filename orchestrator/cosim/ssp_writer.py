"""A scenario as a system of FMUs, written as an SSP 1.0 ``SystemStructure.ssd``.

:func:`fmu_system` turns a scenario whose Python units are all
:class:`~orchestrator.cosim.function_unit.FunctionUnit` blocks into a
:class:`SystemSpec`: every component an FMU (a block by the FMU its caller names
for it), every connection of the system and of the scenario, and the values the
run would set bound to their components: each FMU parameter or input start value
that the scenario states or that differs from the FMU's declared start (read back
from the FMU instance the master set up, so a derived seed is the one the unit
got), and each block parameter that differs from its FMU's start.
:func:`write_system` copies the FMUs into a folder and writes the ``.ssd`` with
relative sources, so that the folder runs anywhere.

The text is the subset of SSP 1.0 that libcosim, Ecos and our own reader
(:mod:`orchestrator.cosim.ssp`) all read: the prefixes ``ssd``, ``ssc`` and ``ssv``
exactly (libcosim and Ecos match element names as text), one
``ssd:ParameterBinding`` per component with inline ``ssd:ParameterValues`` (all
named after the system, the parameter set Ecos is told to apply; libcosim applies
each component's first), a ``ssd:DefaultExperiment``, and reals written as the
shortest text that reads back to the same double. A component without connectors has no
``ssd:Connectors``, a system without connections no ``ssd:Connections`` (the XSD wants
one child at least in each).

What the file declares, and how:

* **Connector types.** Each scalar input and output of an FMU is a connector of the SSP
  type of its kind: ``ssc:Real`` (FMI 2 Real, FMI 3 Float32/Float64), ``ssc:Integer`` (FMI 2
  Integer, FMI 3 [U]Int8..64), ``ssc:Boolean``, ``ssc:String``. Enumerations, binaries and
  FMI 3 arrays get no connector (``ssc:Enumeration`` would need the system's
  ``ssd:Enumerations``, which we do not write; SSP 1.0 has no arrays): a tool reads their
  variables from the FMU.
* **Units.** A real connector whose FMU variable has a unit gets ``<ssc:Real
  unit="..."/>``, and the file an ``ssd:Units`` section with one ``ssc:Unit`` per unit the
  connectors use: its ``ssc:BaseUnit`` (the exponents of kg, m, s, A, K, mol, cd, rad, the
  factor and the offset) is the FMU's own ``UnitDefinitions`` entry. A unit the FMU uses
  but does not define with a ``BaseUnit`` is defined from SI when its name is a product
  or quotient of SI units (:func:`orchestrator.cosim.block_fmu.base_units`, the one table
  of SI names: ``"m/s"``, ``"N"``, ``"rad/s2"``, ``"1"`` ..., factor 1 and offset 0
  exactly). A unit that is neither is not written, and its connectors are written without
  a unit: the SSP schema says a connector's ``unit`` must name a unit of the file's
  ``Units`` (a rule its XSD cannot check, :mod:`orchestrator.cosim.ssp_schema` does), and
  without one the FMU variable's own unit applies. Two FMUs defining one unit name
  differently are a :class:`ScenarioError` naming both: a system has one definition per
  name. Bound values carry no unit: they are the FMU variables' own (SI for ours).
* **Values.** Reals, integers (xs:int, 32 bits), booleans and strings are ``ssv:Real``,
  ``ssv:Integer``, ``ssv:Boolean`` and ``ssv:String``; an FMU Enumeration's value is
  ``ssv:Enumeration`` with the name of its item (:class:`EnumerationItem`; a value that is
  none of the FMU's items is a :class:`ScenarioError`). A value the scenario states that
  SSP 1.0 cannot carry as written here (an array, a binary, an integer beyond 32 bits) is
  a :class:`ScenarioError`, never dropped.

Every file written validates against the SSP 1.0 XSDs
(:func:`orchestrator.cosim.ssp_schema.validate_ssd`, tested).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from orchestrator.cosim.block_fmu import base_units
from orchestrator.cosim.fmu import FmuUnit
from orchestrator.cosim.function_block import FunctionBlock
from orchestrator.cosim.function_unit import FunctionUnit
from orchestrator.cosim.master import Master
from orchestrator.cosim.physical_units import UnitDefinition
from orchestrator.cosim.scenario import Scenario
from orchestrator.cosim.ssp import SSC_NS, SSD_NS, SSV_NS, Connection
from orchestrator.cosim.units import Variable, integer_range
from orchestrator.errors import InvalidValueError, ScenarioError

__all__ = [
    "Component",
    "Connector",
    "EnumerationItem",
    "SystemSpec",
    "UnitDefinition",
    "fmu_system",
    "fmu_units",
    "si_unit",
    "ssd_text",
    "write_system",
]

SYSTEM_FILE = "SystemStructure.ssd"
#: the kind of an FMI variable (:attr:`Variable.kind`) -> its ``ssc`` connector and
#: ``ssv`` value element (an Enumeration, of kind integer, is told apart by its type)
_SSP_TYPES = {"real": "Real", "integer": "Integer", "boolean": "Boolean", "string": "String"}
#: the range of ``xs:int``, the type of ``ssv:Integer``'s value
_XS_INT = integer_range("Int32")


@dataclass(frozen=True)
class EnumerationItem:
    """A bound value of an FMU Enumeration: its item ``name`` (what ``ssv:Enumeration``
    carries) and that item's ``value``."""

    name: str
    value: int

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Connector:
    """One connector of a component: an FMU input or output.

    ``unit``: the FMU variable's unit (a real connector's ``ssc:Real unit``), ``""`` for
    none; it must be one of the system's :attr:`SystemSpec.units`.
    """

    name: str
    kind: str  # "input" or "output"
    type: str = "Real"
    unit: str = ""


@dataclass
class Component:
    """One component: an FMU, its connectors and the values bound to it (SI)."""

    name: str
    fmu: Path
    connectors: list[Connector] = field(default_factory=list)
    parameters: dict[str, object] = field(default_factory=dict)


@dataclass
class SystemSpec:
    """What a ``SystemStructure.ssd`` holds.

    Attributes
    ----------
    name : str
        The system's name (also the name of every component's parameter set).
    components, connections
        In the order written.
    start_time, stop_time : float
        The DefaultExperiment [s]; ``stop_time`` None writes none.
    description : str
        A comment at the top of the file (plain text, lines kept).
    units : dict
        Unit name -> :class:`UnitDefinition`, the ``ssd:Units`` (in the order written):
        every unit of a connector, and no other.
    """

    name: str
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float | None = None
    description: str = ""
    units: dict[str, UnitDefinition] = field(default_factory=dict)


def _value_text(value: object) -> tuple[str, str]:
    """(ssv type, value text) of a bound value."""
    if isinstance(value, EnumerationItem):
        return "Enumeration", value.name
    if isinstance(value, bool | np.bool_):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int | np.integer):
        number = int(value)
        if not _XS_INT[0] <= number <= _XS_INT[1]:
            raise ValueError(f"{number} is beyond ssv:Integer's 32 bits: it cannot be bound")
        return "Integer", str(number)
    if isinstance(value, float | np.floating):
        number = float(value)
        if not np.isfinite(number):
            raise ValueError(f"{number!r} cannot be bound in an SSP file")
        return "Real", repr(number)  # the shortest text that reads back to the same double
    if isinstance(value, str):
        return "String", value
    raise TypeError(f"{type(value).__name__} {value!r} cannot be bound in an SSP file")


def _source(fmu: Path, folder: Path) -> str:
    """The component's ``source``: the FMU relative to the ``.ssd``'s folder (``/``)."""
    return Path(os.path.relpath(Path(fmu).resolve(), Path(folder).resolve())).as_posix()


def _connector_element(component: str, connector: Connector, units: dict) -> str:
    """``<ssc:Real unit="..."/>`` and the like; ValueError for a unit ``units`` lacks."""
    if not connector.unit:
        return f"<ssc:{connector.type}/>"
    if connector.type != "Real":
        raise ValueError(f"connector {component}.{connector.name}: only a Real has a unit")
    if connector.unit not in units:
        raise ValueError(
            f"connector {component}.{connector.name}: unit {connector.unit!r} is not among "
            "the system's units"
        )
    return f"<ssc:Real unit={quoteattr(connector.unit)}/>"


def ssd_text(spec: SystemSpec, folder: Path) -> str:
    """The ``.ssd`` of ``spec`` for a file in ``folder`` (sources relative to it).

    Raises
    ------
    ValueError, TypeError
        For a value that cannot be bound, a connector unit that ``spec.units`` lacks.
    """
    q = quoteattr
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    if spec.description:
        body = "\n     ".join(spec.description.replace("--", "- -").splitlines())
        lines.append(f"<!-- {body} -->")
    lines += [
        f'<ssd:SystemStructureDescription version="1.0" name={q(spec.name)}',
        f'    xmlns:ssd="{SSD_NS}"',
        f'    xmlns:ssc="{SSC_NS}"',
        f'    xmlns:ssv="{SSV_NS}">',
        f"  <ssd:System name={q(spec.name)}>",
        "    <ssd:Elements>",
    ]
    for comp in spec.components:
        lines.append(
            f"      <ssd:Component name={q(comp.name)} source={q(_source(comp.fmu, folder))}"
            ' type="application/x-fmu-sharedlibrary">'
        )
        if comp.connectors:  # the XSD wants at least one Connector in Connectors
            lines.append("        <ssd:Connectors>")
            for c in comp.connectors:
                lines.append(
                    f"          <ssd:Connector name={q(c.name)} kind={q(c.kind)}>"
                    f"{_connector_element(comp.name, c, spec.units)}</ssd:Connector>"
                )
            lines.append("        </ssd:Connectors>")
        if comp.parameters:
            lines += [
                "        <ssd:ParameterBindings>",
                "          <ssd:ParameterBinding>",
                "            <ssd:ParameterValues>",
                f'              <ssv:ParameterSet version="1.0" name={q(spec.name)}>',
                "                <ssv:Parameters>",
            ]
            for name, value in comp.parameters.items():
                kind, text = _value_text(value)
                lines.append(
                    f"                  <ssv:Parameter name={q(name)}>"
                    f"<ssv:{kind} value={q(text)}/></ssv:Parameter>"
                )
            lines += [
                "                </ssv:Parameters>",
                "              </ssv:ParameterSet>",
                "            </ssd:ParameterValues>",
                "          </ssd:ParameterBinding>",
                "        </ssd:ParameterBindings>",
            ]
        lines.append("      </ssd:Component>")
    lines.append("    </ssd:Elements>")
    if spec.connections:  # the XSD wants at least one Connection in Connections
        lines.append("    <ssd:Connections>")
        for c in spec.connections:
            lines.append(
                f"      <ssd:Connection startElement={q(c.source_unit)}"
                f" startConnector={q(c.source_var)} endElement={q(c.target_unit)}"
                f" endConnector={q(c.target_var)}/>"
            )
        lines.append("    </ssd:Connections>")
    lines.append("  </ssd:System>")
    if spec.units:  # after the System, before the DefaultExperiment (the XSD's order)
        lines.append("  <ssd:Units>")
        for name, definition in spec.units.items():
            base = "".join(f" {k}={q(v)}" for k, v in definition.attributes().items())
            lines.append(f"    <ssc:Unit name={q(name)}><ssc:BaseUnit{base}/></ssc:Unit>")
        lines.append("  </ssd:Units>")
    stop = "" if spec.stop_time is None else f" stopTime={q(repr(float(spec.stop_time)))}"
    lines.append(f"  <ssd:DefaultExperiment startTime={q(repr(float(spec.start_time)))}{stop}/>")
    lines.append("</ssd:SystemStructureDescription>")
    return "\n".join(lines) + "\n"


def write_system(spec: SystemSpec, out_dir: Path, fmu_folder: str = "fmus") -> Path:
    """Copy every component's FMU into ``out_dir/fmu_folder`` and write the ``.ssd``.

    An FMU used by several components is copied once; two different FMUs of the same
    file name get distinct names. Returns the written ``SystemStructure.ssd``.
    """
    out_dir = Path(out_dir)
    (out_dir / fmu_folder).mkdir(parents=True, exist_ok=True)
    copied: dict[Path, Path] = {}
    components = []
    for comp in spec.components:
        source = Path(comp.fmu).resolve()
        target = copied.get(source)
        if target is None:
            target = out_dir / fmu_folder / source.name
            n = 2
            while target in copied.values():
                target = out_dir / fmu_folder / f"{source.stem}-{n}{source.suffix}"
                n += 1
            if target.resolve() != source:
                shutil.copyfile(source, target)
            copied[source] = target
        components.append(Component(comp.name, target, comp.connectors, comp.parameters))
    relocated = SystemSpec(
        spec.name,
        components,
        spec.connections,
        spec.start_time,
        spec.stop_time,
        spec.description,
        spec.units,
    )
    path = out_dir / SYSTEM_FILE
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(ssd_text(relocated, out_dir), encoding="utf-8")
    tmp.replace(path)
    return path


def si_unit(name: str) -> UnitDefinition | None:
    """The definition of a unit named by SI units alone (``"m/s"``, ``"N.m"``, ``"1"``:
    :func:`~orchestrator.cosim.block_fmu.base_units`; factor 1, offset 0), None for a name
    that is not (``"deg"``, ``"km/h"``, ``"bar"``)."""
    try:
        return UnitDefinition(**base_units(name))
    except InvalidValueError:
        return None


def fmu_units(model_description: object, used: Iterable[str]) -> dict[str, UnitDefinition]:
    """The definitions of the units ``used`` by an FMU (fmpy's model description): its own
    ``UnitDefinitions`` entry with a ``BaseUnit``, else :func:`si_unit`; a unit that is
    neither is left out."""
    declared = {
        u.name: UnitDefinition.of(u.baseUnit)
        for u in model_description.unitDefinitions  # type: ignore[attr-defined]
        if u.baseUnit is not None
    }
    out: dict[str, UnitDefinition] = {}
    for name in used:
        definition = declared.get(name) or si_unit(name)
        if definition is not None:
            out[name] = definition
    return out


def _declared_start(var: Variable) -> object:
    """A variable's declared start value as a Python value (None when undeclared)."""
    text = var.start
    if text is None:
        return None
    if var.kind == "real":
        return float(text)  # type: ignore[arg-type]
    if var.kind == "integer":
        return int(text)  # type: ignore[call-overload]
    if var.kind == "boolean":
        return str(text).strip() in ("true", "1")
    return str(text)


def _ssp_type(var: Variable) -> str | None:
    """The ``ssc`` connector type of a scalar variable, None for none (see the module
    docstring: enumerations, binaries, arrays and their elements)."""
    if var.shape or var.element_of is not None or var.type == "Enumeration":
        return None
    return _SSP_TYPES.get(var.kind)


def _connectors(variables: Iterable[Variable]) -> list[Connector]:
    """Every input and output of an FMU that SSP types, in the order of its model
    description, a real one with the variable's unit."""
    connectors = []
    for v in variables:
        kind = _ssp_type(v)
        if v.causality in ("input", "output") and kind is not None:
            connectors.append(
                Connector(v.name, v.causality, kind, v.unit if kind == "Real" else "")
            )
    return connectors


def _bound_value(file: str, key: str, var: Variable, value: object) -> object:
    """``value`` of ``var`` as :func:`ssd_text` binds it; ScenarioError naming ``key`` for
    one SSP 1.0 cannot carry."""
    if var.type == "Enumeration":
        items = dict((number, name) for name, number in var.items)
        if value not in items:
            listed = ", ".join(f"{name} = {number}" for name, number in var.items) or "none"
            raise ScenarioError(
                file, key, f"{value!r} is none of the items of its Enumeration ({listed})"
            )
        return EnumerationItem(items[value], int(value))  # type: ignore[call-overload]
    if var.shape:
        raise ScenarioError(file, key, f"an array of {var.type}: SSP 1.0 binds scalars only")
    if var.kind not in _SSP_TYPES:
        raise ScenarioError(file, key, f"a {var.type} value cannot be bound in an SSP 1.0 file")
    try:
        _value_text(value)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(file, key, str(exc)) from None
    return value


def _fmu_values(scenario: Scenario, name: str, unit: FmuUnit, seeded: bool) -> dict[str, object]:
    """The values an FMU of the master holds that the scenario states or that differ from
    the declared starts (read in initialisation mode: what the unit got)."""
    override = scenario.units.get(name)
    stated = set()
    for key in override.parameters if override else ():
        stated.add(key if key in unit.interface.variables else key.removesuffix("_deg"))
    if seeded:
        stated.add("seed")
    unit.enter_initialization(scenario.run.start_time)
    values: dict[str, object] = {}
    for var in unit.interface.variables.values():
        if var.causality not in ("parameter", "input") or var.element_of is not None:
            continue  # an array's elements are bound with it
        key = f"units.{name}.parameters.{var.name}"
        if var.shape or var.kind not in _SSP_TYPES:
            if var.name in stated:  # refused by _bound_value; not read (nothing to compare)
                _bound_value(scenario.file, key, var, None)
            continue
        value = unit.get_value(var.name)
        if var.name in stated or value != _declared_start(var):
            if var.kind == "string" and os.path.isabs(str(value)):
                raise ScenarioError(
                    scenario.file,
                    key,
                    f"names a file ({value}): an exported system cannot carry it",
                )
            values[var.name] = _bound_value(scenario.file, key, var, value)
    return values


def _block_component(
    scenario: Scenario, name: str, unit: FunctionUnit, fmu: Path
) -> tuple[list[Connector], dict[str, object], object]:
    """Connectors, bound parameters and model description of a block's FMU: the block
    parameters of the configured unit that differ from the FMU's starts."""
    block = unit.block
    key = f"python_units.{name}"
    for i, table in enumerate(block.tables):
        if not np.array_equal(unit.tables[i], np.asarray(table.values, dtype=np.float64)):
            raise ScenarioError(
                scenario.file,
                key,
                f"table '{table.name}' differs from the block's own, which {fmu.name} carries"
                f" as its resource {table.resource}: an exported system cannot change it",
            )
    instance = FmuUnit(name, fmu)
    try:
        variables = instance.interface.variables
        model_description = instance.model_description
    finally:
        instance.close()
    for signal, causality in (
        *((s, "input") for s in block.inputs),
        *((s, "output") for s in block.outputs),
        *((p, "parameter") for p in block.parameter_names),
    ):
        var = variables.get(signal)
        if var is None or var.causality != causality:
            raise ScenarioError(
                scenario.file,
                key,
                f"{fmu} has no {causality} '{signal}' of block {block.identifier}",
            )
    values: dict[str, object] = {}
    for parameter, value in zip(block.parameter_names, unit.p, strict=True):
        if float(value) != _declared_start(variables[parameter]):
            values[parameter] = float(value)
    return _connectors(variables.values()), values, model_description


def _add_units(
    scenario: Scenario,
    spec: SystemSpec,
    origins: dict[str, Path],
    component: Component,
    model_description: object,
) -> None:
    """Add the definitions of ``component``'s connector units to ``spec.units`` (its
    connectors of a unit without one lose their unit); ScenarioError for a unit that an
    FMU of ``origins`` (unit -> the FMU that defined it first) defines differently."""
    definitions = fmu_units(model_description, (c.unit for c in component.connectors if c.unit))
    component.connectors = [
        c if not c.unit or c.unit in definitions else Connector(c.name, c.kind, c.type)
        for c in component.connectors
    ]
    for unit, definition in definitions.items():
        known = spec.units.get(unit)
        if known is None:
            spec.units[unit] = definition
            origins[unit] = Path(component.fmu)
        elif known != definition:
            raise ScenarioError(
                scenario.file,
                f"unit {unit}",
                f"{origins[unit]} defines it as {known}, {component.fmu} (component "
                f"{component.name}) as {definition}: a system has one definition per unit",
            )


def fmu_system(
    scenario: Scenario,
    block_fmu: Callable[[FunctionBlock], Path],
    stop_time: float | None = None,
    description: str = "",
) -> SystemSpec:
    """The scenario as a system of FMUs (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        A checked scenario. Its units are built as a run would build them (the
        master's assembly: parameters, derived seeds, connections), not run.
    block_fmu : callable
        The FMU of a block (:class:`FunctionBlock` -> ``.fmu`` path).
    stop_time : float, optional
        The DefaultExperiment's stop time [s] (default: the scenario's).
    description : str
        The comment of the file.

    Raises
    ------
    ScenarioError
        For a Python unit that is not a :class:`FunctionUnit`, a block whose FMU lacks
        one of its variables or whose table differs from the FMU's, a bound String
        that names a file, a bound value SSP 1.0 cannot carry (an Enumeration value that
        is none of its items, an array, a binary, an integer beyond 32 bits), a unit two
        FMUs define differently.
    """
    spec = SystemSpec(
        scenario.name,
        start_time=scenario.run.start_time,
        stop_time=scenario.run.stop_time if stop_time is None else stop_time,
        description=description,
    )
    origins: dict[str, Path] = {}
    with Master(scenario) as master:
        for name, unit in master.units.items():
            if isinstance(unit, FmuUnit):
                values = _fmu_values(scenario, name, unit, name in master.seeds)
                connectors = _connectors(unit.interface.variables.values())
                component = Component(name, unit.path, connectors, values)
                model_description = unit.model_description
            elif isinstance(unit, FunctionUnit):
                fmu = Path(block_fmu(unit.block))
                connectors, values, model_description = _block_component(scenario, name, unit, fmu)
                component = Component(name, fmu, connectors, values)
            else:
                raise ScenarioError(
                    scenario.file,
                    f"python_units.{name}",
                    f"{type(unit).__name__} has no FMU (only FunctionUnit blocks do)",
                )
            _add_units(scenario, spec, origins, component, model_description)
            spec.components.append(component)
        spec.connections = list(master.connections)
    return spec

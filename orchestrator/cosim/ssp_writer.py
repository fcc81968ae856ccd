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
shortest text that reads back to the same double.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from orchestrator.cosim.fmu import FmuUnit
from orchestrator.cosim.function_block import FunctionBlock
from orchestrator.cosim.function_unit import FunctionUnit
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import Scenario
from orchestrator.cosim.ssp import SSC_NS, SSD_NS, SSV_NS, Connection
from orchestrator.cosim.units import Variable
from orchestrator.errors import ScenarioError

__all__ = ["Component", "Connector", "SystemSpec", "fmu_system", "ssd_text", "write_system"]

SYSTEM_FILE = "SystemStructure.ssd"
#: FMI types -> the ``ssc``/``ssv`` element of a connector or a value
_TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass(frozen=True)
class Connector:
    """One connector of a component: an FMU input or output."""

    name: str
    kind: str  # "input" or "output"
    type: str = "Real"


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
    """

    name: str
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float | None = None
    description: str = ""


def _value_text(value: object) -> tuple[str, str]:
    """(ssv type, value text) of a bound value."""
    if isinstance(value, bool | np.bool_):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int | np.integer):
        return "Integer", str(int(value))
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


def ssd_text(spec: SystemSpec, folder: Path) -> str:
    """The ``.ssd`` of ``spec`` for a file in ``folder`` (sources relative to it)."""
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
        lines.append("        <ssd:Connectors>")
        for c in comp.connectors:
            lines.append(
                f"          <ssd:Connector name={q(c.name)} kind={q(c.kind)}>"
                f"<ssc:{c.type}/></ssd:Connector>"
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
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for c in spec.connections:
        lines.append(
            f"      <ssd:Connection startElement={q(c.source_unit)}"
            f" startConnector={q(c.source_var)} endElement={q(c.target_unit)}"
            f" endConnector={q(c.target_var)}/>"
        )
    lines += ["    </ssd:Connections>", "  </ssd:System>"]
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
    )
    path = out_dir / SYSTEM_FILE
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(ssd_text(relocated, out_dir), encoding="utf-8")
    tmp.replace(path)
    return path


def _declared_start(var: Variable) -> object:
    """A variable's declared start value as a Python value (None when undeclared)."""
    text = var.start
    if text is None:
        return None
    if var.type == "Real":
        return float(text)  # type: ignore[arg-type]
    if var.type == "Integer":
        return int(text)  # type: ignore[call-overload]
    if var.type == "Boolean":
        return str(text).strip() in ("true", "1")
    return str(text)


def _connectors(variables: Iterable[Variable]) -> list[Connector]:
    """Every input and output of an FMU, in the order of its model description."""
    return [
        Connector(v.name, v.causality, v.type)
        for v in variables
        if v.causality in ("input", "output") and v.type in _TYPES
    ]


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
        if var.causality not in ("parameter", "input") or var.type not in _TYPES:
            continue
        value = unit.get_value(var.name)
        if var.name in stated or value != _declared_start(var):
            if var.type == "String" and os.path.isabs(str(value)):
                raise ScenarioError(
                    scenario.file,
                    f"units.{name}.parameters.{var.name}",
                    f"names a file ({value}): an exported system cannot carry it",
                )
            values[var.name] = value
    return values


def _block_component(
    scenario: Scenario, name: str, unit: FunctionUnit, fmu: Path
) -> tuple[list[Connector], dict[str, object]]:
    """Connectors and bound parameters of a block's FMU: the block parameters of the
    configured unit that differ from the FMU's starts."""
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
    return _connectors(variables.values()), values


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
        that names a file.
    """
    spec = SystemSpec(
        scenario.name,
        start_time=scenario.run.start_time,
        stop_time=scenario.run.stop_time if stop_time is None else stop_time,
        description=description,
    )
    with Master(scenario) as master:
        for name, unit in master.units.items():
            if isinstance(unit, FmuUnit):
                values = _fmu_values(scenario, name, unit, name in master.seeds)
                connectors = _connectors(unit.interface.variables.values())
                spec.components.append(Component(name, unit.path, connectors, values))
            elif isinstance(unit, FunctionUnit):
                fmu = Path(block_fmu(unit.block))
                connectors, values = _block_component(scenario, name, unit, fmu)
                spec.components.append(Component(name, fmu, connectors, values))
            else:
                raise ScenarioError(
                    scenario.file,
                    f"python_units.{name}",
                    f"{type(unit).__name__} has no FMU (only FunctionUnit blocks do)",
                )
        spec.connections = list(master.connections)
    return spec

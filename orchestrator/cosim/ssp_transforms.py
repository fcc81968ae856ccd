"""What an SSP 1.0 connection or parameter mapping does to a value on its way.

Two kinds of step, applied in this order on each connection of a system
(:class:`~orchestrator.cosim.ssp.Connection`):

- a **unit conversion** between the units the two connectors declare, from the
  ``ssd:Units`` definitions of the file (``ssc:Unit`` with its ``ssc:BaseUnit``: the
  exponents of the SI base units kg, m, s, A, K, mol, cd and rad, a factor and an
  offset). As in FMI, a value ``x`` in a unit is ``factor * x + offset`` in the SI base
  unit, so ``x`` in unit A is ``(f_A * x + o_A - o_B) / f_B`` in unit B. Units of
  different exponents do not convert (refused naming both);
- a **transformation** of SSP's ``ssc:GTransformationChoice``:
  ``ssc:LinearTransformation`` (``factor * x + offset``, after any unit conversion, as
  the standard says), ``ssc:BooleanMappingTransformation``,
  ``ssc:IntegerMappingTransformation`` and ``ssc:EnumerationMappingTransformation``
  (tables of ``ssc:MapEntry source -> target``; a value the table does not list passes
  unchanged).

The steps work on the master's float64 signal value of a connection (an Integer,
Enumeration or Boolean signal is its integer or 0/1 as a double). An Enumeration
mapping names items; :func:`resolve_steps` turns it into an integer table once the two
variables' items are known.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from orchestrator.cosim.physical_units import BASE_UNITS, UnitDefinition
from orchestrator.cosim.ssp_xml import SSC_NS, finite_number, local_name
from orchestrator.cosim.units import XML_BOOLEANS, Variable
from orchestrator.errors import ScenarioError

#: the transformations of ``ssc:GTransformationChoice``
TRANSFORMATIONS = frozenset(
    {
        "LinearTransformation",
        "BooleanMappingTransformation",
        "IntegerMappingTransformation",
        "EnumerationMappingTransformation",
    }
)


@dataclass(frozen=True)
class UnitConversion:
    """A value in unit ``source_name`` into unit ``target_name`` (the same exponents)."""

    source_name: str
    target_name: str
    source: UnitDefinition
    target: UnitDefinition

    def apply(self, value: float) -> float:
        """``value`` [source unit] in the target unit."""
        source, target = self.source, self.target
        return (source.factor * value + source.offset - target.offset) / target.factor

    def __str__(self) -> str:
        return f"unit conversion {self.source_name} -> {self.target_name}"


@dataclass(frozen=True)
class LinearTransformation:
    """``ssc:LinearTransformation``: ``factor * value + offset``."""

    factor: float = 1.0
    offset: float = 0.0

    def apply(self, value: float) -> float:
        """The transformed value."""
        return value * self.factor + self.offset

    def __str__(self) -> str:
        return f"LinearTransformation factor={self.factor!r} offset={self.offset!r}"


@dataclass(frozen=True)
class MappingTransformation:
    """A Boolean, Integer or Enumeration mapping: ``entries`` of (source, target) values
    (bools, ints, or item names until :func:`resolve_steps`); others pass unchanged."""

    kind: str  # "Boolean", "Integer" or "Enumeration"
    entries: tuple[tuple[object, object], ...]

    def apply(self, value: object) -> object:
        """The mapped value: ``value`` of a parameter (bool, int, item name) or of a
        signal (a float holding one)."""
        if isinstance(value, float):
            key: object = bool(value) if self.kind == "Boolean" else int(value)
            for source, target in self.entries:
                if source == key:
                    return float(target)  # type: ignore[arg-type]
            return value
        for source, target in self.entries:
            if source == value and type(source) is type(value):
                return target
        return value

    def __str__(self) -> str:
        table = ", ".join(f"{s}->{t}" for s, t in self.entries)
        return f"{self.kind}MappingTransformation {table}"


Step = UnitConversion | LinearTransformation | MappingTransformation


def _attribute_number(
    path: Path, where: str, element: ET.Element, name: str, default: float
) -> float:
    text = element.get(name)
    return default if text is None else finite_number(path, f"{where} {name}", text)


def read_units(path: Path, units: ET.Element | None) -> dict[str, UnitDefinition]:
    """The ``ssc:Unit`` definitions of an ``ssd:Units`` (or ``ssv:Units``) element."""
    found: dict[str, UnitDefinition] = {}
    if units is None:
        return found
    for unit in units:
        if local_name(unit) != "Unit":
            continue
        name = unit.get("name")
        where = f"Units/Unit {name}"
        if not name:
            raise ScenarioError(str(path), "Units/Unit", "needs 'name'")
        base = unit.find(f"{{{SSC_NS}}}BaseUnit")
        if base is None:
            raise ScenarioError(str(path), where, "needs an ssc:BaseUnit")
        exponents = []
        for symbol in BASE_UNITS:
            text = base.get(symbol, "0")
            try:
                exponents.append(int(text))
            except ValueError:
                raise ScenarioError(
                    str(path), f"{where} BaseUnit {symbol}", f"not an integer exponent: {text!r}"
                ) from None
        factor = _attribute_number(path, f"{where} BaseUnit", base, "factor", 1.0)
        if factor == 0.0:
            raise ScenarioError(str(path), f"{where} BaseUnit factor", "must not be 0")
        offset = _attribute_number(path, f"{where} BaseUnit", base, "offset", 0.0)
        found[name] = UnitDefinition(
            *exponents, factor=factor, offset=offset  # type: ignore[arg-type]
        )
    return found


def unit_conversion(
    path: Path, where: str, units: dict[str, UnitDefinition], start: str, end: str
) -> UnitConversion | None:
    """The conversion of a value in unit ``start`` into unit ``end`` (None when none is
    needed: the same unit, or two names of one definition).

    Raises
    ------
    ScenarioError
        A unit the file's ``ssd:Units`` does not define, or units of different dimensions.
    """
    if start == end:
        return None
    for name in (start, end):
        if name not in units:
            raise ScenarioError(
                str(path),
                where,
                f"unit '{name}' is not defined in the file's ssd:Units: no conversion from "
                f'{start} to {end} (define it, or set suppressUnitConversion="true")',
            )
    source, target = units[start], units[end]
    if source.exponents != target.exponents:
        raise ScenarioError(
            str(path),
            where,
            f"{start} ({source}) and {end} ({target}) are not of the "
            "same dimension: no unit conversion",
        )
    if (source.factor, source.offset) == (target.factor, target.offset):
        return None
    return UnitConversion(start, end, source, target)


def _map_value(path: Path, where: str, kind: str, text: str | None) -> object:
    if text is None:
        raise ScenarioError(str(path), where, "MapEntry needs 'source' and 'target'")
    if kind == "Boolean":
        if text.strip() not in XML_BOOLEANS:
            raise ScenarioError(str(path), where, f"not a boolean: {text!r}")
        return XML_BOOLEANS[text.strip()]
    if kind == "Integer":
        try:
            return int(text)
        except ValueError:
            raise ScenarioError(str(path), where, f"not an integer: {text!r}") from None
    return text


def read_transformation(path: Path, element: ET.Element, where: str) -> Step | None:
    """The transformation a ``ssd:Connection`` or ``ssm:MappingEntry`` holds, if any."""
    found = [child for child in element if local_name(child) in TRANSFORMATIONS]
    if not found:
        return None
    if len(found) > 1:
        raise ScenarioError(str(path), where, "more than one transformation")
    transformation = found[0]
    name = local_name(transformation)
    label = f"{where}/{name}"
    if name == "LinearTransformation":
        return LinearTransformation(
            _attribute_number(path, label, transformation, "factor", 1.0),
            _attribute_number(path, label, transformation, "offset", 0.0),
        )
    kind = name.removesuffix("MappingTransformation")
    entries = []
    for i, entry in enumerate(transformation):
        if local_name(entry) != "MapEntry":
            continue
        entry_where = f"{label}/MapEntry[{i}]"
        source = _map_value(path, entry_where, kind, entry.get("source"))
        target = _map_value(path, entry_where, kind, entry.get("target"))
        if any(source == s for s, _ in entries):
            raise ScenarioError(str(path), entry_where, f"source {source!r} is mapped twice")
        entries.append((source, target))
    if not entries:
        raise ScenarioError(str(path), label, "needs at least one MapEntry")
    return MappingTransformation(kind, tuple(entries))


def resolve_steps(
    steps: tuple[Step, ...], source: Variable, target: Variable
) -> tuple[tuple[Step, ...], str | None]:
    """The steps of a connection ``source -> target`` checked against the two variables'
    types (and an Enumeration mapping's item names turned into values), or why they do not
    apply: (steps, None) or ((), reason)."""
    resolved: list[Step] = []
    for step in steps:
        if isinstance(step, UnitConversion | LinearTransformation):
            if target.kind != "real" or source.kind not in ("real", "integer"):
                return (), f"{step} needs a Real target (not {source.type} -> {target.type})"
            resolved.append(step)
            continue
        kinds = {"Boolean": ("boolean",), "Integer": ("integer",), "Enumeration": ("integer",)}
        if source.kind not in kinds[step.kind] or target.kind not in kinds[step.kind]:
            return (), f"{step.kind}MappingTransformation does not apply to {source.type} -> " + (
                target.type
            )
        if step.kind == "Enumeration":
            if source.type != "Enumeration" or target.type != "Enumeration":
                return (), "EnumerationMappingTransformation needs Enumerations at both ends " + (
                    f"(not {source.type} -> {target.type})"
                )
            source_items, target_items = dict(source.items), dict(target.items)
            entries = []
            for source_name, target_name in step.entries:
                if source_name not in source_items:
                    return (), f"'{source_name}' is no item of {source.name}'s Enumeration"
                if target_name not in target_items:
                    return (), f"'{target_name}' is no item of {target.name}'s Enumeration"
                entries.append((source_items[source_name], target_items[target_name]))
            step = MappingTransformation("Integer", tuple(entries))
        resolved.append(step)
    return tuple(resolved), None


def apply_steps(steps: tuple[Step, ...], value):  # noqa: ANN001, ANN201 - float or a value
    """``value`` through every step in order."""
    for step in steps:
        value = step.apply(value)
    return value


__all__ = [
    "LinearTransformation",
    "MappingTransformation",
    "Step",
    "TRANSFORMATIONS",
    "UnitConversion",
    "apply_steps",
    "read_transformation",
    "read_units",
    "resolve_steps",
    "unit_conversion",
]

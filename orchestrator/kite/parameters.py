"""The plant FMUs' declared variables, read from ``models/<unit>/modelDescription.xml``.

The modelDescription is the one place of a unit's value references, start values and
admissible ranges: the C tables of the units are checked against it
(``tests/fmus/test_variable_tables.py``), and Python code that needs a unit's default
(e.g. :class:`orchestrator.kite.model.KiteParameters`) takes it from here, by unit and
variable name, in SI units as declared::

    real_start("WinchMotor", "inertia")  # 2.25 [kg m^2]

An exclusive minimum, which FMI 2.0 cannot express, is the annotation
``<Annotations><Tool name="kitecosim"><Range minExclusive="true"/></Tool></Annotations>``
of the variable.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from orchestrator.errors import UnknownVariableError
from orchestrator.kite.fmus import MODELS_DIR, UNITS

__all__ = [
    "TOOL_NAME",
    "DeclaredVariable",
    "UnknownVariableError",
    "declared_variables",
    "read_declared_variables",
    "real_start",
    "start_value",
]

#: name of the ``<Tool>`` annotation that carries what FMI 2.0 cannot declare
TOOL_NAME = "kitecosim"

Start = float | int | bool | str


@dataclass(frozen=True)
class DeclaredVariable:
    """One ``ScalarVariable`` of a modelDescription.

    Attributes
    ----------
    name : str
        Variable name.
    value_reference : int
        Value reference.
    causality : str
        ``"parameter"``, ``"input"`` or ``"output"``.
    type_name : str
        ``"Real"``, ``"Integer"``, ``"Boolean"`` or ``"String"``.
    start : float or int or bool or str or None
        Start value in the variable's (SI) unit; None when none is declared.
    min, max : float or None
        Declared bounds in the variable's unit; None when not declared.
    min_exclusive : bool
        The minimum itself is not admissible (kitecosim annotation).
    """

    name: str
    value_reference: int
    causality: str
    type_name: str
    start: Start | None
    min: float | None
    max: float | None
    min_exclusive: bool


def _typed(type_name: str, text: str) -> Start:
    if type_name == "Real":
        return float(text)
    if type_name == "Integer":
        return int(text)
    if type_name == "Boolean":
        return text in ("true", "1")
    return text


def _bound(element: ET.Element, key: str) -> float | None:
    text = element.get(key)
    return None if text is None else float(text)


def _min_exclusive(variable: ET.Element) -> bool:
    for tool in variable.iterfind("Annotations/Tool"):
        if tool.get("name") == TOOL_NAME:
            range_ = tool.find("Range")
            return range_ is not None and range_.get("minExclusive") == "true"
    return False


def read_declared_variables(path: Path) -> dict[str, DeclaredVariable]:
    """Parse the ``ModelVariables`` of one modelDescription.xml.

    Parameters
    ----------
    path : Path
        The modelDescription.xml.

    Returns
    -------
    dict of str to DeclaredVariable
        By variable name, in declaration order.
    """
    root = ET.parse(path).getroot()
    variables: dict[str, DeclaredVariable] = {}
    for variable in root.iterfind("ModelVariables/ScalarVariable"):
        typed = next(child for child in variable if child.tag != "Annotations")
        start = typed.get("start")
        variables[variable.get("name", "")] = DeclaredVariable(
            name=variable.get("name", ""),
            value_reference=int(variable.get("valueReference", "-1")),
            causality=variable.get("causality", "local"),
            type_name=typed.tag,
            start=None if start is None else _typed(typed.tag, start),
            min=_bound(typed, "min"),
            max=_bound(typed, "max"),
            min_exclusive=_min_exclusive(variable),
        )
    return variables


@functools.cache
def declared_variables(unit: str) -> Mapping[str, DeclaredVariable]:
    """The declared variables of a plant unit (read once).

    Parameters
    ----------
    unit : str
        Model identifier, a key of :data:`orchestrator.kite.fmus.UNITS`.

    Returns
    -------
    Mapping of str to DeclaredVariable
        Read-only, by variable name.
    """
    if unit not in UNITS:
        raise UnknownVariableError(unit, "*", f"not a plant unit ({', '.join(UNITS)})")
    path = MODELS_DIR / UNITS[unit] / "modelDescription.xml"
    return MappingProxyType(read_declared_variables(path))


def start_value(unit: str, name: str) -> Start:
    """The start value of a unit's parameter or input, in SI units.

    Parameters
    ----------
    unit : str
        Model identifier, e.g. ``"KitePlant"``.
    name : str
        Variable name, e.g. ``"mass"``.

    Returns
    -------
    float or int or bool or str
        The declared start value (a float for a Real).
    """
    variable = declared_variables(unit).get(name)
    if variable is None or variable.start is None:
        reason = "not declared" if variable is None else "no start value declared"
        raise UnknownVariableError(unit, name, reason)
    return variable.start


def real_start(unit: str, name: str) -> float:
    """The start value of a unit's Real parameter or input, in SI units.

    Parameters
    ----------
    unit : str
        Model identifier, e.g. ``"WinchMotor"``.
    name : str
        Variable name, e.g. ``"inertia"``.

    Returns
    -------
    float
        The declared start value.
    """
    value = start_value(unit, name)
    if not isinstance(value, float):
        raise UnknownVariableError(unit, name, f"start value {value!r} is not a Real")
    return value

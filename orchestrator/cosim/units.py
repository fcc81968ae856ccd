"""The unit contract of the master algorithm.

A *unit* is one block of the co-simulation: an FMU (:class:`~orchestrator.cosim.fmu.FmuUnit`)
or a block written in Python (:class:`~orchestrator.cosim.python_unit.PythonUnit`).
The master drives every unit through this call sequence:

1. ``set_parameters(values)``          parameters and start values (before initialisation)
2. ``initialize(start_time)``           enter and exit initialisation
3. per communication point t_k:
     a. ``set_inputs(values)``          the connected inputs, in ``input_names`` order
     b. ``get_outputs(out)``            all outputs, in ``output_names`` order; outputs
                                        with direct feedthrough reflect the last inputs
     (a and b may repeat while the master solves an algebraic loop)
     c. ``set_input_slopes(rates)``     optional: inputs ramp at these rates over the
                                        step (FMI canInterpolateInputs); else held
     d. ``do_step(t_k, h)``
4. ``terminate()`` then ``close()``

``get_state()`` / ``set_state(token)`` / ``free_state(token)`` save and restore a
unit's full state at a communication point (rollback).

Signals of the numeric kinds (:data:`NUMERIC_KINDS`: real, integer, boolean; FMI
Enumerations are integers) travel in the master's float64 signal vector, so inputs and
outputs are float arrays whatever the variable's type (integers exactly up to 2**53,
booleans as 0.0 and 1.0); a unit converts at its boundary. Strings and binaries are
not connected; they are read with ``get_value`` for recording.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Collection
from dataclasses import dataclass, field

import numpy as np

from orchestrator.cosim.physical_units import UnitDefinition
from orchestrator.errors import UnitError

#: the kind of value of each FMI variable type (FMI 2 and FMI 3 names)
TYPE_KINDS: dict[str, str] = {
    "Real": "real",
    "Float32": "real",
    "Float64": "real",
    "Integer": "integer",
    "Enumeration": "integer",
    **{f"{s}Int{b}": "integer" for s in ("", "U") for b in (8, 16, 32, 64)},
    "Boolean": "boolean",
    "String": "string",
    "Binary": "binary",
    "Clock": "clock",
}
#: the kinds carried in the float64 signal vector (connectable, recorded as numbers)
NUMERIC_KINDS = frozenset({"real", "integer", "boolean"})
#: XML Schema's boolean literals (FMI and SSP files)
XML_BOOLEANS = {"true": True, "1": True, "false": False, "0": False}
#: the largest integer a float64 carries exactly (2**53)
EXACT_INTEGER_LIMIT = 2**53


def integer_range(type_name: str) -> tuple[int, int]:
    """The values an integer variable of FMI type ``type_name`` can take: FMI 2's Integer
    and Enumeration are 32-bit, FMI 3's ``Int<b>`` / ``UInt<b>`` have ``b`` bits (FMI 3
    Enumerations, Int64 in the API, are held to 32 bits too: the range both versions share).
    """
    if type_name.startswith(("Int", "UInt")) and type_name != "Integer":
        bits = int(type_name.lstrip("UInt"))
        if type_name.startswith("U"):
            return 0, 2**bits - 1
        return -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    return -(2**31), 2**31 - 1


def kind_of(type_name: str) -> str:
    """The kind (``real``, ``integer``, ``boolean``, ``string``, ``binary``, ``clock``) of
    an FMI variable type name; ``unknown`` for a name FMI does not define."""
    return TYPE_KINDS.get(type_name, "unknown")


def split_signal(signal: str, unit_names: Collection[str]) -> tuple[str, str]:
    """(unit, variable) of a signal ``unit.variable``. Variable names may hold dots
    (``body.frame_a.r``), and so may the names of units flattened from nested SSP systems
    (``hydraulics.pump``): the unit is the text before the first dot if a unit has that
    name, else the longest unit name followed by a dot, else the text before the first dot
    (an unknown unit, for the caller to name)."""
    unit, _, variable = signal.partition(".")
    if unit in unit_names:
        return unit, variable
    best = ""
    for name in unit_names:
        if len(name) > len(best) and signal.startswith(name + "."):
            best = name
    if best:
        return best, signal[len(best) + 1 :]
    return unit, variable


def not_settable(var: Variable) -> str | None:
    """Why ``var`` may not be given a value before a run, or None when it may: only
    parameters and inputs, neither constants nor variables the unit calculates."""
    if var.causality not in ("parameter", "input"):
        return f"{var.name} is an {var.causality}, not settable"
    if var.variability == "constant":
        return f"{var.name} is a constant, not settable"
    if var.initial == "calculated":
        return f'{var.name} has initial="calculated": the unit computes it, not settable'
    return None


def typed_value(kind: str, value: float) -> object:
    """A numeric signal's float64 ``value`` as a Python value of its ``kind`` (int for
    integers, bool for booleans, float for reals)."""
    if kind == "integer":
        return int(value)
    if kind == "boolean":
        return bool(value)
    return float(value)


@dataclass(frozen=True)
class Variable:
    """One variable of a unit.

    Attributes
    ----------
    name : str
    causality : str
        ``parameter``, ``calculatedParameter``, ``input``, ``output``, ``local``,
        ``independent`` or ``structuralParameter``.
    type : str
        The FMI type: ``Real``, ``Integer``, ``Boolean``, ``String``, ``Enumeration``
        (FMI 2), or ``Float64``, ``Int32``, ``UInt8``, ``Binary`` ... (FMI 3).
    unit : str
        SI unit symbol (``""`` if dimensionless or unknown).
    start : object
        Start value, if declared.
    variability : str
        ``constant``, ``fixed``, ``tunable``, ``discrete`` or ``continuous``.
    initial : str or None
        ``exact``, ``approx`` or ``calculated`` (None: not declared).
    items : tuple of (str, int)
        An Enumeration's items, name and value.
    shape : tuple of int
        An array variable's dimensions (FMI 3); ``()`` for a scalar.
    element_of : (str, int) or None
        For one element of an FMI 3 array (named ``x[1]``, ``x[2,1]``: 1-based, row-major),
        the array's name and the element's flat index in it.
    """

    name: str
    causality: str
    type: str = "Real"
    unit: str = ""
    start: object = None
    variability: str = "continuous"
    initial: str | None = None
    items: tuple[tuple[str, int], ...] = ()
    shape: tuple[int, ...] = ()
    element_of: tuple[str, int] | None = None

    @property
    def kind(self) -> str:
        """The kind of value (:func:`kind_of` of :attr:`type`)."""
        return kind_of(self.type)


@dataclass
class UnitInterface:
    """What the master needs to know about a unit before running it.

    ``feedthrough[output]`` is the set of inputs the output depends on at the
    same instant (from the FMU's ModelStructure; for Python units declared by
    the class).
    """

    variables: dict[str, Variable]
    input_names: list[str]
    output_names: list[str]
    feedthrough: dict[str, set[str]] = field(default_factory=dict)
    #: the unit's own definitions of the units its variables use (an FMU's UnitDefinitions)
    unit_definitions: dict[str, UnitDefinition] = field(default_factory=dict)


class Unit(ABC):
    """One co-simulation unit; see the module docstring for the call sequence."""

    name: str
    interface: UnitInterface
    #: outputs are meaningful right after initialisation, before any input is set
    #: (true for FMUs: FMI computes them from the start values)
    outputs_valid_at_start: bool = True
    #: ``get_state`` / ``set_state`` work (an FMU may declare that they do not); without,
    #: the master does not retry rejected steps
    can_save_state: bool = True

    def select_inputs(self, names: list[str]) -> None:
        """Fix which inputs ``set_inputs`` receives, and in which order."""
        self.connected_inputs = list(names)

    @abstractmethod
    def set_parameters(self, values: dict[str, object]) -> None:
        """Set parameters and start values before initialisation."""

    @abstractmethod
    def initialize(self, start_time: float) -> None:
        """Enter and leave initialisation at ``start_time`` [s]."""

    @abstractmethod
    def set_inputs(self, values: np.ndarray) -> None:
        """Set the selected inputs (``connected_inputs`` order)."""

    @abstractmethod
    def get_outputs(self, out: np.ndarray) -> None:
        """Write every numeric output (``interface.output_names`` order) into ``out``."""

    def set_input_slopes(self, slopes: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Rates [unit/s] of the selected inputs over the next step (input extrapolation).

        Units that cannot use them ignore them (the default).
        """

    @abstractmethod
    def do_step(self, time: float, step: float) -> None:
        """Advance from ``time`` by ``step`` [s]; raise UnitError if refused."""

    @abstractmethod
    def get_value(self, name: str) -> object:
        """Read any variable by name (slow path, for recording and checks)."""

    def set_value(self, name: str, value: object) -> None:
        """Set one input by name during the run (String and Binary connections)."""
        raise UnitError(self.name, "set", "error", 0.0, f"takes no input '{name}' by name")

    @abstractmethod
    def get_state(self) -> object:
        """Save the full state; returns an opaque token."""

    @abstractmethod
    def set_state(self, token: object) -> None:
        """Restore a state saved by ``get_state``."""

    def free_state(self, token: object) -> None:  # noqa: B027 - optional hook
        """Release a saved state."""

    @abstractmethod
    def terminate(self) -> None:
        """End the simulation of this unit."""

    @abstractmethod
    def close(self) -> None:
        """Release every resource (safe to call twice)."""

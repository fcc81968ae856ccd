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
unit's full state at a communication point (rollback). Only Real signals are
connected; other types can be read with ``get_value`` for recording.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Variable:
    """One variable of a unit.

    Attributes
    ----------
    name : str
    causality : str
        ``parameter``, ``input``, ``output`` or ``local``.
    type : str
        ``Real``, ``Integer``, ``Boolean`` or ``String``.
    unit : str
        SI unit symbol (``""`` if dimensionless or unknown).
    start : object
        Start value, if declared.
    """

    name: str
    causality: str
    type: str = "Real"
    unit: str = ""
    start: object = None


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
        """Write every Real output (``interface.output_names`` order) into ``out``."""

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

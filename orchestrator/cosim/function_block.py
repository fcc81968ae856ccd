"""Stateless blocks defined once, as casadi Functions.

A :class:`FunctionBlock` is a block's whole law: a :class:`casadi.Function` with the
signature ``f(u, p, *tables) -> (y,)`` (dense column vectors), the names of its
inputs ``u``, parameters ``p`` and outputs ``y``, and the meaning of its status
output. From that one definition come

- the **Python unit** (:class:`FunctionUnit`), which evaluates it (compiled once to
  native code by :mod:`orchestrator.cosim.native.casadi_native`, casadi's own virtual
  machine without a compiler);
- the **native path**: the Gauss-Seidel kernel (:mod:`orchestrator.cosim.native.
  gauss_seidel`) calls the casadi-generated C through casadi's function ABI
  ``f(arg, res, iw, w, mem)``, with ``arg = (u, p, tables...)`` and ``res = (y,)``;
- an **FMU**: the generated C wrapped by ``models/common`` (:mod:`orchestrator.kite.
  block_fmus` writes its sources and model description).

**Status.** A block whose law can be asked for a value outside its domain (an angle
beyond the polar) names one output as its status: 0 is a valid evaluation, any other
value one of its :class:`BlockFailure` codes. Every path reports a non-zero status the
same way: the Python unit and the kernel raise :class:`~orchestrator.errors.UnitError`
with :meth:`FunctionBlock.failure_message`, the FMU returns ``fmi2Discard`` and logs the
same text. An output that is not finite is a failure too, on every path.

**Tables** are constant arrays a block is configured with (a polar's knots and
values): inputs of the function that are neither signals nor scalar parameters. A
table's default is the block's own copy; an FMU reads it from a resource.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from orchestrator.errors import UnitError

__all__ = [
    "BlockFailure",
    "BlockParameter",
    "BlockTable",
    "FunctionBlock",
    "NON_FINITE_OUTPUT",
]

#: the failure code of an output that is not finite (every block has it)
NON_FINITE_OUTPUT = -1


@dataclass(frozen=True)
class BlockParameter:
    """One scalar parameter of a block (an FMU parameter of the block's FMU).

    Attributes
    ----------
    name : str
        Identifier (an option key of the Python unit, the FMU variable's name).
    default : float
        Default value (SI).
    unit : str
        SI unit.
    description : str
        One line for the model description.
    minimum, maximum : float
        Admissible range (±inf: unbounded).
    minimum_open : bool
        True when the value must exceed ``minimum`` (a strict lower bound).
    """

    name: str
    default: float
    unit: str = ""
    description: str = ""
    minimum: float = -math.inf
    maximum: float = math.inf
    minimum_open: bool = False

    def problem(self, value: float) -> str | None:
        """Why ``value`` is not admissible, or None."""
        if not math.isfinite(value):
            return f"{self.name} = {value!r} is not finite"
        if self.minimum_open and not value > self.minimum:
            return f"{self.name} = {value!r} must be greater than {self.minimum!r}"
        if value < self.minimum:
            return f"{self.name} = {value!r} must be at least {self.minimum!r}"
        if value > self.maximum:
            return f"{self.name} = {value!r} must be at most {self.maximum!r}"
        return None


@dataclass(frozen=True, eq=False)
class BlockTable:
    """A constant array input of a block's function.

    Attributes
    ----------
    name : str
        Identifier.
    values : ndarray
        The block's own copy (read-only); its size is the function's.
    description : str
        What the numbers are, and in which order.
    resource : str
        The file an FMU of the block reads the table from (inside ``resources/``).
    """

    name: str
    values: np.ndarray
    description: str = ""
    resource: str = ""


@dataclass(frozen=True)
class BlockFailure:
    """One non-zero value of a block's status output.

    Attributes
    ----------
    code : int
        The status value (a positive integer).
    message : str
        What is wrong, completing "<signal> = <value> <unit> ...", e.g.
        ``"is outside the polar"``.
    signal : str
        The input or output whose value the message names.
    """

    code: int
    message: str
    signal: str


@dataclass(frozen=True, eq=False)
class FunctionBlock:
    """A stateless block's law, defined once (see the module docstring).

    Attributes
    ----------
    identifier : str
        C identifier, and the model identifier of the block's FMU.
    function : casadi.Function
        ``f(u, p, *tables) -> (y,)``.
    inputs, outputs : tuple of str
        Names of the entries of ``u`` and ``y``.
    parameters : tuple of BlockParameter
        The entries of ``p``.
    tables : tuple of BlockTable
        The further inputs of ``function``, in order.
    signal_units : mapping
        SI unit of each input and output.
    status : str or None
        The output that carries a :class:`BlockFailure` code (0: valid).
    failures : tuple of BlockFailure
        The codes ``status`` can take besides 0.
    description : str
        One paragraph for the model description.
    signal_descriptions : mapping
        One line per input or output.
    """

    identifier: str
    function: ca.Function
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[BlockParameter, ...]
    tables: tuple[BlockTable, ...] = ()
    signal_units: Mapping[str, str] = field(default_factory=dict)
    status: str | None = None
    failures: tuple[BlockFailure, ...] = ()
    description: str = ""
    signal_descriptions: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        f = self.function
        expected = [len(self.inputs), len(self.parameters)] + [t.values.size for t in self.tables]
        sizes = [f.nnz_in(i) for i in range(f.n_in())]
        if sizes != expected or f.n_out() != 1 or f.nnz_out(0) != len(self.outputs):
            raise ValueError(
                f"block {self.identifier}: function {f.name()} takes {sizes} and gives "
                f"{[f.nnz_out(i) for i in range(f.n_out())]} values, the block declares "
                f"{expected} and [{len(self.outputs)}]"
            )
        names = set(self.inputs) | set(self.outputs)
        if self.status is not None and self.status not in self.outputs:
            raise ValueError(f"block {self.identifier}: status {self.status!r} is not an output")
        for failure in self.failures:
            if failure.code <= 0 or failure.signal not in names:
                raise ValueError(f"block {self.identifier}: bad failure {failure}")

    # -- parameters --------------------------------------------------------------

    @property
    def status_index(self) -> int:
        """Position of the status output in ``y``, or −1 without one."""
        return -1 if self.status is None else self.outputs.index(self.status)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the entries of ``p``."""
        return tuple(p.name for p in self.parameters)

    def default_parameters(self) -> np.ndarray:
        """``p`` with every parameter at its default."""
        return np.array([p.default for p in self.parameters], dtype=np.float64)

    def parameter_problem(self, values: np.ndarray) -> str | None:
        """Why a parameter vector is not admissible (the first bad entry), or None."""
        for parameter, value in zip(self.parameters, values, strict=True):
            problem = parameter.problem(float(value))
            if problem is not None:
                return problem
        return None

    def feedthrough(self) -> dict[str, set[str]]:
        """Output -> the inputs it depends on, from the function's Jacobian sparsity."""
        sparsity = self.function.sparsity_jac(0, 0)
        rows, cols = sparsity.get_triplet()
        out: dict[str, set[str]] = {o: set() for o in self.outputs}
        for row, col in zip(rows, cols, strict=True):
            out[self.outputs[row]].add(self.inputs[col])
        return out

    # -- evaluation ----------------------------------------------------------------

    def evaluate(
        self, u: Sequence[float], p: Sequence[float] | None = None, *tables: np.ndarray
    ) -> np.ndarray:
        """``y`` by casadi's virtual machine: the reference evaluation (slow: ~50 µs).

        ``p`` defaults to :meth:`default_parameters`, the tables to the block's own.
        """
        p = self.default_parameters() if p is None else p
        tables = tables or tuple(t.values for t in self.tables)
        return np.asarray(self.function(u, p, *tables)).ravel()

    def failure(self, u: np.ndarray, y: np.ndarray) -> tuple[int, str] | None:
        """(code, message) of an evaluation that failed, or None for a valid one."""
        if self.status is not None:
            code = y[self.outputs.index(self.status)]
            if code != 0.0 and math.isfinite(code):
                return int(code), self.failure_message(int(code), u, y)
        if not np.all(np.isfinite(y)):
            return NON_FINITE_OUTPUT, self.failure_message(NON_FINITE_OUTPUT, u, y)
        return None

    def failure_message(self, code: int, u: np.ndarray, y: np.ndarray) -> str:
        """The one text of failure ``code`` at inputs ``u``, outputs ``y`` (every path's)."""
        if code == NON_FINITE_OUTPUT:
            bad = [n for n, v in zip(self.outputs, y, strict=True) if not math.isfinite(v)]
            given = ", ".join(f"{n} = {v:.17g}" for n, v in zip(self.inputs, u, strict=True))
            return f"output {bad[0] if bad else '?'} is not finite (inputs {given})"
        for failure in self.failures:
            if failure.code == code:
                if failure.signal in self.inputs:
                    value = u[self.inputs.index(failure.signal)]
                else:
                    value = y[self.outputs.index(failure.signal)]
                unit = self.signal_units.get(failure.signal, "")
                return f"{failure.signal} = {value:.17g} {unit} {failure.message}".replace(
                    "  ", " "
                )
        return f"status {self.status} = {code}, which is not a failure code of the block"

    def raise_failure(self, unit: str, time: float, u: np.ndarray, y: np.ndarray) -> None:
        """Raise :class:`UnitError` for a failed evaluation of unit ``unit`` at ``time`` [s]."""
        failed = self.failure(u, y)
        if failed is not None:
            raise UnitError(unit, "evaluate", "discard", time, failed[1])

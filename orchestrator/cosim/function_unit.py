"""The Python unit of a :class:`~orchestrator.cosim.function_block.FunctionBlock`.

:class:`FunctionUnit` evaluates the block's casadi Function (compiled once per
process to native code, :mod:`orchestrator.cosim.native.casadi_native`) on its
inputs ``u``, parameters ``p`` and tables, and reports a failed evaluation (a
non-zero status, an output that is not finite) as
:class:`~orchestrator.errors.UnitError` with the block's message. Its options are
the block's parameters by name (SI); a subclass may take more (in other units, or a
file a table is read from) and pass the rest on.

The master's Gauss-Seidel kernel calls the same compiled function from C
(:meth:`FunctionUnit.native_call`), on the unit's own ``u``, ``p``, tables and ``y``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from orchestrator.cosim.function_block import FunctionBlock
from orchestrator.cosim.native.casadi_native import (
    CasadiBinding,
    NativeFunction,
    built_once,
    native,
)
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.errors import UnitError

__all__ = ["FunctionUnit", "take_number"]


def take_number(options: dict[str, object], key: str, default: float | None, unit: str) -> float:
    """Remove option ``key`` from ``options`` and return it as a finite float.

    Raises
    ------
    UnitError
        When it is missing without a default, or not a finite number (naming
        unit ``unit``, the key and the value).
    """
    value = options.pop(key, default)
    if value is None:
        raise UnitError(unit, "configure", "error", 0.0, f"option '{key}' is required")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise UnitError(
            unit, "configure", "error", 0.0, f"option {key} = {value!r} is not a number"
        )
    return float(value)


@built_once(maxsize=32)
def _compiled(block: FunctionBlock) -> NativeFunction:
    """The block's function compiled once per process (blocks are built once, too)."""
    return native(block.function)


class FunctionUnit(PythonUnit):
    """A stateless Python unit whose outputs a :class:`FunctionBlock` computes.

    Parameters
    ----------
    name : str
        Instance name.
    block : FunctionBlock, optional
        The law; a subclass gives its own through :meth:`default_block`.
    """

    def __init__(self, name: str, block: FunctionBlock | None = None) -> None:
        block = block if block is not None else self.default_block()
        self.inputs = block.inputs
        self.outputs = block.outputs
        self.signal_units = dict(block.signal_units)
        self.feedthrough = block.feedthrough()
        super().__init__(name)
        self.block = block
        self.p = block.default_parameters()
        self.tables = [np.array(t.values, dtype=np.float64) for t in block.tables]
        self._function: NativeFunction | None = None
        self._evaluate: Callable[[], None] | None = None
        # the binding the kernels call (made again with the one of evaluate)
        self._native: CasadiBinding | None = None
        self._arrays: tuple[int, ...] = ()

    def default_block(self) -> FunctionBlock:
        """The block of a unit built without one (a subclass's law)."""
        raise UnitError(self.name, "configure", "error", 0.0, "no block given")

    def use_block(self, block: FunctionBlock, tables: Sequence[np.ndarray] | None = None) -> None:
        """Evaluate ``block`` (the same signals, e.g. for another polar) from now on."""
        if block.inputs != self.block.inputs or block.outputs != self.block.outputs:
            raise UnitError(
                self.name, "configure", "error", 0.0, f"block {block.identifier} has other signals"
            )
        self.block = block
        source = tables if tables is not None else [t.values for t in block.tables]
        self.tables = [np.array(t, dtype=np.float64) for t in source]
        self._function = self._evaluate = None

    def configure(self, options: dict[str, object]) -> None:
        """Take the block's parameters by name (SI); other keys are errors."""
        o = dict(options)
        values = self.p.copy()
        for i, key in enumerate(self.block.parameter_names):
            if key in o:
                values[i] = take_number(o, key, None, self.name)
        super().configure(o)
        problem = self.block.parameter_problem(values)
        if problem is not None:
            raise UnitError(self.name, "configure", "error", 0.0, f"parameter {problem}")
        self.p[:] = values

    def parameter(self, name: str) -> float:
        """The value of parameter ``name``."""
        return float(self.p[self.block.parameter_names.index(name)])

    def start(self, time: float) -> None:
        # the compiled code is shared; each binding has work arrays of its own: units may
        # run in several threads (a Dask worker with more than one thread), and the native
        # kernel calls them without the GIL. A unit keeps its bindings from run to run
        # (a campaign's master restarts it): use_block drops them.
        arrays = self._bound_arrays()
        if self._function is None or self._evaluate is None or arrays != self._arrays:
            self._function = _compiled(self.block)
            self._evaluate = self._function.bound_call([self.u, self.p, *self.tables], [self.y])
            self._arrays, self._native = arrays, None
        self._status_index = self.block.status_index

    def _bound_arrays(self) -> tuple[int, ...]:
        """Which arrays the bindings point into (a state restored by assignment makes new
        ones, and the bindings are made again)."""
        return tuple(id(a) for a in (self.u, self.p, self.y, *self.tables))

    def evaluate(self, time: float) -> None:
        if self._evaluate is None:
            self.start(time)
        self._evaluate()  # type: ignore[misc]  # y from u, p and the tables, in place
        y = self.y
        total = float(y.sum())  # finite exactly when every output is (or it overflowed)
        if total - total != 0.0 or (self._status_index >= 0 and y[self._status_index] != 0.0):
            self.block.raise_failure(self.name, time, self.u, y)

    def native_call(self) -> CasadiBinding | None:
        """The compiled function bound to this unit's ``u``, ``p``, tables and ``y``, for
        calls from C; None without native code or when a subclass changes ``evaluate``."""
        if type(self).evaluate is not FunctionUnit.evaluate:
            return None
        if self._function is None or self._bound_arrays() != self._arrays:
            self.start(self.time)
        if self._native is None:
            function = self._function
            self._native = function.bind([self.u, self.p, *self.tables], [self.y])  # type: ignore[union-attr]
        return self._native

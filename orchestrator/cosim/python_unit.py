"""Units written in Python: the base class and open-loop input schedules.

A Python unit declares its inputs, outputs and which outputs feed through from
which inputs; it sees its inputs as the array ``self.u`` (``inputs`` order) and
writes its outputs into ``self.y`` (``outputs`` order) in :meth:`evaluate`.
Internal state lives in attributes listed in ``state_attributes`` so that the
master can save and restore it.
"""

from __future__ import annotations

import copy

import numpy as np

from orchestrator.compat import import_named_module, moved_name
from orchestrator.cosim.units import Unit, UnitInterface, Variable
from orchestrator.errors import UnitError, UnitTerminated


class PythonUnit(Unit):
    """Base class of the Python units.

    Class attributes to define: ``inputs``, ``outputs`` (tuples of names),
    ``feedthrough`` (output -> set of inputs), ``signal_units`` (name -> SI
    unit), ``state_attributes`` (names of attributes saved by ``get_state``).
    """

    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ()
    feedthrough: dict[str, set[str]] = {}
    signal_units: dict[str, str] = {}
    state_attributes: tuple[str, ...] = ()

    def __init__(self, name: str) -> None:
        self.name = name
        self.time = 0.0
        variables = {
            n: Variable(n, "input", "Real", self.signal_units.get(n, "")) for n in self.inputs
        }
        variables.update(
            {n: Variable(n, "output", "Real", self.signal_units.get(n, "")) for n in self.outputs}
        )
        self.interface = UnitInterface(
            variables,
            list(self.inputs),
            list(self.outputs),
            {o: set(self.feedthrough.get(o, set())) for o in self.outputs},
        )
        self.u = np.zeros(len(self.inputs))
        self.y = np.zeros(len(self.outputs))
        self._stale = True
        self.select_inputs(list(self.inputs))
        # a block whose outputs feed through needs its inputs before it can answer
        self.outputs_valid_at_start = not any(self.interface.feedthrough.values())

    # hooks for subclasses -------------------------------------------------

    def configure(self, options: dict[str, object]) -> None:
        """Take the scenario's options for this unit; unknown keys are errors."""
        if options:
            raise UnitError(
                self.name, "configure", "error", 0.0, f"unknown options {sorted(options)}"
            )

    def start(self, time: float) -> None:
        """Called once at initialisation (time [s])."""

    def evaluate(self, time: float) -> None:
        """Compute ``self.y`` from ``self.u`` and the state at ``time`` [s]."""

    def advance(self, time: float, step: float) -> None:
        """Advance the internal state from ``time`` by ``step`` [s] (inputs held)."""

    def invalidate_outputs(self) -> None:
        """Evaluate afresh at the next :meth:`get_outputs`: ``u`` or the time changed
        outside the calls below (a native kernel stepped the unit)."""
        self._stale = True

    # Unit contract ----------------------------------------------------------

    def select_inputs(self, names: list[str]) -> None:
        for n in names:
            if n not in self.inputs:
                raise UnitError(self.name, "connect", "error", 0.0, f"'{n}' is not an input")
        self.connected_inputs = list(names)
        self._in_index = np.array([self.inputs.index(n) for n in names], dtype=int)

    def set_parameters(self, values: dict[str, object]) -> None:
        self.configure(dict(values))

    def initialize(self, start_time: float) -> None:
        self.time = start_time
        self.start(start_time)
        self._stale = True

    def set_inputs(self, values: np.ndarray) -> None:
        self.u[self._in_index] = values
        self._stale = True

    def get_outputs(self, out: np.ndarray) -> None:
        if self._stale:
            try:
                self.evaluate(self.time)
            except UnitError:
                raise
            except Exception as exc:
                raise UnitError(self.name, "evaluate", "exception", self.time, repr(exc)) from exc
            self._stale = False
        out[:] = self.y

    def do_step(self, time: float, step: float) -> None:
        try:
            self.advance(time, step)
        except (UnitError, UnitTerminated):  # a refusal, or a request to end the run
            raise
        except Exception as exc:
            raise UnitError(self.name, "advance", "exception", time, repr(exc)) from exc
        self.time = time + step
        self._stale = True

    def get_value(self, name: str) -> object:
        if name in self.outputs:
            out = np.zeros(len(self.outputs))
            self.get_outputs(out)
            return float(out[self.outputs.index(name)])
        if name in self.inputs:
            return float(self.u[self.inputs.index(name)])
        raise UnitError(self.name, "get_value", "error", self.time, f"no variable '{name}'")

    def get_state(self) -> object:
        saved = {a: copy.deepcopy(getattr(self, a)) for a in self.state_attributes}
        return (saved, self.time, self.u.copy())

    def stateless_state(self, time: float) -> object:
        """The :meth:`get_state` token of this unit at ``time`` [s] with its present inputs,
        for a unit without ``state_attributes`` (what a kernel that saved no state of it
        hands to a rollback)."""
        if self.state_attributes:
            raise ValueError(f"unit '{self.name}' has state: save it with get_state")
        return ({}, time, self.u.copy())

    def set_state(self, token: object) -> None:
        saved, time, u = token  # type: ignore[misc]
        for a, v in saved.items():
            setattr(self, a, copy.deepcopy(v))
        self.time = time
        self.u[:] = u
        self._stale = True

    def terminate(self) -> None:
        pass

    def close(self) -> None:
        pass


class ConstantInputs(PythonUnit):
    """Holds each output at a constant value (open-loop inputs).

    Options: ``values`` (output name -> value, SI units; a key ``<name>_deg``
    gives the value in degrees and the output is named ``<name>``).
    """

    def __init__(self, name: str) -> None:
        self._values: dict[str, float] = {}
        super().__init__(name)

    def configure(self, options: dict[str, object]) -> None:
        values = options.pop("values", None)
        super().configure(options)
        if not isinstance(values, dict) or not values:
            raise UnitError(self.name, "configure", "error", 0.0, "needs a table 'values'")
        self._values = {}
        for key, value in values.items():
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise UnitError(
                    self.name,
                    "configure",
                    "error",
                    0.0,
                    f"values.{key} = {value!r} is not a number",
                )
            name, v = (key[:-4], np.radians(value)) if key.endswith("_deg") else (key, value)
            self._values[name] = float(v)
        self.outputs = tuple(self._values)
        PythonUnit.__init__(self, self.name)
        self.y[:] = list(self._values.values())

    def evaluate(self, time: float) -> None:
        self.y[:] = list(self._values.values())

    def interpolation_table(self) -> tuple[np.ndarray, np.ndarray]:
        """The outputs as a table in time for ``np.interp``, for a native kernel: one
        point, the values (outputs x 1)."""
        return np.zeros(1), np.array(list(self._values.values()), dtype=float)[:, None]


class PiecewiseLinearInputs(PythonUnit):
    """Outputs interpolated linearly in time from a table, held after its ends.

    Options: ``times`` (list [s], increasing), ``values`` (output -> list of the
    same length; ``<name>_deg`` for degrees).
    """

    def __init__(self, name: str) -> None:
        self._times = np.zeros(1)
        self._table: dict[str, np.ndarray] = {}
        super().__init__(name)

    def configure(self, options: dict[str, object]) -> None:
        times = options.pop("times", None)
        values = options.pop("values", None)
        super().configure(options)
        if not isinstance(times, list) or len(times) < 1:
            raise UnitError(self.name, "configure", "error", 0.0, "needs a list 'times'")
        t = np.asarray(times, dtype=float)
        if np.any(np.diff(t) <= 0):
            raise UnitError(self.name, "configure", "error", 0.0, "'times' must increase")
        if not isinstance(values, dict) or not values:
            raise UnitError(self.name, "configure", "error", 0.0, "needs a table 'values'")
        table: dict[str, np.ndarray] = {}
        for key, column in values.items():
            if not isinstance(column, list) or len(column) != len(t):
                raise UnitError(
                    self.name, "configure", "error", 0.0, f"values.{key} needs {len(t)} numbers"
                )
            name, col = (
                (key[:-4], np.radians(column))
                if key.endswith("_deg")
                else (key, np.asarray(column, float))
            )
            table[name] = np.asarray(col, dtype=float)
        self._times, self._table = t, table
        self.outputs = tuple(table)
        PythonUnit.__init__(self, self.name)

    def evaluate(self, time: float) -> None:
        for i, column in enumerate(self._table.values()):
            self.y[i] = np.interp(time, self._times, column)

    def interpolation_table(self) -> tuple[np.ndarray, np.ndarray]:
        """The outputs as a table in time for ``np.interp``, for a native kernel: the
        times [s] and the values (outputs x times)."""
        return self._times.copy(), np.array(list(self._table.values()), dtype=float)


#: names usable as ``class = "..."`` in scenarios
BUILTIN_UNITS: dict[str, type[PythonUnit]] = {
    "constant": ConstantInputs,
    "piecewise_linear": PiecewiseLinearInputs,
}


def python_unit_class(spec: str) -> type[PythonUnit]:
    """Resolve a builtin name or a ``module:Class`` path to a PythonUnit subclass."""
    if spec in BUILTIN_UNITS:
        return BUILTIN_UNITS[spec]
    module_name, _, class_name = moved_name(spec).partition(":")
    if not class_name:
        raise ValueError(
            f"'{spec}' is neither a builtin ({', '.join(BUILTIN_UNITS)}) nor module:Class"
        )
    try:
        cls = getattr(import_named_module(module_name), class_name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"cannot import '{spec}': {exc}") from exc
    if not (isinstance(cls, type) and issubclass(cls, PythonUnit)):
        raise ValueError(f"'{spec}' is not a PythonUnit subclass")
    return cls

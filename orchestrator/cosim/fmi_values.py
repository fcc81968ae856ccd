"""How an FMU unit reads and writes its variables, every type with its own FMI function.

:class:`SignalAccess` moves the unit's numeric signals between the master's float64
buffers and the FMU: Real ones through a fast path (the ``double*`` of each buffer cached,
one foreign call per set or get, about 0.4 us), the others grouped by FMI type
(:class:`TypedBlock`, one call each), and gives the native kernels their handles
(:class:`FmuHandles`). :class:`NamedAccess` sets parameters and start values in the phases
FMI orders and reads and writes any scalar variable by name. Both are mixins of
:class:`~orchestrator.cosim.fmu.FmuUnit`, which provides the FMI prefix and type tables
(``PREFIX``, ``SUFFIX``, ``CTYPE``, ``FAST_TYPE``), ``slave``, ``_raw`` handles and
``call_error``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from ctypes import POINTER, addressof, c_double, c_int, c_size_t, c_uint, c_void_p, cast
from dataclasses import dataclass, field
from math import isfinite

import numpy as np

from orchestrator.cosim.fmi_description import is_signal
from orchestrator.cosim.units import (
    EXACT_INTEGER_LIMIT,
    Variable,
    integer_range,
    kind_of,
    not_settable,
)
from orchestrator.errors import UnitError

_DOUBLE_P = POINTER(c_double)
_POINTER_CACHE_SIZE = 32  # value arrays whose pointer an instance remembers


@dataclass(frozen=True)
class FmuHandles:
    """What a native kernel needs to call one FMU instance directly.

    Addresses of the instance's FMI functions (``int`` or None for an FMU that does
    not export one) and of its value-reference arrays. Valid while the unit lives and
    its connected inputs stay as selected (:meth:`FmuUnit.native_handles` after
    ``select_inputs``); ``keep`` holds what the addresses point into.

    Attributes
    ----------
    component : int
        The ``fmi2Component``.
    set_real, get_real, do_step : int
        ``fmi2SetReal``, ``fmi2GetReal``, ``fmi2DoStep``.
    get_state, set_state, free_state : int or None
        ``fmi2GetFMUstate``, ``fmi2SetFMUstate``, ``fmi2FreeFMUstate``.
    set_input_derivatives : int or None
        ``fmi2SetRealInputDerivatives``; None also when the FMU cannot interpolate inputs.
    in_vr, out_vr : int
        ``unsigned int[n_in]`` of the connected inputs, of the Real outputs.
    in_order : int
        ``int[n_in]`` of derivative orders (all 1).
    n_in, n_out : int
        Connected inputs, outputs (of every numeric type).
    typed_outputs : tuple
        The fields of the kernels' ``KcTypedOutputs`` (kc_fmu_outputs.h): the number of
        Real outputs (first), ``fmi2GetInteger``, the value references and the number of
        the Integer/Enumeration outputs (next), the same of the Boolean ones (last), and
        an ``int`` scratch array for them.
    keep : tuple
        The ctypes arrays behind ``in_vr``, ``out_vr``, ``in_order``, ``typed_outputs``.
    """

    component: int
    set_real: int
    get_real: int
    do_step: int
    get_state: int | None
    set_state: int | None
    free_state: int | None
    set_input_derivatives: int | None
    in_vr: int
    out_vr: int
    in_order: int
    n_in: int
    n_out: int
    typed_outputs: tuple
    keep: tuple


@dataclass(eq=False)
class TypedBlock:
    """The signals of one FMI value type of a unit, read or written by one call.

    Attributes
    ----------
    function : str
        The FMI function (``fmi2GetInteger``, ``fmi3SetFloat32``, ...).
    names : list of str
        The variables, in the unit's signal order.
    positions : ndarray or slice
        Their positions among the unit's inputs or outputs (a slice when consecutive, as
        the outputs are: an assignment through it is cheaper).
    kind : str
        ``real``, ``integer`` or ``boolean``.
    low, high : int
        The range of an integer block's values.
    vr, n, buffer, view, handle
        The value references (``c_uint`` array), their count (``c_size_t``), the
        ctypes value array, a numpy view of it, and the raw function handle.
    n_values : c_size_t
        The values the call moves (``n``, or more when FMI 3 arrays are among them: an
        array's value reference moves all its elements).
    value_index : ndarray or None
        Where each of ``names`` is in ``buffer`` (None: in order, one value each).
    call : callable
        The get or set with its arguments bound: ``call()`` is the FMI status.
    single : int or None
        The one position of a block of one scalar (a status flag: stored as a scalar).
    """

    function: str
    names: list[str]
    positions: np.ndarray | slice
    kind: str
    low: int
    high: int
    vr: object
    n: c_size_t
    buffer: object
    view: np.ndarray
    handle: object = field(repr=False)
    n_values: c_size_t = field(default_factory=c_size_t)
    value_index: np.ndarray | None = None
    call: Callable[[], int] = field(default=lambda: 0, repr=False)
    single: int | None = None


class SignalAccess:
    """The numeric signals of an FMU unit (mixin of :class:`~orchestrator.cosim.fmu.FmuUnit`)."""

    def typed_blocks(self, names: list[str], direction: str) -> list[TypedBlock]:
        """The signals ``names`` grouped by FMI value type, one :class:`TypedBlock` per
        ``<prefix><direction><suffix>`` call (``direction`` ``"Get"`` or ``"Set"``)."""
        groups: dict[str, list[int]] = {}
        for position, n in enumerate(names):
            groups.setdefault(self.SUFFIX[self._type[n]], []).append(position)
        blocks = []
        for suffix, positions in groups.items():
            members = [names[i] for i in positions]
            function = f"{self.PREFIX}{direction}{suffix}"
            handle = self._raw(function)
            if handle is None:
                raise UnitError(self.name, "load", "error", 0.0, f"{self.path} lacks {function}")
            kind = kind_of(self._type[members[0]])
            low, high = integer_range(self._type[members[0]]) if kind == "integer" else (0, 1)
            # each value reference once; an array's moves all its elements (FMI 3)
            offsets: dict[int, int] = {}
            arrays: dict[int, str] = {}
            value_index = []
            for n in members:
                vr, element = self._vr[n], self.interface.variables[n].element_of
                if vr not in offsets:
                    offsets[vr] = sum(self._size_of(r, arrays) for r in offsets)
                    if element is not None:
                        arrays[vr] = element[0]
                value_index.append(offsets[vr] + (element[1] if element else 0))
            n_values = sum(self._size_of(r, arrays) for r in offsets)
            buffer = (self.CTYPE[suffix] * n_values)()
            block = TypedBlock(
                function=function,
                names=members,
                positions=consecutive(positions),
                kind=kind,
                low=low,
                high=high,
                vr=(c_uint * len(offsets))(*offsets),
                n=c_size_t(len(offsets)),
                buffer=buffer,
                view=np.ctypeslib.as_array(buffer),
                handle=handle,
                n_values=c_size_t(n_values),
                value_index=np.array(value_index, dtype=np.intp) if arrays else None,
            )
            block.call = self.bound_call(block)
            if len(members) == 1 and not arrays:
                block.single = positions[0]
            if arrays and direction == "Set":  # elements not connected keep their values
                for vr, array in arrays.items():
                    values = self.array_start(array)
                    block.view[offsets[vr] : offsets[vr] + len(values)] = values
            blocks.append(block)
        return blocks

    def _size_of(self, vr: int, arrays: dict[int, str]) -> int:
        """The values value reference ``vr`` moves: an array's size, else 1."""
        if vr not in arrays:
            return 1
        return int(np.prod(self.interface.variables[arrays[vr]].shape))

    def array_start(self, array: str) -> list[object]:
        """The values of an FMI 3 array input the master starts from: the scenario's, or
        its elements' declared starts (0 where none)."""
        given = self._start_values.get(array)  # type: ignore[attr-defined]
        if given is not None:
            return list(np.ravel(np.asarray(given, dtype=object)))
        variables = self.interface.variables
        size = int(np.prod(variables[array].shape))
        return [
            self.scalar_value(variables[f], variables[f].start or 0)  # type: ignore[attr-defined]
            for f in (n for n, v in variables.items() if v.element_of and v.element_of[0] == array)
        ][:size]

    def bound_call(self, block: TypedBlock) -> Callable[[], int]:
        """The FMI get or set of ``block``'s values with its arguments bound (the status;
        FMI 3 passes nValues too)."""
        return functools.partial(block.handle, self._cp, block.vr, block.n, block.buffer)

    def _pointer(
        self, cache: dict[int, object], values: np.ndarray, size: int, function: str, out: bool
    ) -> tuple[object, np.ndarray]:
        """``double*`` to the data of ``values``, cached if it can be used as it is.

        Returns the pointer and the array it points into: ``values`` itself
        (then remembered, so the next call with the same array is a look-up),
        or, for an array that is not C-contiguous float64 (writeable, for
        ``out``), a contiguous copy the caller must keep alive for the call.
        The cache is bounded: callers passing a new array at every call (tests,
        one-off scripts) only cost the pointer's construction.
        """
        if np.size(values) != size:
            raise UnitError(
                self.name,
                function,
                "error",
                self.time,
                f"{np.size(values)} values given, {size} expected",
            )
        usable = (
            isinstance(values, np.ndarray)
            and values.dtype == np.float64
            and values.flags.c_contiguous
            and (values.flags.writeable or not out)
        )
        if not usable:
            copy = np.ascontiguousarray(values, dtype=np.float64).copy()
            return cast(copy.ctypes.data, _DOUBLE_P), copy
        ptr = cast(values.ctypes.data, _DOUBLE_P)
        if len(self._keep) >= _POINTER_CACHE_SIZE:
            self._in_ptrs.clear()
            self._out_ptrs.clear()
            self._slope_ptrs.clear()
            self._keep.clear()
        cache[id(values)] = ptr
        self._keep[id(values)] = values
        return ptr, values

    @property
    def native_capable(self) -> bool:
        """True when the native kernels can call the unit: every connected input Real
        (``fmi2SetReal``); outputs may be of any numeric type (kc_fmu_outputs.h)."""
        return not self._mixed_in

    def _typed_outputs(self) -> tuple:
        """The kernels' ``KcTypedOutputs`` fields and the arrays behind them."""
        blocks = {b.function: b for b in self._tail_blocks}
        integer, boolean = blocks.get("fmi2GetInteger"), blocks.get("fmi2GetBoolean")
        scratch = (c_int * max(1, self._n_out - len(self._out_vr)))()
        fields = (
            len(self._out_vr),
            address(integer.handle) if integer else None,
            addressof(integer.vr) if integer else None,  # type: ignore[arg-type]
            integer.n.value if integer else 0,
            address(boolean.handle) if boolean else None,
            addressof(boolean.vr) if boolean else None,  # type: ignore[arg-type]
            boolean.n.value if boolean else 0,
            addressof(scratch),
        )
        return fields, (scratch, integer, boolean)

    def native_handles(self) -> FmuHandles:
        """The instance's FMI functions and value-reference arrays for a native kernel
        (made once per instance and input selection: a restarted master's kernel takes
        the same)."""
        cached = getattr(self, "_handles", None)
        if cached is not None and cached.component == self._cp.value:
            return cached
        typed_outputs, typed_keep = self._typed_outputs()
        self._handles = FmuHandles(
            component=self._cp.value,  # type: ignore[arg-type]
            set_real=address(self._set_real_c),  # type: ignore[arg-type]
            get_real=address(self._get_real_c),  # type: ignore[arg-type]
            do_step=address(self._do_step_c),  # type: ignore[arg-type]
            get_state=address(self._get_state_c),
            set_state=address(self._set_state_c),
            free_state=address(self._free_state_c),
            set_input_derivatives=(
                address(self._set_input_derivatives_c) if self.can_interpolate_inputs else None
            ),
            in_vr=addressof(self._in_vr),
            out_vr=addressof(self._out_vr),
            in_order=addressof(self._in_order),
            n_in=self._n_in,
            n_out=self._n_out,
            typed_outputs=typed_outputs,
            keep=(self._in_vr, self._out_vr, self._in_order, typed_keep),
        )
        return self._handles

    def select_inputs(self, names: list[str]) -> None:
        for n in names:
            if not is_signal(self.variable(n)) or self.variable(n).causality != "input":
                raise UnitError(
                    self.name,
                    "connect",
                    "error",
                    self.time,
                    f"'{n}' is not a scalar input of a numeric type",
                )
        self.connected_inputs = list(names)
        self._in_blocks = self.typed_blocks(names, "Set")
        self._mixed_in = any(self._type[n] != self.FAST_TYPE for n in names)
        # the Real inputs, for input derivatives (only Real inputs have them)
        self._real_in = np.array(
            [i for i, n in enumerate(names) if self._type[n] == self.FAST_TYPE], dtype=np.intp
        )
        real_names = [names[i] for i in self._real_in]
        self._in_vr = (c_uint * len(names))(*[self._vr[n] for n in names])
        self._real_in_vr = (c_uint * len(real_names))(*[self._vr[n] for n in real_names])
        self._n_in = len(names)
        self._in_order = (c_int * len(names))(*([1] * len(names)))
        self._n_in_c = c_size_t(len(names))
        self._n_real_in_c = c_size_t(len(real_names))
        # cached input pointers were checked against the previous input count
        getattr(self, "_in_ptrs", {}).clear()
        getattr(self, "_slope_ptrs", {}).clear()
        self._handles: FmuHandles | None = None  # their arrays changed

    def set_inputs(self, values: np.ndarray) -> None:
        if self._mixed_in:
            self._set_typed(values)
            return
        ptr = self._in_ptrs.get(id(values))
        if ptr is None:
            ptr, values = self._pointer(self._in_ptrs, values, self._n_in, "fmi2SetReal", False)
        status = self._set_real_c(self._cp, self._in_vr, self._n_in_c, ptr)
        if status > 1:
            raise self.call_error("fmi2SetReal", status)

    def _set_typed(self, values: np.ndarray) -> None:
        """Set inputs of several types, one call per type; an integer input given a
        non-integral or out-of-range value is an error naming it (never rounded)."""
        values = np.asarray(values, dtype=np.float64).ravel()
        if values.size != self._n_in:
            raise UnitError(
                self.name,
                "set",
                "error",
                self.time,
                f"{values.size} values given, {self._n_in} expected",
            )
        for block in self._in_blocks:
            part = values[block.positions]
            if block.kind == "integer":
                bad = np.flatnonzero(
                    (part != np.floor(part)) | (part < block.low) | (part > block.high)
                )
                if bad.size:
                    raise self.call_error(
                        block.function,
                        3,
                        f"input '{block.names[bad[0]]}' = {part[bad[0]]!r} is not an integer "
                        f"in [{block.low}, {block.high}]",
                    )
            elif block.kind == "boolean":
                part = part != 0.0
            if block.value_index is None:
                block.view[:] = part
            else:  # elements of FMI 3 arrays: the whole arrays are set
                block.view[block.value_index] = part
            status = block.call()
            if status > 1:
                raise self.call_error(block.function, status)

    def get_outputs(self, out: np.ndarray) -> None:
        ptr = self._out_ptrs.get(id(out))
        target = out
        if ptr is None:
            ptr, target = self._pointer(self._out_ptrs, out, self._n_out, "fmi2GetReal", True)
        status = self._get_real_c(self._cp, self._out_vr, self._n_real_out_c, ptr)
        if status > 1:
            raise self.call_error("fmi2GetReal", status)
        for block in self._tail_blocks:  # then the Integer and Boolean outputs, one call each
            status = block.call()
            if status > 1:
                raise self.call_error(block.function, status)
            if block.single is None:
                target[block.positions] = block.view
            else:  # one value (a status flag): a scalar store costs half a slice's
                target[block.single] = block.buffer[0]  # type: ignore[index]
        if target is not out:  # out could not be written directly: copy back
            out[...] = target.reshape(np.shape(out))
        # a float sum (no numpy warnings) is finite unless an output is not, or it overflows
        if not isfinite(sum(target.ravel().tolist())):
            error = self.output_error(target)
            if error is not None:
                raise error

    def _get_typed(self, out: np.ndarray) -> None:
        """Read outputs of several types, one call per type, into float64 ``out``."""
        if np.size(out) != self._n_out:
            raise UnitError(
                self.name,
                "get",
                "error",
                self.time,
                f"{np.size(out)} values given, {self._n_out} expected",
            )
        flat = np.empty(self._n_out)
        for block in self._out_blocks:
            status = block.call()
            if status > 1:
                raise self.call_error(block.function, status)
            part = block.view if block.value_index is None else block.view[block.value_index]
            if block.kind == "integer" and part.size:
                big = np.flatnonzero(np.abs(part.astype(object)) > EXACT_INTEGER_LIMIT)
                if big.size:
                    raise self.call_error(
                        block.function,
                        "ok",
                        f"output '{block.names[big[0]]}' = {part[big[0]]} is beyond "
                        f"2**53, which a float64 signal cannot carry exactly",
                    )
            flat[block.positions] = part
            if block.kind == "real" and not isfinite(sum(part.tolist())):
                bad = np.flatnonzero(~np.isfinite(part.astype(np.float64)))
                raise UnitError(
                    self.name,
                    block.function,
                    "ok",
                    self.time,
                    f"output '{block.names[bad[0]]}' = {float(part[bad[0]])} is not finite",
                )
        out[...] = flat.reshape(np.shape(out))

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        if not self.can_interpolate_inputs or not self._real_in.size:
            return
        if self._mixed_in:  # only the Real inputs have derivatives
            slopes = np.ascontiguousarray(np.asarray(slopes, dtype=np.float64)[self._real_in])
            status = self._set_input_derivatives_c(
                self._cp,
                self._real_in_vr,
                self._n_real_in_c,
                self._in_order,
                cast(slopes.ctypes.data, _DOUBLE_P),
            )
            if status > 1:
                raise self.call_error("fmi2SetRealInputDerivatives", status)
            return
        ptr = self._slope_ptrs.get(id(slopes))
        if ptr is None:
            ptr, slopes = self._pointer(
                self._slope_ptrs, slopes, self._n_in, "fmi2SetRealInputDerivatives", False
            )
        status = self._set_input_derivatives_c(
            self._cp, self._in_vr, self._n_in_c, self._in_order, ptr
        )
        if status > 1:
            raise self.call_error("fmi2SetRealInputDerivatives", status)

    def output_error(self, out: np.ndarray) -> UnitError | None:
        """The error of outputs ``out`` (``interface.output_names`` order) read with a
        status of at most fmi2Warning when one is NaN or infinite, naming the first; else
        None."""
        bad = np.flatnonzero(~np.isfinite(out))
        if not bad.size:
            return None
        name, value = self.interface.output_names[bad[0]], float(out.flat[bad[0]])
        return UnitError(
            self.name,
            f"{self.PREFIX}Get{self.SUFFIX[self._type[name]]}",
            "ok",
            self.time,
            f"output '{name}' = {value} is not finite",
        )


class NamedAccess:
    """Parameters, start values and any scalar variable by name (mixin of
    :class:`~orchestrator.cosim.fmu.FmuUnit`)."""

    def set_parameters(self, values: dict[str, object]) -> None:
        """Set parameters and start values now (instantiated state: a refused value fails
        before the run); :meth:`enter_initialization` sets them again in the phases the
        standard orders (after setup, and ``initial="exact"`` ones and inputs in
        initialisation mode)."""
        for name, value in values.items():
            problem = not_settable(self.variable(name))
            if problem:
                raise self.call_error("set", 3, problem)
            self._set_one(name, value)
            self._start_values[name] = value

    def set_value(self, name: str, value: object) -> None:
        """Set one input by name during the run (String and Binary connections)."""
        self._set_one(name, value)

    def _replay_start_values(self, in_initialization: bool) -> None:
        """Set the stored start values again: all of them before initialisation mode;
        in it only ``initial="exact"`` variables and inputs (what FMI allows there).

        Each was set alone when it was given (:meth:`set_parameters`: a refused value
        names its variable); here the scalars of each type go in one call, in the order
        they were given, and arrays and array elements one by one as before."""
        batches: dict[str, tuple[list[int], list[object], list[str]]] = {}
        for name, value in self._start_values.items():
            var = self.interface.variables[name]
            if in_initialization and not (var.initial == "exact" or var.causality == "input"):
                continue
            suffix = self.SUFFIX.get(var.type)
            if suffix is None or var.shape or var.element_of is not None:
                self._set_one(name, value)
                continue
            refs, converted, names = batches.setdefault(suffix, ([], [], []))
            refs.append(self._vr[name])
            converted.append(self.scalar_value(var, value))
            names.append(name)
        for suffix, (refs, converted, names) in batches.items():
            try:
                getattr(self.slave, f"set{suffix}")(refs, converted)
            except Exception as exc:
                raise self._failed_call(
                    f"{self.PREFIX}Set{suffix}", exc, f"setting {', '.join(names)} again"
                ) from exc

    def _set_one(self, name: str, value: object) -> None:
        """Set one variable: a scalar, an FMI 3 array (a list, nested by dimension or
        flat, of its size) or one element of an array (the array is read and set whole)."""
        var = self.variable(name)
        suffix = self.SUFFIX.get(var.type)
        function = f"{self.PREFIX}Set{suffix}"
        if suffix is None:
            raise self.call_error("set", 3, f"{name} is {var.type}: not settable")
        try:
            if var.shape:
                values = list(np.ravel(np.asarray(value, dtype=object)))
                size = int(np.prod(var.shape))
                if len(values) != size:
                    raise self.call_error(
                        "set", 3, f"{name} has {size} elements, {len(values)} values given"
                    )
                converted = [self.scalar_value(var, v) for v in values]
            elif var.element_of is not None:
                array, index = var.element_of
                converted = self.get_value(array)  # type: ignore[assignment]
                converted[index] = self.scalar_value(var, value)  # type: ignore[index]
            else:
                converted = [self.scalar_value(var, value)]
            getattr(self.slave, f"set{suffix}")([self._vr[name]], converted)
        except UnitError:
            raise
        except Exception as exc:
            raise self._failed_call(function, exc, f"{name} = {value!r}") from exc

    def scalar_value(self, var: Variable, value: object) -> object:
        """``value`` as fmpy's setter of ``var``'s type takes it; UnitError naming the
        variable when it cannot be (an integer out of range, a non-integral number)."""
        kind = var.kind
        if kind == "real":
            return float(value)  # type: ignore[arg-type]
        if kind == "integer":
            if isinstance(value, float) and not value.is_integer():
                raise self.call_error("set", 3, f"{var.name} is {var.type}, got {value!r}")
            number = int(value)  # type: ignore[call-overload]
            low, high = integer_range(var.type)
            if not low <= number <= high:
                raise self.call_error(
                    "set", 3, f"{var.name} = {number} is outside {var.type}'s [{low}, {high}]"
                )
            return number
        if kind == "boolean":
            return bool(value)
        if kind == "binary":
            return value if isinstance(value, bytes) else bytes.fromhex(str(value))
        return str(value)

    def get_value(self, name: str) -> object:
        """The current value of any variable, as a Python value of its type (float, int,
        bool, str; FMI 3 Binary as a hex string; an FMI 3 array as a flat list in the
        order of its value array, an array's element as a scalar)."""
        var = self.variable(name)
        suffix = self.SUFFIX.get(var.type)
        if suffix is None:
            raise self.call_error("get", 3, f"{name} is {var.type}: not readable")
        if var.element_of is not None:
            array, index = var.element_of
            return self.get_value(array)[index]  # type: ignore[index]
        getter = getattr(self.slave, f"get{suffix}")
        try:
            if var.shape:
                values = getter([self._vr[name]], nValues=int(np.prod(var.shape)))
            else:
                values = getter([self._vr[name]])[:1]
        except Exception as exc:
            raise self._failed_call(f"{self.PREFIX}Get{suffix}", exc, name) from exc
        typed = [python_value(var.kind, v) for v in values]
        return typed if var.shape else typed[0]


def python_value(kind: str, value: object) -> object:
    """A value fmpy read, as the Python value of its ``kind`` (Binary as hex text)."""
    if kind == "boolean":
        return bool(value)
    if kind == "integer":
        return int(value)  # type: ignore[call-overload]
    if isinstance(value, bytes):
        return value.hex() if kind == "binary" else value.decode(errors="replace")
    return value


def consecutive(positions: list[int]) -> np.ndarray | slice:
    """``positions`` as a slice when they are consecutive, else as an index array."""
    if positions == list(range(positions[0], positions[0] + len(positions))):
        return slice(positions[0], positions[0] + len(positions))
    return np.array(positions, dtype=np.intp)


def address(handle: object) -> int | None:
    """Address of a ctypes function handle (None: absent)."""
    return None if handle is None else cast(handle, c_void_p).value


__all__ = ["FmuHandles", "NamedAccess", "SignalAccess", "TypedBlock", "address"]

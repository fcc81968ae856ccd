"""FMI 2.0 co-simulation FMUs as master units, on fmpy.

This is the only module of kitecosim where FMI names appear. The stepping loop
uses a fast path: private handles of the FMU's C functions without ctypes
argument conversion (``argtypes`` unset; every argument is passed as a ready
ctypes value: the component pointer, ``size_t`` counts, preallocated value
reference arrays), and the ``double*`` of each value array computed once and
cached (the master passes the same buffers at every call). One set/get then
costs one foreign call and a dictionary look-up (about 0.4 us instead of
1.8 us through fmpy's declared prototypes and numpy's ``ctypes.data_as``).
"""

from __future__ import annotations

import itertools
import os
import shutil
import threading
from collections import deque
from collections.abc import Callable
from ctypes import POINTER, addressof, byref, c_double, c_int, c_size_t, c_uint, c_void_p, cast
from dataclasses import dataclass
from math import isfinite
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi2 import calloc as _calloc
from fmpy.fmi2 import free as _free
from fmpy.logging import addLoggerProxy

from orchestrator.cosim.units import Unit, UnitInterface, Variable
from orchestrator.errors import UnitError, UnitTerminated

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
_DISCARD = 2
_TERMINATED = c_int(3)  # fmi2StatusKind fmi2Terminated
_DOUBLE_P = POINTER(c_double)
_POINTER_CACHE_SIZE = 32  # value arrays whose pointer an instance remembers

# fmpy's native logger proxy (needed to format the variadic FMI 2 log call) keeps one
# Python callback for the whole process, so every instance logs through one dispatcher
# that routes by the componentEnvironment pointer, a key of _LOG_SINKS.
_LOG_SINKS: dict[int, Callable[[int, str], None]] = {}
_next_sink = itertools.count(1)

# Loading an FMU with fmpy is not thread-safe: the library is loaded after an
# os.chdir into its folder and a chdir back (the working directory is the process's:
# two threads loading at once leave each other in the wrong folder, or in one already
# deleted), and the model description is validated by lxml's XML Schema parser, which
# fails spuriously when two threads parse at once. Units of one process (a Dask worker
# with several threads) are therefore loaded one at a time; stepping is not serialised.
_LOAD_LOCK = threading.Lock()


def _dispatch(env, instance, status, category, message) -> None:  # noqa: ANN001
    sink = _LOG_SINKS.get(env or 0)
    if sink is not None:
        sink(int(status), message.decode(errors="replace") if message else "")


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def _load_slave(model_description: object, unzip_dir: str, name: str) -> FMU2Slave:
    """fmpy's FMU2Slave, loaded under the process's load lock; the working directory,
    which fmpy leaves in the library's folder when loading fails, is restored."""
    with _LOAD_LOCK:
        work_dir = os.getcwd()
        try:
            return FMU2Slave(
                guid=model_description.guid,  # type: ignore[attr-defined]
                unzipDirectory=unzip_dir,
                modelIdentifier=model_description.coSimulation.modelIdentifier,  # type: ignore[attr-defined]
                instanceName=name,
            )
        finally:
            os.chdir(work_dir)


def make_callbacks(sink: Callable[[int, str], None]) -> tuple[fmi2CallbackFunctions, int]:
    """FMI 2 callbacks whose log lines go to ``sink(status, text)``.

    Returns the callbacks and the sink key; pass the key to :func:`release_callbacks`
    when the instance is freed.
    """
    key = next(_next_sink)
    _LOG_SINKS[key] = sink
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_free)
    callbacks.componentEnvironment = key
    addLoggerProxy(byref(callbacks))  # formats the variadic FMI 2 log call in C
    return callbacks, key


def release_callbacks(key: int) -> None:
    """Stop routing log lines to the sink registered under ``key``."""
    _LOG_SINKS.pop(key, None)


def read_interface(model_description: object) -> UnitInterface:
    """Variables, inputs, outputs and direct feedthrough of an fmpy model description."""
    md = model_description
    variables: dict[str, Variable] = {}
    for v in md.modelVariables:
        variables[v.name] = Variable(
            name=v.name,
            causality=v.causality,
            type=v.type,
            unit=(v.unit or (v.declaredType.unit if v.declaredType else None) or ""),
            start=v.start,
        )
    inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.type == "Real"]
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    feedthrough: dict[str, set[str]] = {}
    for unknown in md.outputs:
        name = unknown.variable.name
        if unknown.dependencies is None:  # attribute missing: depends on every input
            feedthrough[name] = set(inputs)
        else:
            feedthrough[name] = {d.name for d in unknown.dependencies if d.causality == "input"}
    return UnitInterface(variables, inputs, outputs, feedthrough)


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
        ``unsigned int[n_in]`` of the connected inputs, ``[n_out]`` of every Real output.
    in_order : int
        ``int[n_in]`` of derivative orders (all 1).
    n_in, n_out : int
        Connected inputs, Real outputs.
    keep : tuple
        The ctypes arrays behind ``in_vr``, ``out_vr``, ``in_order``.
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
    keep: tuple


def _address(handle: object) -> int | None:
    """Address of a ctypes function handle (None: absent)."""
    return None if handle is None else cast(handle, c_void_p).value


class FmuUnit(Unit):
    """One instance of an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    name : str
        Instance name (used in messages and signal names ``name.variable``).
    path : Path
        The ``.fmu`` file.
    log_size : int
        How many log lines to keep for error messages.
    """

    def __init__(self, name: str, path: Path, log_size: int = 50) -> None:
        self.name = name
        self.path = Path(path)
        self._log_key = 0
        self._unzip_dir: str | None = extract(str(self.path))
        self.messages: deque[str] = deque(maxlen=log_size)
        self.time = 0.0
        try:
            with _LOAD_LOCK:
                self.model_description = read_model_description(self._unzip_dir)
            if self.model_description.coSimulation is None:
                raise UnitError(
                    name, "load", "error", 0.0, f"{self.path} is not a co-simulation FMU"
                )
            self.interface = read_interface(self.model_description)
            self._vr = {v.name: v.valueReference for v in self.model_description.modelVariables}
            self._type = {v.name: v.type for v in self.model_description.modelVariables}
            self.slave = _load_slave(self.model_description, self._unzip_dir, name)

            def _log(status: int, text: str) -> None:
                self.messages.append(f"[{_STATUS.get(status, status)}] {text}")

            self._callbacks, self._log_key = make_callbacks(_log)
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=False)
        except UnitError:
            self._cleanup_dir()
            raise
        except Exception as exc:
            self._cleanup_dir()
            raise UnitError(name, "fmi2Instantiate", "error", 0.0, f"{self.path}: {exc}") from exc
        self._component = self.slave.component
        self._cp = c_void_p(self._component)  # the component as a ready ctypes argument
        self._set_real_c = self._raw("fmi2SetReal")
        self._get_real_c = self._raw("fmi2GetReal")
        self._do_step_c = self._raw("fmi2DoStep")
        self._get_state_c = self._raw("fmi2GetFMUstate")
        self._set_state_c = self._raw("fmi2SetFMUstate")
        self._free_state_c = self._raw("fmi2FreeFMUstate")
        self._set_input_derivatives_c = self._raw("fmi2SetRealInputDerivatives")
        self._get_boolean_status_c = self._raw("fmi2GetBooleanStatus")
        for function, handle in (
            ("fmi2SetReal", self._set_real_c),
            ("fmi2GetReal", self._get_real_c),
            ("fmi2DoStep", self._do_step_c),
        ):
            if handle is None:
                self.close()
                raise UnitError(name, "load", "error", 0.0, f"{self.path} lacks {function}")
        # per direction, id(array) -> double* to its data; _keep holds the arrays,
        # so that their ids and memory stay valid while their entries live
        self._in_ptrs: dict[int, object] = {}
        self._out_ptrs: dict[int, object] = {}
        self._slope_ptrs: dict[int, object] = {}
        self._keep: dict[int, np.ndarray] = {}
        self.can_interpolate_inputs = bool(
            self.model_description.coSimulation.canInterpolateInputs
            and self._set_input_derivatives_c is not None
        )
        self.can_save_state = bool(self.model_description.coSimulation.canGetAndSetFMUstate)
        self.select_inputs(self.interface.input_names)
        n_out = len(self.interface.output_names)
        self._out_vr = (c_uint * n_out)(*[self._vr[n] for n in self.interface.output_names])
        self._n_out = n_out
        self._n_out_c = c_size_t(n_out)

    # -- helpers --------------------------------------------------------------

    def _cleanup_dir(self) -> None:
        release_callbacks(getattr(self, "_log_key", 0))
        if self._unzip_dir:
            shutil.rmtree(self._unzip_dir, ignore_errors=True)
            self._unzip_dir = None

    def _failed_call(self, function: str, exc: Exception, what: str = "") -> UnitError:
        """The UnitError of an fmpy call that raised: an FMI status from fmpy is reported
        once, as the status, with the FMU's log; any other exception by its text."""
        if isinstance(exc, FMICallException):
            return self.call_error(function, exc.status, what)
        return self.call_error(function, 3, f"{what}: {exc}" if what else str(exc))

    def call_error(self, function: str, status: int | str, detail: str = "") -> UnitError:
        """The UnitError of a failed call of ``function`` with FMI ``status`` at the unit's
        time: ``detail`` and the FMU's log lines (also for calls a native kernel made)."""
        log = " | ".join(self.messages)
        text = "; ".join(t for t in (detail, log) if t)
        return UnitError(self.name, function, _STATUS.get(status, str(status)), self.time, text)

    def step_error(self, status: int) -> UnitError | UnitTerminated:
        """What a ``fmi2DoStep`` that returned ``status`` (> fmi2Warning) means: the FMU's
        request to end the simulation (``fmi2Discard`` and ``fmi2Terminated`` true, asked of
        the FMU now), or the failure (also for steps a native kernel made)."""
        if status == _DISCARD and self.requested_termination():
            return UnitTerminated(self.name, self.time, " | ".join(self.messages))
        return self.call_error("fmi2DoStep", status)

    def requested_termination(self) -> bool:
        """True when ``fmi2GetBooleanStatus(fmi2Terminated)`` answers fmi2True with a status
        of at most fmi2Warning (an FMU without the function, or refusing the inquiry: False)."""
        if self._get_boolean_status_c is None:
            return False
        logged = list(self.messages)
        value = c_int(0)
        status = self._get_boolean_status_c(self._cp, _TERMINATED, byref(value))
        if status > 1:  # an FMU that cannot answer: its complaint is not the step's log
            self.messages.clear()
            self.messages.extend(logged)
            return False
        return value.value != 0

    def output_error(self, out: np.ndarray) -> UnitError | None:
        """The error of Real outputs ``out`` (``interface.output_names`` order) read with a
        status of at most fmi2Warning when one is NaN or infinite, naming the first; else
        None."""
        bad = np.flatnonzero(~np.isfinite(out))
        if not bad.size:
            return None
        name, value = self.interface.output_names[bad[0]], float(out.flat[bad[0]])
        return UnitError(
            self.name, "fmi2GetReal", "ok", self.time, f"output '{name}' = {value} is not finite"
        )

    def _raw(self, function: str) -> object | None:
        """A private handle of ``function`` in the FMU's library, or None if absent.

        It returns an ``int`` status and has no ``argtypes``: callers pass
        ctypes values of the prototype's exact types (``c_void_p`` component,
        ``c_size_t`` counts, arrays and pointers, ``c_double`` reals, ``int``
        for ``fmi2Boolean``), which ctypes then hands over unconverted.
        fmpy's own handles (with their prototypes) are left as they are.
        """
        try:
            handle = self.slave.dll[function]
        except AttributeError:
            return None
        handle.restype = c_int
        handle.argtypes = None
        return handle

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

    def variable(self, name: str) -> Variable:
        """The variable ``name``; UnitError if the FMU has none of that name."""
        try:
            return self.interface.variables[name]
        except KeyError:
            raise UnitError(
                self.name, "lookup", "error", self.time, f"no variable '{name}'"
            ) from None

    def native_handles(self) -> FmuHandles:
        """The instance's FMI functions and value-reference arrays for a native kernel."""
        return FmuHandles(
            component=self._cp.value,  # type: ignore[arg-type]
            set_real=_address(self._set_real_c),  # type: ignore[arg-type]
            get_real=_address(self._get_real_c),  # type: ignore[arg-type]
            do_step=_address(self._do_step_c),  # type: ignore[arg-type]
            get_state=_address(self._get_state_c),
            set_state=_address(self._set_state_c),
            free_state=_address(self._free_state_c),
            set_input_derivatives=(
                _address(self._set_input_derivatives_c) if self.can_interpolate_inputs else None
            ),
            in_vr=addressof(self._in_vr),
            out_vr=addressof(self._out_vr),
            in_order=addressof(self._in_order),
            n_in=self._n_in,
            n_out=self._n_out,
            keep=(self._in_vr, self._out_vr, self._in_order),
        )

    # -- Unit contract ----------------------------------------------------------

    def select_inputs(self, names: list[str]) -> None:
        for n in names:
            if self.variable(n).causality != "input" or self._type[n] != "Real":
                raise UnitError(
                    self.name, "connect", "error", self.time, f"'{n}' is not a Real input"
                )
        self.connected_inputs = list(names)
        self._in_vr = (c_uint * len(names))(*[self._vr[n] for n in names])
        self._n_in = len(names)
        self._in_order = (c_int * len(names))(*([1] * len(names)))
        self._n_in_c = c_size_t(len(names))
        # cached input pointers were checked against the previous input count
        getattr(self, "_in_ptrs", {}).clear()
        getattr(self, "_slope_ptrs", {}).clear()

    def set_parameters(self, values: dict[str, object]) -> None:
        for name, value in values.items():
            self._set_one(name, value)

    def _set_one(self, name: str, value: object) -> None:
        var = self.variable(name)
        vr = [self._vr[name]]
        try:
            if var.type == "Real":
                self.slave.setReal(vr, [float(value)])
            elif var.type == "Integer":
                self.slave.setInteger(vr, [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            else:
                self.slave.setString(vr, [str(value)])
        except Exception as exc:
            raise self._failed_call(f"fmi2Set{var.type}", exc, f"{name} = {value!r}") from exc

    def initialize(self, start_time: float) -> None:
        self.enter_initialization(start_time)
        self.exit_initialization()

    def enter_initialization(self, start_time: float) -> None:
        """Set up the experiment at ``start_time`` [s] and enter initialisation mode.

        Inputs may then be set and outputs read (the initial values) before
        :meth:`exit_initialization`; :meth:`initialize` does both at once.
        """
        self.time = start_time
        for function, call in (
            ("fmi2SetupExperiment", lambda: self.slave.setupExperiment(startTime=start_time)),
            ("fmi2EnterInitializationMode", self.slave.enterInitializationMode),
        ):
            try:
                call()
            except Exception as exc:
                raise self._failed_call(function, exc) from exc

    def exit_initialization(self) -> None:
        """Leave initialisation mode (after :meth:`enter_initialization`)."""
        try:
            self.slave.exitInitializationMode()
        except Exception as exc:
            raise self._failed_call("fmi2ExitInitializationMode", exc) from exc

    def set_inputs(self, values: np.ndarray) -> None:
        ptr = self._in_ptrs.get(id(values))
        if ptr is None:
            ptr, values = self._pointer(self._in_ptrs, values, self._n_in, "fmi2SetReal", False)
        status = self._set_real_c(self._cp, self._in_vr, self._n_in_c, ptr)
        if status > 1:
            raise self.call_error("fmi2SetReal", status)

    def get_outputs(self, out: np.ndarray) -> None:
        ptr = self._out_ptrs.get(id(out))
        target = out
        if ptr is None:
            ptr, target = self._pointer(self._out_ptrs, out, self._n_out, "fmi2GetReal", True)
        status = self._get_real_c(self._cp, self._out_vr, self._n_out_c, ptr)
        if status > 1:
            raise self.call_error("fmi2GetReal", status)
        if target is not out:  # out could not be written directly: copy back
            out[...] = target.reshape(np.shape(out))
        # a float sum (no numpy warnings) is finite unless an output is not, or it overflows
        if not isfinite(sum(target.ravel().tolist())):
            error = self.output_error(target)
            if error is not None:
                raise error

    def set_input_slopes(self, slopes: np.ndarray) -> None:
        if not self.can_interpolate_inputs or not self._n_in:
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

    def do_step(self, time: float, step: float) -> None:
        self.time = time
        # noSetFMUStatePriorToCurrentPoint = fmi2True (1): the master never goes back
        # past the current point (rollback restores the state saved at it)
        status = self._do_step_c(self._cp, c_double(time), c_double(step), 1)
        if status > 1:
            raise self.step_error(status)
        self.time = time + step

    def get_value(self, name: str) -> object:
        var = self.variable(name)
        vr = [self._vr[name]]
        try:
            if var.type == "Real":
                return self.slave.getReal(vr)[0]
            if var.type == "Integer":
                return self.slave.getInteger(vr)[0]
            if var.type == "Boolean":
                return bool(self.slave.getBoolean(vr)[0])
            return self.slave.getString(vr)[0].decode()
        except Exception as exc:
            raise self._failed_call(f"fmi2Get{var.type}", exc, name) from exc

    def get_state(self) -> object:
        if self._get_state_c is None:
            raise self.call_error("fmi2GetFMUstate", 3, "the FMU does not export fmi2GetFMUstate")
        state = c_void_p()  # NULL: the FMU allocates (no buffer reuse: not every FMU frees)
        status = self._get_state_c(self._cp, byref(state))
        if status > 1:
            raise self.call_error("fmi2GetFMUstate", status)
        return (state, self.time)

    def set_state(self, token: object) -> None:
        state, time = token  # type: ignore[misc]
        if self._set_state_c is None:
            raise self.call_error("fmi2SetFMUstate", 3, "the FMU does not export fmi2SetFMUstate")
        status = self._set_state_c(self._cp, state)
        if status > 1:
            raise self.call_error("fmi2SetFMUstate", status)
        self.time = time
        # what the FMU logged after that state belongs to a step now undone: a retried step
        # that fails again reports its own log, not every attempt's
        self.messages.clear()

    def free_state(self, token: object) -> None:
        state, _ = token  # type: ignore[misc]
        if self._free_state_c is None:
            raise self.call_error("fmi2FreeFMUstate", 3, "the FMU does not export fmi2FreeFMUstate")
        status = self._free_state_c(self._cp, byref(state))
        if status > 1:
            raise self.call_error("fmi2FreeFMUstate", status)

    def reset(self) -> None:
        """Back to the instantiated state with default values (reuse between runs)."""
        try:
            self.slave.reset()
        except Exception as exc:
            raise self._failed_call("fmi2Reset", exc) from exc
        self.messages.clear()
        self.time = 0.0

    def terminate(self) -> None:
        try:
            self.slave.terminate()
        except Exception as exc:
            raise self._failed_call("fmi2Terminate", exc) from exc

    def close(self) -> None:
        if getattr(self, "slave", None) is not None and self._unzip_dir is not None:
            try:
                self.slave.freeInstance()
            finally:
                self._cleanup_dir()
        self.slave = None


__all__ = ["FmuUnit", "read_interface"]

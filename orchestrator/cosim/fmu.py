"""FMI 2.0 co-simulation FMUs as master units, on fmpy (FMI 3.0: :mod:`.fmu3`).

This module and :mod:`.fmu3` are the only ones of kitecosim where FMI names appear.
:func:`open_fmu` reads an FMU's modelDescription (fmpy's XML validation: a warning by
default, an error with ``strict``), refuses what kitecosim cannot run by name (FMI 1.0,
model exchange or scheduled execution only) and opens an :class:`FmuUnit` (FMI 2.0) or an
:class:`~orchestrator.cosim.fmu3.Fmu3Unit`.

Variables of every type are read and written with their own FMI function: the numeric
ones (Real, Integer, Enumeration, Boolean) are the unit's signals, carried as float64
(:mod:`~orchestrator.cosim.units`); Strings are read by name. Values are set in the phase
the standard allows: the scenario's values once right after instantiation (so that a
refused value fails before the run starts), again after ``fmi2SetupExperiment``, and
those with ``initial="exact"`` and the inputs once more in initialisation mode (some FMUs
only take values from one of those phases on).

The stepping loop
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
from ctypes import byref, c_double, c_int, c_size_t, c_uint, c_void_p
from pathlib import Path

import numpy as np
from fmpy import extract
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

from orchestrator.cosim.fmi_description import (
    LOAD_LOCK,
    load_description,
    read_description,
    read_interface,
    refusal,
    validation_warning,
)
from orchestrator.cosim.fmi_values import FmuHandles, NamedAccess, SignalAccess, TypedBlock
from orchestrator.cosim.units import Unit, Variable
from orchestrator.errors import UnitError, UnitTerminated

#: the names of FMI's status codes (fmi2Status, fmi3Status)
STATUS_NAMES = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}
DISCARD = 2
FATAL = 4
_TERMINATED = c_int(3)  # fmi2StatusKind fmi2Terminated

# fmpy's native logger proxy (needed to format the variadic FMI 2 log call) keeps one
# Python callback for the whole process, so every instance logs through one dispatcher
# that routes by the componentEnvironment pointer, a key of _LOG_SINKS.
_LOG_SINKS: dict[int, Callable[[int, str], None]] = {}
_next_sink = itertools.count(1)


def _dispatch(env, instance, status, category, message) -> None:  # noqa: ANN001
    sink = _LOG_SINKS.get(env or 0)
    if sink is not None:
        sink(int(status), message.decode(errors="replace") if message else "")


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)


def load_slave(
    model_description: object, unzip_dir: str, name: str, slave_class: type = FMU2Slave
) -> object:
    """fmpy's ``slave_class`` (FMU2Slave, FMU3Slave), loaded under the process's load lock;
    the working directory, which fmpy leaves in the library's folder when loading fails,
    is restored."""
    with LOAD_LOCK:
        work_dir = os.getcwd()
        try:
            return slave_class(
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


#: FMUs declaring canBeInstantiatedOnlyOncePerProcess, instantiated now: (identifier,
#: token) -> the unit's name
_ONCE_PER_PROCESS: dict[tuple[str, str], str] = {}
#: the extracted folder of each FMU file in use, by its path and version: [folder, users].
#: The instances of one FMU share one folder, so that its library is loaded once: one copy
#: of its code for all of them (a copy each makes the cost per unit grow with their number,
#: ``bench/scaling.py``); the folder is removed with its last user
_EXTRACTED: dict[tuple[str, int, int], list] = {}
_EXTRACTED_LOCK = threading.Lock()


def acquire_extraction(path: Path) -> str:
    """The folder ``path`` (an FMU) is extracted into, shared by its live instances."""
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    with _EXTRACTED_LOCK:
        entry = _EXTRACTED.get(key)
        if entry is None or not os.path.isdir(entry[0]):
            entry = _EXTRACTED[key] = [extract(str(path)), 0]
        entry[1] += 1
        return entry[0]


def release_extraction(folder: str) -> None:
    """One user less of an extracted folder; the last one removes it."""
    with _EXTRACTED_LOCK:
        for key, entry in _EXTRACTED.items():
            if entry[0] == folder:
                entry[1] -= 1
                if entry[1] > 0:
                    return
                del _EXTRACTED[key]
                break
    shutil.rmtree(folder, ignore_errors=True)


class FmuUnit(SignalAccess, NamedAccess, Unit):
    """One instance of an FMI 2.0 co-simulation FMU.

    Parameters
    ----------
    name : str
        Instance name (used in messages and signal names ``name.variable``).
    path : Path
        The ``.fmu`` file.
    log_size : int
        How many log lines to keep for error messages.
    strict : bool
        Refuse an FMU whose modelDescription fails fmpy's validation (else one warning).
    model_description : object, optional
        The FMU's fmpy model description, if already read (:func:`open_fmu`).
    """

    #: the FMI function prefix
    PREFIX = "fmi2"
    #: the FMI function suffix of each variable type (fmi2GetInteger for an Enumeration)
    SUFFIX: dict[str, str] = {
        "Real": "Real",
        "Integer": "Integer",
        "Enumeration": "Integer",
        "Boolean": "Boolean",
        "String": "String",
    }
    #: the C type of each numeric suffix's values
    CTYPE: dict[str, type] = {"Real": c_double, "Integer": c_int, "Boolean": c_int}
    #: the one type read and written through the fast path (double* straight to the FMU)
    FAST_TYPE = "Real"
    #: how the FMU-state functions spell "state" (fmi2GetFMUstate, fmi3GetFMUState)
    STATE = "state"

    def __init__(
        self,
        name: str,
        path: Path,
        log_size: int = 50,
        strict: bool = False,
        model_description: object | None = None,
    ) -> None:
        self.name = name
        self.path = Path(path)
        self._log_key = 0
        self._once_key: tuple[str, str] | None = None
        self._unzip_dir: str | None = None
        self.messages: deque[str] = deque(maxlen=log_size)
        self.time = 0.0
        self._start_values: dict[str, object] = {}
        #: the FMU answered fmi2Fatal: it is neither terminated nor freed (FMI forbids any
        #: further call), only its folder is removed on close
        self.fatal = False
        md = model_description or load_description(self.path, strict)
        problem = refusal(md, self.path)
        if problem:
            raise UnitError(name, "load", "error", 0.0, problem)
        self.model_description = md
        self._claim_once_per_process()
        self._unzip_dir = acquire_extraction(self.path)
        try:
            self.interface = read_interface(md)
            self._vr = {v.name: v.valueReference for v in md.modelVariables}
            self._type = {v.name: v.type for v in md.modelVariables}
            for element, var in self.interface.variables.items():  # FMI 3 array elements
                if var.element_of is not None:
                    self._vr[element] = self._vr[var.element_of[0]]
                    self._type[element] = var.type
            self._instantiate()
        except UnitError:
            self._cleanup_dir()
            raise
        except Exception as exc:
            self._cleanup_dir()
            raise UnitError(
                name, f"{self.PREFIX}Instantiate", "error", 0.0, f"{self.path}: {exc}"
            ) from exc
        self._component = self.slave.component
        self._cp = c_void_p(self._component)  # the component as a ready ctypes argument
        self._bind_functions()
        # per direction, id(array) -> double* to its data; _keep holds the arrays,
        # so that their ids and memory stay valid while their entries live
        self._in_ptrs: dict[int, object] = {}
        self._out_ptrs: dict[int, object] = {}
        self._slope_ptrs: dict[int, object] = {}
        self._keep: dict[int, np.ndarray] = {}
        cs = md.coSimulation
        self.can_interpolate_inputs = bool(
            getattr(cs, "canInterpolateInputs", False) and self._set_input_derivatives_c is not None
        )
        self.can_save_state = bool(
            getattr(cs, "canGetAndSetFMUstate", None) or getattr(cs, "canGetAndSetFMUState", None)
        )
        self.can_vary_step = bool(cs.canHandleVariableCommunicationStepSize)
        # a state passed back to GetFMUstate is overwritten in place (FMI 2.0 lets a master
        # pass one; ours copy one struct, models/common/kc_state.c): a kernel saving the
        # state at every step keeps one object. Other FMUs get a fresh one each time.
        self.overwrites_saved_state = md.generationTool == "kitecosim"
        self.select_inputs(self.interface.input_names)
        # the outputs by FMI function, Real ones first (one fmi2GetReal straight into the
        # signal vector; the kernels read them so too, kc_fmu_outputs.h)
        suffixes = list(dict.fromkeys(self.SUFFIX.values()))
        outputs = sorted(
            self.interface.output_names, key=lambda n: suffixes.index(self.SUFFIX[self._type[n]])
        )
        self.interface.output_names = outputs
        self._out_blocks = self.typed_blocks(outputs, "Get")
        real = [n for n in outputs if self._type[n] == self.FAST_TYPE]
        self._tail_blocks = [b for b in self._out_blocks if b.kind != "real"]
        self._out_vr = (c_uint * len(real))(*[self._vr[n] for n in real])
        self._n_out = len(outputs)
        self._n_real_out_c = c_size_t(len(real))

    # -- loading (FMI 2; fmu3.Fmu3Unit has its own) -----------------------------------

    def _claim_once_per_process(self) -> None:
        """Refuse a second live instance of an FMU that declares
        ``canBeInstantiatedOnlyOncePerProcess``."""
        cs = self.model_description.coSimulation  # type: ignore[attr-defined]
        if not getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False):
            return
        md = self.model_description
        key = (cs.modelIdentifier, str(getattr(md, "guid", None) or ""))
        other = _ONCE_PER_PROCESS.get(key)
        if other is not None:
            raise UnitError(
                self.name,
                "load",
                "error",
                0.0,
                f"{self.path} declares canBeInstantiatedOnlyOncePerProcess and is already "
                f"instantiated in this process as unit '{other}'",
            )
        _ONCE_PER_PROCESS[key] = self.name
        self._once_key = key

    def _instantiate(self) -> None:
        """Load the library and instantiate (``self.slave``), logging to ``messages``."""
        self.slave = load_slave(self.model_description, self._unzip_dir, self.name)

        def _log(status: int, text: str) -> None:
            self.messages.append(f"[{STATUS_NAMES.get(status, status)}] {text}")

        self._callbacks, self._log_key = make_callbacks(_log)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=False)

    def _bind_functions(self) -> None:
        """The raw handles of the FMI functions the stepping calls."""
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
                raise UnitError(self.name, "load", "error", 0.0, f"{self.path} lacks {function}")

    # -- helpers --------------------------------------------------------------

    def _cleanup_dir(self) -> None:
        release_callbacks(getattr(self, "_log_key", 0))
        if getattr(self, "_once_key", None) is not None:
            _ONCE_PER_PROCESS.pop(self._once_key, None)  # type: ignore[arg-type]
            self._once_key = None
        if self._unzip_dir:
            release_extraction(self._unzip_dir)
            self._unzip_dir = None

    def _failed_call(self, function: str, exc: Exception, what: str = "") -> UnitError:
        """The UnitError of an fmpy call that raised: an FMI status from fmpy is reported
        once, as the status, with the FMU's log; any other exception by its text."""
        if isinstance(exc, FMICallException):
            return self.call_error(function, getattr(exc, "status", 3), what)
        return self.call_error(function, 3, f"{what}: {exc}" if what else str(exc))

    def call_error(self, function: str, status: int | str, detail: str = "") -> UnitError:
        """The UnitError of a failed call of ``function`` with FMI ``status`` at the unit's
        time: ``detail`` and the FMU's log lines (also for calls a native kernel made)."""
        if status == FATAL:  # FMI: no further call may be made to the FMU, not even free
            self.fatal = True
        log = " | ".join(self.messages)
        text = "; ".join(t for t in (detail, log) if t)
        return UnitError(
            self.name, function, STATUS_NAMES.get(status, str(status)), self.time, text
        )

    def step_error(self, status: int) -> UnitError | UnitTerminated:
        """What a ``fmi2DoStep`` that returned ``status`` (> fmi2Warning) means: the FMU's
        request to end the simulation (``fmi2Discard`` and ``fmi2Terminated`` true, asked of
        the FMU now), or the failure (also for steps a native kernel made)."""
        if status == DISCARD and self.requested_termination():
            return UnitTerminated(self.name, self.time, " | ".join(self.messages))
        return self.call_error(f"{self.PREFIX}DoStep", status)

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

    def variable(self, name: str) -> Variable:
        """The variable ``name``; UnitError if the FMU has none of that name."""
        try:
            return self.interface.variables[name]
        except KeyError:
            raise UnitError(
                self.name, "lookup", "error", self.time, f"no variable '{name}'"
            ) from None

    # -- Unit contract ----------------------------------------------------------

    def initialize(self, start_time: float) -> None:
        self.enter_initialization(start_time)
        self.exit_initialization()

    def enter_initialization(self, start_time: float) -> None:
        """Set up the experiment at ``start_time`` [s] and enter initialisation mode,
        setting the start values in each phase (see :meth:`set_parameters`).

        Inputs may then be set and outputs read (the initial values) before
        :meth:`exit_initialization`; :meth:`initialize` does both at once.
        """
        self.time = start_time
        try:
            self.slave.setupExperiment(startTime=start_time)
        except Exception as exc:
            raise self._failed_call("fmi2SetupExperiment", exc) from exc
        self._replay_start_values(in_initialization=False)
        try:
            self.slave.enterInitializationMode()
        except Exception as exc:
            raise self._failed_call("fmi2EnterInitializationMode", exc) from exc
        self._replay_start_values(in_initialization=True)

    def exit_initialization(self) -> None:
        """Leave initialisation mode (after :meth:`enter_initialization`)."""
        try:
            self.slave.exitInitializationMode()
        except Exception as exc:
            raise self._failed_call(f"{self.PREFIX}ExitInitializationMode", exc) from exc

    def do_step(self, time: float, step: float) -> None:
        self.time = time
        # noSetFMUStatePriorToCurrentPoint = fmi2True (1): the master never goes back
        # past the current point (rollback restores the state saved at it)
        status = self._do_step_c(self._cp, c_double(time), c_double(step), 1)
        if status > 1:
            raise self.step_error(status)
        self.time = time + step

    def _refuse_after_fatal(self, function: str) -> None:
        """An FMU that answered fmi2Fatal takes no further call: UnitError instead."""
        if self.fatal:
            raise UnitError(
                self.name, function, "fatal", self.time, "not called: the FMU answered fatal"
            )

    def get_state(self) -> object:
        self._refuse_after_fatal(f"{self.PREFIX}GetFMU{self.STATE}")
        if self._get_state_c is None:
            raise self.call_error(
                f"{self.PREFIX}GetFMU{self.STATE}",
                3,
                f"the FMU does not export {self.PREFIX}GetFMU{self.STATE}",
            )
        state = c_void_p()  # NULL: the FMU allocates (no buffer reuse: not every FMU frees)
        status = self._get_state_c(self._cp, byref(state))
        if status > 1:
            raise self.call_error(f"{self.PREFIX}GetFMU{self.STATE}", status)
        return (state, self.time)

    def set_state(self, token: object) -> None:
        state, time = token  # type: ignore[misc]
        self._refuse_after_fatal(f"{self.PREFIX}SetFMU{self.STATE}")
        if self._set_state_c is None:
            raise self.call_error(
                f"{self.PREFIX}SetFMU{self.STATE}",
                3,
                f"the FMU does not export {self.PREFIX}SetFMU{self.STATE}",
            )
        status = self._set_state_c(self._cp, state)
        if status > 1:
            raise self.call_error(f"{self.PREFIX}SetFMU{self.STATE}", status)
        self.time = time
        # what the FMU logged after that state belongs to a step now undone: a retried step
        # that fails again reports its own log, not every attempt's
        self.messages.clear()

    def free_state(self, token: object) -> None:
        state, _ = token  # type: ignore[misc]
        if self.fatal:  # its memory is the FMU's, which takes no call any more
            return
        if self._free_state_c is None:
            raise self.call_error(
                f"{self.PREFIX}FreeFMU{self.STATE}",
                3,
                f"the FMU does not export {self.PREFIX}FreeFMU{self.STATE}",
            )
        status = self._free_state_c(self._cp, byref(state))
        if status > 1:
            raise self.call_error(f"{self.PREFIX}FreeFMU{self.STATE}", status)

    def reset(self) -> None:
        """Back to the instantiated state with default values (reuse between runs)."""
        self._refuse_after_fatal(f"{self.PREFIX}Reset")
        try:
            self.slave.reset()
        except Exception as exc:
            raise self._failed_call(f"{self.PREFIX}Reset", exc) from exc
        self.messages.clear()
        self._start_values.clear()
        self.time = 0.0

    def terminate(self) -> None:
        if self.fatal:
            return
        try:
            self.slave.terminate()
        except Exception as exc:
            raise self._failed_call(f"{self.PREFIX}Terminate", exc) from exc

    def close(self) -> None:
        if getattr(self, "fatal", False):
            self._cleanup_dir()  # the library stays loaded: freeing a fatal FMU may crash
            self.slave = None
            return
        if getattr(self, "slave", None) is not None and self._unzip_dir is not None:
            try:
                self.slave.freeInstance()
            finally:
                self._cleanup_dir()
        else:
            self._cleanup_dir()
        self.slave = None


def open_fmu(name: str, path: Path, strict: bool = False, log_size: int = 50) -> FmuUnit:
    """The unit of an FMI 2.0 or 3.0 co-simulation FMU (:class:`FmuUnit` or
    :class:`~orchestrator.cosim.fmu3.Fmu3Unit`, by the modelDescription's fmiVersion).

    Raises
    ------
    ScenarioError
        The FMU cannot be read, or (``strict``) its description fails validation, naming
        the file (:func:`read_description`).
    UnitError
        The FMU is refused by name (FMI 1.0, no co-simulation) or fails to instantiate.
    """
    md = load_description(path, strict)  # read once; the unit refuses what it cannot run
    if str(md.fmiVersion).startswith("3."):  # type: ignore[attr-defined]
        from orchestrator.cosim.fmu3 import Fmu3Unit

        return Fmu3Unit(name, path, log_size=log_size, model_description=md)
    return FmuUnit(name, path, log_size=log_size, model_description=md)


__all__ = [
    "DISCARD",
    "FATAL",
    "STATUS_NAMES",
    "FmuHandles",
    "FmuUnit",
    "TypedBlock",
    "load_description",
    "open_fmu",
    "read_description",
    "read_interface",
    "refusal",
    "validation_warning",
]

"""FMI 3.0 co-simulation FMUs as master units, on fmpy's FMU3Slave.

:class:`Fmu3Unit` is :class:`~orchestrator.cosim.fmu.FmuUnit` with FMI 3.0's calls: the
same typed signals (Float32/64, Int8 ... UInt64, Boolean, and Enumerations through
``fmi3GetInt64``; Strings and Binaries by name), the same phases for start values (after
instantiation, and ``initial="exact"`` ones and inputs again in initialisation mode), the
same state save and restore for rollback. Differences the standard makes:

- no ``fmi2SetupExperiment``: the start time goes with ``fmi3EnterInitializationMode``;
- ``fmi3DoStep`` reports a request to end the simulation by its ``terminateSimulation``
  argument. With fmi3OK the step is done: the master arrives at its end, records it and
  ends the run with status ``terminated`` (:meth:`termination_request`), as fmpy does;
  with fmi3Discard the run ends at the step's start, as for FMI 2;
- the FMU is instantiated without event mode and without early return (a step that
  returns early anyway is taken as done: the master keeps its fixed grid);
- FMI 3.0 has no input derivatives: inputs are held over a step.

Arrays (FMI 3 ``Dimension``, fixed sizes) of a numeric type are signals element by element
(:func:`~orchestrator.cosim.fmi_description.array_elements`); Clocks are refused (they need
event mode).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from ctypes import (
    byref,
    c_bool,
    c_double,
    c_float,
    c_int8,
    c_int16,
    c_int32,
    c_int64,
    c_uint8,
    c_uint16,
    c_uint32,
    c_uint64,
)

import numpy as np
from fmpy.fmi3 import FMU3Slave

from orchestrator.cosim.fmu import DISCARD, STATUS_NAMES, FmuUnit, TypedBlock, load_slave
from orchestrator.errors import UnitError, UnitTerminated

_INTEGER_TYPES = [f"{s}Int{b}" for s in ("", "U") for b in (8, 16, 32, 64)]


class Fmu3Unit(FmuUnit):
    """One instance of an FMI 3.0 co-simulation FMU (parameters as :class:`FmuUnit`)."""

    PREFIX = "fmi3"
    SUFFIX = {
        "Float64": "Float64",
        "Float32": "Float32",
        **{t: t for t in _INTEGER_TYPES},
        "Enumeration": "Int64",
        "Boolean": "Boolean",
        "String": "String",
        "Binary": "Binary",
    }
    CTYPE = {
        "Float64": c_double,
        "Float32": c_float,
        "Int8": c_int8,
        "UInt8": c_uint8,
        "Int16": c_int16,
        "UInt16": c_uint16,
        "Int32": c_int32,
        "UInt32": c_uint32,
        "Int64": c_int64,
        "UInt64": c_uint64,
        "Boolean": c_bool,
    }
    FAST_TYPE = "Float64"
    STATE = "State"

    def _instantiate(self) -> None:
        clocks = [v.name for v in self.model_description.modelVariables if v.type == "Clock"]
        if clocks:
            raise UnitError(
                self.name,
                "load",
                "error",
                0.0,
                f"{self.path} declares Clock variables ({', '.join(clocks[:3])}): clocks need "
                "event mode, which kitecosim does not use",
            )
        self.slave = load_slave(self.model_description, self._unzip_dir, self.name, FMU3Slave)

        def _log(environment: object, status: int, category: bytes, message: bytes) -> None:
            text = message.decode(errors="replace") if message else ""
            self.messages.append(f"[{STATUS_NAMES.get(status, status)}] {text}")

        self.slave.instantiate(
            loggingOn=False, eventModeUsed=False, earlyReturnAllowed=False, logMessage=_log
        )
        self._termination: str | None = None

    def _bind_functions(self) -> None:
        self._set_real_c = self._raw("fmi3SetFloat64")
        self._get_real_c = self._raw("fmi3GetFloat64")
        self._do_step_c = self._raw("fmi3DoStep")
        self._get_state_c = self._raw("fmi3GetFMUState")
        self._set_state_c = self._raw("fmi3SetFMUState")
        self._free_state_c = self._raw("fmi3FreeFMUState")
        self._set_input_derivatives_c = None  # FMI 3.0 has none
        self._get_boolean_status_c = None
        if self._do_step_c is None:
            self.close()
            raise UnitError(self.name, "load", "error", 0.0, f"{self.path} lacks fmi3DoStep")

    @property
    def native_capable(self) -> bool:
        """False: the native kernels call FMI 2.0 functions only."""
        return False

    def bound_call(self, block: TypedBlock) -> Callable[[], int]:
        # fmi3Get/Set<Type>(instance, vr, nvr, values, nValues): an array moves all its values
        return functools.partial(
            block.handle, self._cp, block.vr, block.n, block.buffer, block.n_values
        )


    def enter_initialization(self, start_time: float) -> None:
        """Enter initialisation mode at ``start_time`` [s] (FMI 3 has no setup call),
        setting the start values before it and the ``initial="exact"`` ones and inputs
        again in it."""
        self.time = start_time
        self._termination = None
        self._replay_start_values(in_initialization=False)
        try:
            self.slave.enterInitializationMode(startTime=start_time)
        except Exception as exc:
            raise self._failed_call("fmi3EnterInitializationMode", exc) from exc
        self._replay_start_values(in_initialization=True)

    def set_inputs(self, values: np.ndarray) -> None:
        self._set_typed(values)

    def get_outputs(self, out: np.ndarray) -> None:
        self._get_typed(out)

    def do_step(self, time: float, step: float) -> None:
        self.time = time
        event = c_bool(False)
        terminate = c_bool(False)
        early = c_bool(False)
        last_time = c_double(0.0)
        status = self._do_step_c(
            self._cp,
            c_double(time),
            c_double(step),
            c_bool(True),  # noSetFMUStatePriorToCurrentPoint: rollback only to a saved point
            byref(event),
            byref(terminate),
            byref(early),
            byref(last_time),
        )
        if status > 1:
            if status == DISCARD and terminate.value:
                raise UnitTerminated(self.name, self.time, " | ".join(self.messages))
            raise self.call_error("fmi3DoStep", status)
        self.time = time + step
        if terminate.value:  # a completed step that asks to end the run after it
            self._termination = " | ".join(self.messages)

    def termination_request(self) -> UnitTerminated | None:
        """The FMU's request, made by its last completed step, to end the run there
        (``terminateSimulation`` with fmi3OK), taken once; else None."""
        if self._termination is None:
            return None
        request = UnitTerminated(self.name, self.time, self._termination)
        self._termination = None
        return request

    def reset(self) -> None:
        super().reset()
        self._termination = None


__all__ = ["Fmu3Unit"]

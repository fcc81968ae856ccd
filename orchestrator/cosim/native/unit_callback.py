"""Python units called back from the Gauss-Seidel kernel (``gs_kernel.c``).

A Python unit the kernel has no C for (neither a function unit nor a built-in table
unit) is stepped through one ctypes callback, :data:`CALLBACK_TYPE`
``int callback(int unit, int call, double t, double h)``: ``call`` is
:data:`CALL_SET_INPUTS` (the kernel has gathered the unit's inputs into its buffer),
:data:`CALL_GET_OUTPUTS` or :data:`CALL_DO_STEP`, and the callback makes the unit's own
call (``set_inputs(in_buf)``, ``get_outputs(out)``, ``do_step(t, h)``) on the master's
buffers, as the Python path does. A call that raises returns :data:`CALL_FAILED`; the
exception is kept and the kernel's error (:meth:`UnitCallbacks.take_failure`) is that
exception, so the run ends as it does on the Python path.

Each call costs a foreign call back into the interpreter (about a microsecond more than
the Python path's direct call: ``bench/master_vs_libcosim.py`` prints it).
"""

from __future__ import annotations

from ctypes import CFUNCTYPE, c_double, c_int
from dataclasses import dataclass

import numpy as np

CALL_SET_INPUTS, CALL_GET_OUTPUTS, CALL_DO_STEP = 0, 1, 2  # KC_CALL_* in gs_kernel.c
CALL_FAILED = 3  # KC_ERROR: the call raised (the exception is kept)
#: ``int callback(int unit, int call, double t, double h)`` (kc_callback_fn in gs_kernel.c)
CALLBACK_TYPE = CFUNCTYPE(c_int, c_int, c_int, c_double, c_double)


@dataclass(frozen=True, eq=False)
class CallbackUnit:
    """A Python unit the kernel calls back, with the master's buffers for it."""

    unit: object
    in_buf: np.ndarray  # its inputs as set (the kernel gathers them)
    out: np.ndarray  # its slice of the signal vector


class UnitCallbacks:
    """The kernel's callback into the units of one system.

    Parameters
    ----------
    units : dict of int to CallbackUnit
        The called-back units by their index in the kernel's unit list.
    """

    def __init__(self, units: dict[int, CallbackUnit]) -> None:
        self._calls = {
            index: (c.unit.set_inputs, c.in_buf, c.unit.get_outputs, c.out, c.unit.do_step)  # type: ignore[attr-defined]
            for index, c in units.items()
        }
        self._failure: BaseException | None = None
        self.pointer = CALLBACK_TYPE(self._call)  # kept alive with this object

    def _call(self, index: int, call: int, time: float, step: float) -> int:
        set_inputs, in_buf, get_outputs, out, do_step = self._calls[index]
        try:
            if call == CALL_SET_INPUTS:
                set_inputs(in_buf)
            elif call == CALL_GET_OUTPUTS:
                get_outputs(out)
            else:
                do_step(time, step)
        except BaseException as exc:  # noqa: BLE001 - kept and raised by the kernel's caller
            self._failure = exc
            return CALL_FAILED
        return 0

    def take_failure(self) -> BaseException | None:
        """The exception of the call that failed the kernel's last run, once; or None."""
        failure, self._failure = self._failure, None
        return failure


__all__ = [
    "CALLBACK_TYPE",
    "CALL_DO_STEP",
    "CALL_FAILED",
    "CALL_GET_OUTPUTS",
    "CALL_SET_INPUTS",
    "CallbackUnit",
    "UnitCallbacks",
]

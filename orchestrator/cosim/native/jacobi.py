"""The native fast path of the master's Jacobi mode (``jacobi_kernel.c``).

:class:`JacobiKernel` binds the C kernel to a master's FMU units and buffers:
one :meth:`JacobiKernel.step` does, in one foreign call, what the Python
:class:`~orchestrator.cosim.algorithms.jacobi.Jacobi` does in ``transfer``,
``step_all`` and ``read_all`` (about 3 foreign calls per unit and step, plus
their Python frames): the same FMI calls, in the same order, on the same
buffers, so the results are bit-identical. With step retries (``save_states``)
the kernel also saves every unit's state before stepping, as ``step_all``
does, and keeps those states after a failed ``fmi2DoStep`` for the master's
rollback (:class:`~orchestrator.cosim.algorithms.native.NativeJacobi`).

It calls the FMUs through :meth:`orchestrator.cosim.fmu.FmuUnit.native_handles`
(component pointer, FMI function addresses, value reference arrays) and names
the FMI functions only to report a failed call as that module does.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Sequence
from ctypes import POINTER, byref, c_double, c_int, c_size_t, c_void_p

import numpy as np

from orchestrator.cosim.fmu import FmuUnit
from orchestrator.cosim.native import load_library
from orchestrator.cosim.native.unit_binding import (
    BUFFER_FIELDS,
    KcTypedOutputs,
    UnitBuffers,
    bind_buffers,
    bind_fmu,
)
from orchestrator.errors import UnitError, UnitTerminated

# the kernel's phases (KC_SET ... KC_GET in jacobi_kernel.c) and their FMI functions
PHASE_FUNCTIONS = (
    "fmi2SetReal",
    "fmi2GetFMUstate",
    "fmi2DoStep",
    "fmi2FreeFMUstate",
    "fmi2GetReal",
)
_DO_STEP = PHASE_FUNCTIONS.index("fmi2DoStep")
NONFINITE = 16  # KC_NONFINITE: an output read with fmi2OK is NaN or infinite


class KcUnit(ctypes.Structure):
    """One unit of the kernel (the layout of ``KcUnit`` in jacobi_kernel.c)."""

    _fields_ = [
        ("component", c_void_p),
        ("set_real", c_void_p),
        ("get_real", c_void_p),
        ("do_step", c_void_p),
        ("get_state", c_void_p),
        ("free_state", c_void_p),
        ("in_vr", c_void_p),
        ("out_vr", c_void_p),
        *BUFFER_FIELDS,
        ("state", c_void_p),
        ("typed", KcTypedOutputs),
    ]


class KcJacobi(ctypes.Structure):
    """The kernel's context (the layout of ``KcJacobi`` in jacobi_kernel.c)."""

    _fields_ = [
        ("units", POINTER(KcUnit)),
        ("n_units", c_size_t),
        ("y", c_void_p),
        ("save_states", c_int),
        ("failed_unit", c_int),
        ("phase", c_int),
        ("status", c_int),
    ]


class JacobiKernel:
    """The C Jacobi step bound to a master's FMU units and buffers.

    Build it with :meth:`build` (which returns None where the kernel cannot be
    used); the arrays given must stay allocated in place for the kernel's life
    (the master's ``y``, input buffers and output views are).

    Parameters
    ----------
    library : ctypes.CDLL
        The loaded ``jacobi_kernel`` library.
    units : sequence of UnitBuffers
        The FMU units and their buffers, in the master's evaluation order.
    y : ndarray
        The master's output vector.
    save_states : bool
        Save every unit's state at t before stepping (the master retries
        rejected steps): the states of a failed ``fmi2DoStep`` are then
        handed over by :meth:`take_states`.
    """

    def __init__(
        self,
        library: ctypes.CDLL,
        units: Sequence[UnitBuffers],
        y: np.ndarray,
        save_states: bool,
    ) -> None:
        self.units: list[FmuUnit] = [b.unit for b in units]  # type: ignore[misc]
        self.save_states = bool(save_states)
        self._keep: list[object] = [y]  # everything the C side points into
        self._outputs = [b.out for b in units]
        self._units = (KcUnit * len(self.units))()
        for slot, buffers in zip(self._units, units, strict=True):
            handles = buffers.unit.native_handles()  # type: ignore[attr-defined]
            bind_fmu(slot, handles, buffers, self._keep)
            bind_buffers(slot, buffers, y, self._keep)
            if self.save_states:
                slot.get_state = handles.get_state
                slot.free_state = handles.free_state
        self._ctx = KcJacobi(
            units=self._units,
            n_units=len(self.units),
            y=y.ctypes.data,
            save_states=int(self.save_states),
        )
        function = library.kc_jacobi_step
        function.restype = c_int
        function.argtypes = None  # arguments are passed as ready ctypes values
        self._call = functools.partial(function, byref(self._ctx))

    @classmethod
    def build(
        cls, units: Sequence[UnitBuffers], y: np.ndarray, save_states: bool
    ) -> JacobiKernel | str:
        """The kernel for these units, or why it does not apply (one line).

        It does not when a unit is not an :class:`FmuUnit` (exactly: a subclass may
        change the calls) or has typed inputs, when states are to be saved and a unit
        lacks ``fmi2GetFMUstate`` or ``fmi2SetFMUstate`` or ``fmi2FreeFMUstate`` (the
        Python path then reports it), or when the library cannot be built.
        Arguments as for the constructor.
        """
        if not units:
            return "the system has no units"
        for b in units:
            if type(b.unit) is not FmuUnit:
                return f"unit '{b.name}' is not an FMI 2.0 FMU ({type(b.unit).__name__})"
            if not b.unit.native_capable:  # type: ignore[attr-defined]
                return f"unit '{b.name}' has inputs that are not Real"
        if save_states:
            for b in units:
                handles = b.unit.native_handles()  # type: ignore[attr-defined]
                if None in (handles.get_state, handles.set_state, handles.free_state):
                    return f"unit '{b.name}' cannot save its state for step retries"
        library = load_library("jacobi_kernel")
        if library is None:
            return "the jacobi_kernel library could not be built"
        return cls(library, units, y, save_states)

    def step(self, t: float, h: float) -> bool:
        """One Jacobi step over [t, t + h] [s] of every unit; False if a unit failed.

        On success every unit's ``time`` is t + h (as after ``FmuUnit.do_step``);
        after a failure, :meth:`error` tells which unit and call.
        """
        if self._call(c_double(t), c_double(h)):
            return False
        t_next = t + h
        for unit in self.units:
            unit.time = t_next
        return True

    def error(self, t: float, h: float) -> UnitError | UnitTerminated:
        """The failure of the last :meth:`step` (at ``t``, over ``h``) as the Python path
        raises it.

        Sets the units' ``time`` as the Python path leaves it (units stepped
        before a failing ``fmi2DoStep`` are at t + h, the failing one at t) and
        builds the error with the failing unit's log lines
        (:meth:`FmuUnit.call_error`).
        """
        ctx = self._ctx
        index, phase = ctx.failed_unit, ctx.phase
        t_next = t + h
        for i, unit in enumerate(self.units):
            stepped = phase > _DO_STEP or (phase == _DO_STEP and i < index)
            unit.time = t_next if stepped else t
        unit = self.units[index]
        if phase == _DO_STEP:
            return unit.step_error(ctx.status)  # the FMU's request to terminate, or the failure
        if ctx.status == NONFINITE:
            return unit.output_error(self._outputs[index])  # type: ignore[return-value]
        return unit.call_error(PHASE_FUNCTIONS[phase], ctx.status)

    def take_states(self, t: float) -> dict[str, object]:
        """The states saved at ``t`` by a step whose ``fmi2DoStep`` failed, by unit name.

        Tokens of :meth:`FmuUnit.get_state`; the caller restores and frees them
        (the kernel forgets them). Empty unless states were saved and the
        failure was in ``fmi2DoStep`` (the kernel frees them otherwise).
        """
        if not self.save_states or self._ctx.phase != _DO_STEP:
            return {}
        states = {}
        for slot, unit in zip(self._units, self.units, strict=True):
            states[unit.name] = (c_void_p(slot.state), t)
            slot.state = None
        return states


__all__ = ["PHASE_FUNCTIONS", "JacobiKernel", "KcJacobi", "KcUnit"]

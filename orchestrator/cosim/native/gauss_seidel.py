"""The native fast path of the master's default (Gauss-Seidel) mode (``gs_kernel.c``).

:class:`GaussSeidelKernel` binds the C kernel to a master's units, buffers,
schedule, record and stop conditions (a :class:`GsSystem`): one
:meth:`GaussSeidelKernel.run` call does up to N communication steps, each what the
Python :class:`~orchestrator.cosim.algorithms.gauss_seidel.GaussSeidel` does (input
extrapolation, every unit's step, the point's schedule) followed by the run's
arrival (the record row, the stop conditions), with the same calls in the same
order on the same buffers, so the results are bit-identical. With
:attr:`GsSchedule.transfers` (every input set at the top of each step, every output read
after it, nothing else) it runs the Jacobi mode in the same way
(:class:`~orchestrator.cosim.algorithms.native.KernelJacobi`).

It applies when every unit is an :class:`~orchestrator.cosim.fmu.FmuUnit` or a
:class:`~orchestrator.cosim.function_unit.FunctionUnit` (a stateless unit whose outputs
a casadi Function computes: the kernel calls its generated C through casadi's function
ABI, :meth:`~orchestrator.cosim.function_unit.FunctionUnit.native_call`; see
:func:`function_unit_call`) or a built-in Python unit (``constant``,
``piecewise_linear``: a table in time the kernel interpolates as ``np.interp`` does,
:func:`table_unit_call`), every recorded signal is a Real output and, with
step retries, every unit can be rolled back (an FMU's state is saved in C before each
step, into the same state object where the FMU overwrites one; a Python unit must have
no state beyond its time and inputs); algebraic loops are solved in C as
:func:`orchestrator.cosim.loops.solve_loop` solves them (the same arithmetic);
otherwise :meth:`GaussSeidelKernel.build` returns None and the master keeps the
Python path. FMUs are called through
:meth:`~orchestrator.cosim.fmu.FmuUnit.native_handles`.

A function unit's failed evaluation inside the kernel (a non-zero status output, an
output that is not finite: :meth:`~orchestrator.cosim.function_block.FunctionBlock.failure`)
ends the run with the error the Python path raises, built from the unit's ``u`` and
``y`` as the kernel's call left them (:meth:`GaussSeidelKernel.error`).
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Sequence
from ctypes import (
    POINTER,
    byref,
    c_double,
    c_int,
    c_long,
    c_longlong,
    c_size_t,
    c_ssize_t,
    c_void_p,
)
from dataclasses import dataclass, field

import numpy as np

from orchestrator.cosim.fmu import FmuUnit
from orchestrator.cosim.function_unit import FunctionUnit
from orchestrator.cosim.loops import LoopState
from orchestrator.cosim.native import load_library, writeable_address
from orchestrator.cosim.native.casadi_native import CasadiBinding, call_failure
from orchestrator.cosim.native.kernel_reuse import same_calls
from orchestrator.cosim.native.unit_binding import (
    BUFFER_FIELDS,
    KcTypedOutputs,
    TableUnitCall,
    UnitBuffers,
    affine_steps,
    bind_buffers,
    bind_fmu,
    table_unit_call,
)
from orchestrator.cosim.native.unit_callback import CallbackUnit, UnitCallbacks
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.cosim.scenario import RunSettings
from orchestrator.errors import LoopError, UnitError, UnitTerminated

# return values and phases of kc_gs_run (gs_kernel.c)
BUDGET, END, STOP, FAILED = 0, 1, 2, 3
PHASE_FUNCTIONS = (
    "fmi2SetRealInputDerivatives",
    "fmi2DoStep",
    "fmi2SetReal",
    "fmi2GetReal",
    "fmi2GetFMUstate",  # KC_GS_GET_STATE (or the fmi2FreeFMUstate before it)
)
_DO_STEP, _LOOP = 1, 4  # KC_GS_DO_STEP, KC_GS_LOOP (PHASE_FUNCTIONS gives the others)
_FMU, _CASADI, _TABLE, _CALLBACK = 0, 1, 2, 3  # KC_KIND_* in gs_kernel.c
_ERROR = 3  # KC_ERROR: a function unit's casadi function returned non-zero
ACTION_GET, ACTION_SET_GET, ACTION_LOOP = 0, 1, 2  # KC_ACTION_* in gs_kernel.c
_SINGULAR = 2  # KC_LOOP_SINGULAR
NONFINITE = 16  # KC_NONFINITE: an FMU output read with fmi2OK is NaN or infinite


class KcLoop(ctypes.Structure):
    """One algebraic loop (``KcLoop`` in gs_kernel.c)."""

    _fields_ = [
        ("units", c_void_p),
        ("n_units", c_size_t),
        ("source_index", c_void_p),
        ("n", c_size_t),
        ("jacobian", c_void_p),
        ("inverse", c_void_p),
        ("has_inverse", c_int),
        ("work", c_void_p),
        ("iterations", c_void_p),
        ("n_iterations", c_long),
        ("residual", c_double),
        ("failed_iterations", c_int),
    ]


class KcGsUnit(ctypes.Structure):
    """One unit of the kernel (``KcGsUnit`` in gs_kernel.c)."""

    _fields_ = [
        ("kind", c_int),
        ("stale", c_int),
        ("component", c_void_p),
        ("set_real", c_void_p),
        ("get_real", c_void_p),
        ("do_step", c_void_p),
        ("set_derivatives", c_void_p),
        ("in_vr", c_void_p),
        ("in_order", c_void_p),
        ("out_vr", c_void_p),
        ("function", c_void_p),
        ("arg", c_void_p),
        ("res", c_void_p),
        ("iw", c_void_p),
        ("w", c_void_p),
        ("u", c_void_p),
        ("u_index", c_void_p),
        ("y_unit", c_void_p),
        ("status_index", c_ssize_t),
        *BUFFER_FIELDS,
        ("in_prev", c_void_p),
        ("in_slope", c_void_p),
        ("typed", KcTypedOutputs),
        ("time", c_double),
        ("table_times", c_void_p),
        ("table_values", c_void_p),
        ("n_points", c_size_t),
        ("callback", c_void_p),
        ("n_input_steps", c_size_t),
        ("step_position", c_void_p),
        ("step_kind", c_void_p),
        ("step_coefficients", c_void_p),
        ("get_state", c_void_p),
        ("free_state", c_void_p),
        ("reuse_state", c_int),
        ("state", c_void_p),
    ]


class KcGs(ctypes.Structure):
    """The kernel's context (``KcGs`` in gs_kernel.c)."""

    _fields_ = [
        ("units", POINTER(KcGsUnit)),
        ("loops", POINTER(KcLoop)),
        ("loop_tolerance", c_double),
        ("loop_max_iterations", c_int),
        ("y", c_void_p),
        ("order", c_void_p),
        ("n_order", c_size_t),
        ("reads", c_void_p),
        ("n_reads", c_size_t),
        ("actions", c_void_p),
        ("action_sets", c_void_p),
        ("n_actions", c_size_t),
        ("resets", c_void_p),
        ("n_resets", c_size_t),
        ("transfers", c_void_p),
        ("n_transfers", c_size_t),
        ("extrapolated", c_void_p),
        ("n_extrapolated", c_size_t),
        ("start_ns", c_longlong),
        ("step_ns", c_longlong),
        ("n_steps", c_long),
        ("record_every", c_long),
        ("times", c_void_p),
        ("rec", c_void_p),
        ("rec_idx", c_void_p),
        ("n_rec", c_size_t),
        ("stop_idx", c_void_p),
        ("stop_below", c_void_p),
        ("stop_above", c_void_p),
        ("n_stop", c_size_t),
        ("k", c_long),
        ("rows", c_long),
        ("stop_hit", c_int),
        ("failed_unit", c_int),
        ("phase", c_int),
        ("status", c_int),
        ("save_states", c_int),
    ]


@dataclass(frozen=True, eq=False)
class GsLoopPlan:
    """One algebraic loop for the kernel: its solver state and its units."""

    loop: LoopState  # source_index, jacobian, inverse, iterations: read and updated
    units: list[int]  # its units, as indices into GsSystem.units


@dataclass(frozen=True)
class GsSchedule:
    """The point's schedule as unit indices (into :attr:`GsSystem.units`).

    ``actions[i]`` is a unit (``action_kinds[i]`` :data:`ACTION_GET`: get its outputs;
    :data:`ACTION_SET_GET`: set its inputs first) or, for :data:`ACTION_LOOP`, the
    index of a loop in :attr:`GsSystem.loops`.
    """

    order: list[int]  # stepping order
    reads: list[int]  # units whose outputs without feedthrough are read first
    actions: list[int]
    action_kinds: list[int]
    resets: list[int]  # units whose inputs are set once more at the end of the point
    extrapolated: list[int]  # units whose input slopes are set before the step
    transfers: list[int] = field(default_factory=list)  # inputs set at each step's top


@dataclass(frozen=True, eq=False)
class GsRecord:
    """The run's record buffers and stop conditions, written in place by the kernel."""

    index: np.ndarray  # positions in y of the recorded signals
    values: np.ndarray  # rows x signals
    times: np.ndarray  # [s] per row
    stop_index: np.ndarray  # positions in y of the stop signals, in order
    stop_below: np.ndarray
    stop_above: np.ndarray


@dataclass(frozen=True)
class GsSettings:
    """The run's timing and loop solver settings."""

    clock: RunSettings  # the integer-nanosecond clock (start_ns, step_ns, point_time)
    n_steps: int
    record_every: int
    loop_tolerance: float
    loop_max_iterations: int
    save_states: bool = False  # step retries: every FMU's state saved before each step


@dataclass(frozen=True, eq=False)
class GsSystem:
    """Everything the kernel runs on; the arrays must stay allocated in place for the
    kernel's life (the master's do)."""

    units: Sequence[UnitBuffers]  # every unit of the master with its buffers
    loops: Sequence[GsLoopPlan]  # the algebraic loops to solve
    schedule: GsSchedule
    y: np.ndarray  # the master's signal vector
    record: GsRecord
    settings: GsSettings


@dataclass(frozen=True, eq=False)
class FunctionUnitCall:
    """A function unit as the kernel calls it.

    Attributes
    ----------
    unit : FunctionUnit
        The unit.
    binding : CasadiBinding
        Its compiled function bound to its own ``u``, parameters, tables and ``y``.
    u_index : ndarray
        Where each connected input goes in ``u``.
    status_index : int
        Position of the block's status output in ``y``; -1 when it has none.
    """

    unit: FunctionUnit
    binding: CasadiBinding
    u_index: np.ndarray
    status_index: int

    def error(self, status: int) -> UnitError:
        """The Python path's error for the kernel's failed evaluation with ``status``
        (:data:`_ERROR`: the function failed; else the block's failure at ``u``, ``y``),
        at the unit's time: what :meth:`FunctionUnit.evaluate` raises, wrapped as
        :meth:`PythonUnit.get_outputs` wraps it."""
        unit = self.unit
        try:
            if status == _ERROR:
                raise call_failure(self.binding.name)
            unit.block.raise_failure(unit.name, unit.time, unit.u, unit.y)
        except UnitError as exc:
            return exc
        except Exception as exc:
            return UnitError(unit.name, "evaluate", "exception", unit.time, repr(exc))
        raise ValueError(f"unit '{unit.name}': the kernel failed a valid evaluation")  # a bug


def function_unit_call(unit: object) -> FunctionUnitCall | None:
    """The unit as the kernel calls it, if it is a :class:`FunctionUnit` with native code,
    no state and the base class's calls (which the kernel reproduces); else None."""
    if not isinstance(unit, FunctionUnit) or unit.state_attributes:
        return None
    cls = type(unit)
    for method in ("set_inputs", "get_outputs", "do_step", "advance"):
        if getattr(cls, method) is not getattr(PythonUnit, method):
            return None
    binding = unit.native_call()
    if binding is None:
        return None
    u_index = np.array([unit.inputs.index(n) for n in unit.connected_inputs], dtype=np.intp)
    status = unit.block.status
    status_index = -1 if status is None else unit.block.outputs.index(status)
    return FunctionUnitCall(unit, binding, u_index, status_index)


#: how the kernel calls a unit that is not an FMU: its compiled function, its table, or
#: back into Python
NativeCall = FunctionUnitCall | TableUnitCall | CallbackUnit


def _cannot_roll_back(unit: object) -> str | None:
    """Why the kernel cannot save ``unit``'s state before each step for a rollback (it
    saves an FMU's; a Python unit's must be its time and inputs alone), or None."""
    if isinstance(unit, FmuUnit):
        handles = unit.native_handles()
        if None in (handles.get_state, handles.set_state, handles.free_state):
            return "cannot save its state in the kernel for step retries"
        return None
    if isinstance(unit, PythonUnit) and not unit.state_attributes:
        if type(unit).get_state is PythonUnit.get_state:
            if type(unit).set_state is PythonUnit.set_state:
                return None
    return "has state (state_attributes) the kernel does not save for step retries"


class GaussSeidelKernel:
    """The C Gauss-Seidel stepping bound to a master's units and buffers.

    Build it with :meth:`build`.

    Parameters
    ----------
    library : ctypes.CDLL
        The loaded ``gs_kernel`` library.
    system : GsSystem
        The units, buffers, schedule, record and settings.
    functions : sequence of FunctionUnitCall, TableUnitCall or None
        Per unit of ``system.units``: its compiled function or its table, or None for
        an FMU unit.
    """

    def __init__(
        self,
        library: ctypes.CDLL,
        system: GsSystem,
        functions: Sequence[NativeCall | None],
    ) -> None:
        self.units = [b.unit for b in system.units]
        self._outputs = [b.out for b in system.units]  # each unit's slice of y
        self.functions = list(functions)
        self.loops = list(system.loops)
        self.clock = system.settings.clock
        self._order = list(system.schedule.order)
        self._keep: list[object] = [system.y]  # everything the C side points into
        self.callbacks = UnitCallbacks(
            {i: f for i, f in enumerate(self.functions) if isinstance(f, CallbackUnit)}
        )
        self._units = self._bind_units(system)
        self.fmu_handles = [  # what the FMU units were bound with (kernel_reuse)
            u.native_handles() if f is None else None  # type: ignore[attr-defined]
            for u, f in zip(self.units, self.functions, strict=True)
        ]
        self._loops = (KcLoop * max(1, len(self.loops)))()
        self._loop_buffers = [
            self._bind_loop(slot, plan, system.settings.n_steps)
            for slot, plan in zip(self._loops, self.loops, strict=False)
        ]
        self._ctx = self._context(system)
        function = library.kc_gs_run
        function.restype = c_int
        function.argtypes = None  # arguments are passed as ready ctypes values
        self._call = functools.partial(function, byref(self._ctx))

    def _bind_units(self, system: GsSystem) -> ctypes.Array:
        """The kernel's unit structs: buffers, and FMU calls or the compiled function."""
        slots = (KcGsUnit * len(self.units))()
        for slot, buffers, function in zip(slots, system.units, self.functions, strict=True):
            bind_buffers(slot, buffers, system.y, self._keep)
            slot.in_prev = writeable_address(buffers.in_prev, "an input history buffer")
            slot.in_slope = writeable_address(buffers.in_slope, "an input slope buffer")
            self._bind_input_steps(slot, buffers)
            if isinstance(function, TableUnitCall):
                self._bind_table(slot, function, buffers)
                continue
            if isinstance(function, CallbackUnit):
                slot.kind = _CALLBACK
                slot.callback = ctypes.cast(self.callbacks.pointer, c_void_p).value
                continue
            if function is None:  # an FmuUnit
                handles = buffers.unit.native_handles()  # type: ignore[attr-defined]
                bind_fmu(slot, handles, buffers, self._keep)
                slot.kind = _FMU
                slot.get_state, slot.free_state = handles.get_state, handles.free_state
                slot.reuse_state = int(buffers.unit.overwrites_saved_state)  # type: ignore[attr-defined]
                if handles.set_input_derivatives is not None and handles.n_in:
                    slot.set_derivatives = handles.set_input_derivatives
                    slot.in_order = handles.in_order
                continue
            unit, binding = function.unit, function.binding
            if function.u_index.size != slot.n_in or slot.n_out != unit.y.size:
                raise ValueError(f"unit '{buffers.name}': buffer sizes do not match its interface")
            self._keep += [function.u_index, function]
            slot.kind = _CASADI
            slot.stale = 1
            slot.function = binding.function
            slot.arg, slot.res, slot.iw, slot.w = binding.arg, binding.res, binding.iw, binding.w
            slot.u = writeable_address(unit.u, "a unit's input vector")
            slot.u_index = function.u_index.ctypes.data
            slot.y_unit = writeable_address(unit.y, "a unit's output vector")
            slot.status_index = function.status_index
        return slots

    def _bind_input_steps(self, slot: KcGsUnit, buffers: UnitBuffers) -> None:
        """The unit's connection transformations, in order (:func:`affine_steps`)."""
        steps = affine_steps(buffers.input_steps)
        if steps is None:  # build() refuses those
            raise ValueError(f"unit '{buffers.name}': a transformation the kernel cannot do")
        positions, kinds, coefficients = steps
        if positions.size and positions.max() >= slot.n_in:
            raise ValueError(f"unit '{buffers.name}': a transformed input it does not have")
        self._keep += [positions, kinds, coefficients]
        slot.n_input_steps = positions.size
        slot.step_position = positions.ctypes.data
        slot.step_kind = kinds.ctypes.data
        slot.step_coefficients = coefficients.ctypes.data

    def _bind_table(self, slot: KcGsUnit, table: TableUnitCall, buffers: UnitBuffers) -> None:
        """A built-in Python unit's slot: its table in time."""
        if table.values.shape != (slot.n_out, table.times.size) or slot.n_in:
            raise ValueError(f"unit '{buffers.name}': table sizes do not match its interface")
        self._keep += [table]
        slot.kind = _TABLE
        slot.table_times = table.times.ctypes.data
        slot.table_values = table.values.ctypes.data
        slot.n_points = table.times.size

    def _bind_loop(
        self, slot: KcLoop, plan: GsLoopPlan, n_steps: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Fill a loop struct; its (jacobian, inverse, iterations) buffers."""
        src = np.ascontiguousarray(plan.loop.source_index, dtype=np.intp)
        members = np.ascontiguousarray(plan.units, dtype=np.intc)
        n = src.size
        jacobian, inverse = np.zeros((n, n)), np.zeros((n, n))
        work = np.zeros(6 * n + 2 * n * n)
        iterations = np.zeros(n_steps + 1, dtype=np.intc)  # one per point at most
        self._keep += [src, members, work]
        slot.units, slot.n_units = members.ctypes.data, members.size
        slot.source_index, slot.n = src.ctypes.data, n
        slot.jacobian, slot.inverse = jacobian.ctypes.data, inverse.ctypes.data
        slot.work, slot.iterations = work.ctypes.data, iterations.ctypes.data
        return jacobian, inverse, iterations

    def _indices(self, values: list[int]) -> tuple[int, int]:
        """Address and length of ``values`` as a C int array (kept alive)."""
        array = np.ascontiguousarray(values, dtype=np.intc)
        self._keep.append(array)
        return array.ctypes.data, array.size

    def _context(self, system: GsSystem) -> KcGs:
        """The kernel's context: schedule, record, stop conditions and settings."""
        schedule, record, settings = system.schedule, system.record, system.settings
        order, n_order = self._indices(schedule.order)
        reads, n_reads = self._indices(schedule.reads)
        actions, n_actions = self._indices(schedule.actions)
        action_kinds, _ = self._indices(schedule.action_kinds)
        resets, n_resets = self._indices(schedule.resets)
        transfers, n_transfers = self._indices(schedule.transfers)
        extrapolated, n_extrapolated = self._indices(schedule.extrapolated)
        rec_idx = np.ascontiguousarray(record.index, dtype=np.intp)
        stop_idx = np.ascontiguousarray(record.stop_index, dtype=np.intp)
        below = np.ascontiguousarray(record.stop_below, dtype=np.float64)
        above = np.ascontiguousarray(record.stop_above, dtype=np.float64)
        rec, times = record.values, record.times
        if rec.ndim != 2 or rec.shape[1] != rec_idx.size or times.shape[0] != rec.shape[0]:
            raise ValueError("record buffers do not match the recorded signals")
        self.max_rows = rec.shape[0]
        self._keep += [rec_idx, stop_idx, below, above, rec, times]
        return KcGs(
            units=self._units,
            loops=self._loops,
            loop_tolerance=float(settings.loop_tolerance),
            loop_max_iterations=int(settings.loop_max_iterations),
            y=writeable_address(system.y, "the signal vector"),
            order=order,
            n_order=n_order,
            reads=reads,
            n_reads=n_reads,
            actions=actions,
            action_sets=action_kinds,
            n_actions=n_actions,
            resets=resets,
            n_resets=n_resets,
            transfers=transfers,
            n_transfers=n_transfers,
            extrapolated=extrapolated,
            n_extrapolated=n_extrapolated,
            start_ns=self.clock.start_ns,
            step_ns=self.clock.step_ns,
            n_steps=int(settings.n_steps),
            record_every=int(settings.record_every),
            times=writeable_address(times, "the record times"),
            rec=writeable_address(rec, "the record"),
            rec_idx=rec_idx.ctypes.data,
            n_rec=rec_idx.size,
            stop_idx=stop_idx.ctypes.data,
            stop_below=below.ctypes.data,
            stop_above=above.ctypes.data,
            n_stop=stop_idx.size,
            save_states=int(settings.save_states),
        )

    @classmethod
    def build(
        cls, system: GsSystem, previous: GaussSeidelKernel | None = None
    ) -> GaussSeidelKernel | str:
        """The kernel for this system, or why it does not apply (one line): a unit is
        neither an :class:`FmuUnit` (exactly: a subclass may change the calls) with Real
        inputs nor a :func:`function_unit_call`, or the library cannot be built.
        ``previous``, a kernel bound to the same buffers, record and settings, is
        returned when its units make the same calls (:func:`same_calls`)."""
        functions: list[NativeCall | None] = []
        for buffers in system.units:
            if affine_steps(buffers.input_steps) is None:
                return (
                    f"a connection into unit '{buffers.name}' has a mapping transformation "
                    "(applied on the Python path)"
                )
            if system.settings.save_states:
                why = _cannot_roll_back(buffers.unit)
                if why:
                    return f"unit '{buffers.name}' {why}"
            if type(buffers.unit) is FmuUnit:
                if not buffers.unit.native_capable:  # typed inputs: the Python path
                    return f"unit '{buffers.name}' has inputs that are not Real"
                functions.append(None)
                continue
            function = function_unit_call(buffers.unit) or table_unit_call(buffers.unit)
            if function is None:
                if not isinstance(buffers.unit, PythonUnit):
                    kind = type(buffers.unit).__name__
                    return f"unit '{buffers.name}' ({kind}) is not a unit the kernel can call"
                function = CallbackUnit(buffers.unit, buffers.in_buf, buffers.out)
            functions.append(function)
        units = [b.unit for b in system.units]
        if previous is not None and same_calls(
            previous.functions, previous.fmu_handles, functions, units
        ):
            return previous
        library = load_library("gs_kernel")
        if library is None:
            return "the gs_kernel library could not be built"
        return cls(library, system, functions)

    def run(self, k: int, rows: int, max_steps: int) -> tuple[int, int, int]:
        """Up to ``max_steps`` steps from point ``k`` with ``rows`` rows recorded.

        Returns
        -------
        (code, k, rows)
            ``code`` is :data:`BUDGET` (steps remain), :data:`END` (the last
            point is reached), :data:`STOP` (:attr:`stop_hit` says which
            condition) or :data:`FAILED` (:meth:`error` says which unit and
            call); ``k`` and ``rows`` as the Python path leaves them then.
            Every unit's ``time`` is set as the Python path sets it.
        """
        ctx = self._ctx
        ctx.k, ctx.rows = k, rows
        steps = max(0, min(max_steps, ctx.n_steps - k))
        every = ctx.record_every
        if rows + (k + steps) // every - k // every + 1 > self.max_rows:
            raise ValueError("the record has no room for that many steps")  # a master bug
        for slot, unit in zip(self._units, self.units, strict=True):
            slot.stale = 1  # the Python side may have set inputs: evaluate afresh
            slot.time = unit.time  # type: ignore[attr-defined]  # a table unit's clock
        for slot, plan, (jacobian, inverse, _) in zip(
            self._loops, self.loops, self._loop_buffers, strict=False
        ):
            loop = plan.loop
            slot.n_iterations = 0
            slot.has_inverse = int(loop.inverse is not None)
            if loop.inverse is not None:
                inverse[...] = loop.inverse
                jacobian[...] = loop.jacobian
        code = self._call(c_long(max_steps))
        for slot, plan, (jacobian, inverse, iterations) in zip(
            self._loops, self.loops, self._loop_buffers, strict=False
        ):
            loop = plan.loop
            loop.iterations.extend(iterations[: slot.n_iterations].tolist())
            if slot.has_inverse:
                loop.inverse, loop.jacobian = inverse.copy(), jacobian.copy()
            elif code == FAILED and ctx.phase == _LOOP and ctx.status == _SINGULAR:
                loop.inverse, loop.jacobian = None, jacobian.copy()
        k_end, point_time = ctx.k, self.clock.point_time
        if k_end > k:  # steps completed: every unit is where stepping from k_end - 1 left it
            stepped_time = point_time(k_end - 1) + (point_time(k_end) - point_time(k_end - 1))
            for unit in self.units:
                unit.time = stepped_time  # type: ignore[attr-defined]
        if code == FAILED and ctx.phase == _DO_STEP:
            # the step from k_end failed at one unit: those stepped before it are at
            # t + h, the failing one at t (as FmuUnit.do_step leaves them)
            here = point_time(k_end)
            after = here + (point_time(k_end + 1) - here)
            for position in range(ctx.n_order):
                index = self._order[position]
                if index == ctx.failed_unit:
                    self.units[index].time = here  # type: ignore[attr-defined]
                    break
                self.units[index].time = after  # type: ignore[attr-defined]
        for function in self.functions:
            if isinstance(function, FunctionUnitCall | TableUnitCall):
                # inputs and time moved in C: evaluate afresh in Python
                function.unit.invalidate_outputs()
        return code, k_end, ctx.rows

    @property
    def refused_step(self) -> bool:
        """The last :meth:`run` failed in a unit's step with every state saved before it."""
        ctx = self._ctx
        return bool(ctx.save_states) and ctx.phase == _DO_STEP

    def saved_states(self, time: float) -> dict[str, object]:
        """Every unit's state at ``time`` [s] as its ``get_state`` token, after a refused
        step with states saved (:attr:`GsSettings.save_states`): the FMUs' from the kernel
        (still owned by it: :meth:`free_states`), the Python units' rebuilt from their
        time and inputs."""
        states: dict[str, object] = {}
        for slot, unit in zip(self._units, self.units, strict=True):
            if slot.kind == _FMU:
                states[unit.name] = (c_void_p(slot.state), time)  # type: ignore[attr-defined]
            else:
                states[unit.name] = unit.stateless_state(time)  # type: ignore[attr-defined]
        return states

    def free_states(self) -> None:
        """Free the FMU states the kernel saved (each unit's ``free_state``)."""
        for slot, unit in zip(self._units, self.units, strict=True):
            if slot.kind == _FMU and slot.state:
                state, slot.state = slot.state, None
                unit.free_state((c_void_p(state), 0.0))  # type: ignore[attr-defined]

    @property
    def stop_hit(self) -> int:
        """Index of the stop condition that ended the last :meth:`run`."""
        return self._ctx.stop_hit

    def error(self, time: float) -> UnitError | LoopError | UnitTerminated:
        """The failure of the last :meth:`run` (at ``time`` [s]) as the Python path raises it
        (a refused step by a unit that asked to terminate: its request)."""
        ctx = self._ctx
        failure = self.callbacks.take_failure()
        if failure is not None:  # a called-back Python unit raised: the Python path's error
            return failure  # type: ignore[return-value]
        if ctx.phase == _LOOP:
            slot = self._loops[ctx.failed_unit]
            units = self.loops[ctx.failed_unit].loop.units
            return LoopError(units, time, slot.failed_iterations, slot.residual)
        unit = self.units[ctx.failed_unit]
        function = self.functions[ctx.failed_unit]
        if isinstance(function, FunctionUnitCall):
            return function.error(ctx.status)
        if ctx.phase == _DO_STEP:
            return unit.step_error(ctx.status)  # type: ignore[attr-defined]
        if ctx.status == NONFINITE:
            return unit.output_error(self._outputs[ctx.failed_unit])  # type: ignore[attr-defined]
        return unit.call_error(PHASE_FUNCTIONS[ctx.phase], ctx.status)  # type: ignore[attr-defined]


__all__ = [
    "ACTION_GET",
    "ACTION_LOOP",
    "ACTION_SET_GET",
    "BUDGET",
    "END",
    "FAILED",
    "STOP",
    "GaussSeidelKernel",
    "GsLoopPlan",
    "GsRecord",
    "GsSchedule",
    "GsSettings",
    "GsSystem",
    "FunctionUnitCall",
    "function_unit_call",
]

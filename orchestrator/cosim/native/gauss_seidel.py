"""The native fast path of the master's default (Gauss-Seidel) mode (``gs_kernel.c``).

:class:`GaussSeidelKernel` binds the C kernel to a master's units, buffers,
schedule, record and stop conditions: one :meth:`GaussSeidelKernel.run` call
does up to N communication steps, each what :meth:`orchestrator.cosim.master.Master.step`
does on the Python path (input extrapolation, every unit's step, the point's
schedule, the record row, the stop conditions), with the same calls in the same
order on the same buffers, so the results are bit-identical.

It applies when every unit is an :class:`~orchestrator.cosim.fmu.FmuUnit` or a
stateless :class:`~orchestrator.cosim.python_unit.PythonUnit` with a native twin
(:meth:`~orchestrator.cosim.python_unit.PythonUnit.native_block`), steps are not
retried and every recorded signal is a Real output; algebraic loops are solved
in C as :meth:`~orchestrator.cosim.master.Master._solve_loop` solves them
(:mod:`orchestrator.cosim.loops` fixes the arithmetic both follow);
otherwise :meth:`GaussSeidelKernel.build` returns None and the master keeps the
Python path. Like :mod:`orchestrator.cosim.native.jacobi`, it reads the private
fast-path handles of :class:`~orchestrator.cosim.fmu.FmuUnit`.
"""

from __future__ import annotations

import ctypes
import functools
from collections.abc import Sequence
from ctypes import POINTER, byref, c_double, c_int, c_long, c_size_t, c_void_p
from dataclasses import dataclass

import numpy as np

from orchestrator.cosim.fmu import FmuUnit
from orchestrator.cosim.native import NativeBlock, function_address, load_library, writeable_address
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.errors import LoopError, UnitError

# return values and phases of kc_gs_run (gs_kernel.c)
BUDGET, END, STOP, FAILED = 0, 1, 2, 3
PHASE_FUNCTIONS = ("fmi2SetRealInputDerivatives", "fmi2DoStep", "fmi2SetReal", "fmi2GetReal")
_DO_STEP, _LOOP = 1, 4  # KC_GS_DO_STEP, KC_GS_LOOP (PHASE_FUNCTIONS gives the others)
_FMU, _BLOCK = 0, 1
ACTION_GET, ACTION_SET_GET, ACTION_LOOP = 0, 1, 2  # KC_ACTION_* in gs_kernel.c
_SINGULAR = 2  # KC_LOOP_SINGULAR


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
        ("evaluate", c_void_p),
        ("block", c_void_p),
        ("u", c_void_p),
        ("u_index", c_void_p),
        ("y_unit", c_void_p),
        ("n_in", c_size_t),
        ("in_src", c_void_p),
        ("in_buf", c_void_p),
        ("in_prev", c_void_p),
        ("in_slope", c_void_p),
        ("n_out", c_size_t),
        ("out", c_void_p),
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
        ("extrapolated", c_void_p),
        ("n_extrapolated", c_size_t),
        ("start_time", c_double),
        ("step", c_double),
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
    ]


@dataclass
class GsLoopPlan:
    """What the kernel needs of one algebraic loop: the master's ``_Loop`` and its units."""

    loop: object  # orchestrator.cosim.master._Loop: source_index, jacobian, inverse, iterations
    units: list[int]  # its units, as indices into the unit plans


@dataclass
class GsUnitPlan:
    """What the kernel needs of one unit: the unit and the master's buffers for it."""

    unit: object
    in_index: np.ndarray  # positions in y of its connected inputs' sources
    in_buf: np.ndarray  # its inputs as set
    in_prev: np.ndarray  # its inputs at the previous point (extrapolation)
    in_slope: np.ndarray  # its input slopes (extrapolation)
    out: np.ndarray  # its slice of y


def _native_block(unit: object) -> NativeBlock | None:
    """The unit's native twin, if it is a stateless Python unit with one and the
    base class's calls (which the kernel reproduces)."""
    if not isinstance(unit, PythonUnit) or unit.state_attributes:
        return None
    cls = type(unit)
    for method in ("set_inputs", "get_outputs", "do_step", "advance"):
        if getattr(cls, method) is not getattr(PythonUnit, method):
            return None
    return unit.native_block()


class GaussSeidelKernel:
    """The C Gauss-Seidel stepping bound to a master's units and buffers.

    Build it with :meth:`build`; the arrays given must stay allocated in place
    for the kernel's life (the master's are).
    """

    def __init__(
        self,
        library: ctypes.CDLL,
        plans: Sequence[GsUnitPlan],
        blocks: Sequence[NativeBlock | None],
        loops: Sequence[GsLoopPlan],
        schedule: dict[str, object],
        y: np.ndarray,
        record: dict[str, np.ndarray],
        stops: dict[str, np.ndarray],
        timing: dict[str, float],
    ) -> None:
        self.units = [p.unit for p in plans]
        self.blocks = list(blocks)
        self.start_time = float(timing["start_time"])
        self.step_size = float(timing["step"])
        self._keep: list[object] = [y]
        self._units = (KcGsUnit * len(plans))()
        for slot, plan, block in zip(self._units, plans, self.blocks, strict=True):
            unit = plan.unit
            src = np.ascontiguousarray(plan.in_index, dtype=np.intp)
            if src.size and (src.min() < 0 or src.max() >= y.size):
                raise ValueError(f"unit '{unit.name}': input source outside y")  # type: ignore[attr-defined]
            self._keep += [src, plan, unit]
            slot.n_in = src.size
            slot.in_src = src.ctypes.data
            slot.in_buf = writeable_address(plan.in_buf, "an input buffer")
            slot.in_prev = writeable_address(plan.in_prev, "an input history buffer")
            slot.in_slope = writeable_address(plan.in_slope, "an input slope buffer")
            slot.n_out = plan.out.size
            slot.out = writeable_address(plan.out, "an output view")
            if block is None:  # an FmuUnit
                fmu: FmuUnit = unit  # type: ignore[assignment]
                if src.size != fmu._n_in or plan.out.size != fmu._n_out:
                    raise ValueError(f"unit '{fmu.name}': buffer sizes do not match its interface")
                slot.kind = _FMU
                slot.component = fmu._cp.value
                slot.set_real = function_address(fmu._set_real_c)
                slot.get_real = function_address(fmu._get_real_c)
                slot.do_step = function_address(fmu._do_step_c)
                if fmu.can_interpolate_inputs and fmu._n_in:
                    slot.set_derivatives = function_address(fmu._set_input_derivatives_c)
                    slot.in_order = ctypes.addressof(fmu._in_order)
                slot.in_vr = ctypes.addressof(fmu._in_vr)
                slot.out_vr = ctypes.addressof(fmu._out_vr)
            else:
                py: PythonUnit = unit  # type: ignore[assignment]
                u_index = np.ascontiguousarray(py._in_index, dtype=np.intp)
                if u_index.size != src.size or plan.out.size != py.y.size:
                    raise ValueError(f"unit '{py.name}': buffer sizes do not match its interface")
                self._keep += [u_index, block]
                slot.kind = _BLOCK
                slot.stale = 1
                slot.evaluate = block.function
                slot.block = block.block
                slot.u = writeable_address(py.u, "a unit's input vector")
                slot.u_index = u_index.ctypes.data
                slot.y_unit = writeable_address(py.y, "a unit's output vector")

        self.loops = list(loops)
        self._loops = (KcLoop * max(1, len(self.loops)))()
        self._loop_buffers: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        n_steps = int(timing["n_steps"])
        for slot, plan in zip(self._loops, self.loops, strict=False):
            src = np.ascontiguousarray(plan.loop.source_index, dtype=np.intp)  # type: ignore[attr-defined]
            members = np.ascontiguousarray(plan.units, dtype=np.intc)
            n = src.size
            jacobian, inverse = np.zeros((n, n)), np.zeros((n, n))
            work = np.zeros(6 * n + 2 * n * n)
            iterations = np.zeros(n_steps + 1, dtype=np.intc)  # one per point at most
            self._keep += [src, members, work]
            self._loop_buffers.append((jacobian, inverse, iterations))
            slot.units, slot.n_units = members.ctypes.data, members.size
            slot.source_index, slot.n = src.ctypes.data, n
            slot.jacobian, slot.inverse = jacobian.ctypes.data, inverse.ctypes.data
            slot.work, slot.iterations = work.ctypes.data, iterations.ctypes.data

        def indices(name: str) -> tuple[int, int]:
            array = np.ascontiguousarray(schedule[name], dtype=np.intc)
            self._keep.append(array)
            return array.ctypes.data, array.size

        order, n_order = indices("order")
        self._order = [int(i) for i in schedule["order"]]  # type: ignore[attr-defined]
        reads, n_reads = indices("reads")
        actions, n_actions = indices("actions")
        action_sets, _ = indices("action_sets")
        resets, n_resets = indices("resets")
        extrapolated, n_extrapolated = indices("extrapolated")
        rec_idx = np.ascontiguousarray(record["index"], dtype=np.intp)
        stop_idx = np.ascontiguousarray(stops["index"], dtype=np.intp)
        below = np.ascontiguousarray(stops["below"], dtype=np.float64)
        above = np.ascontiguousarray(stops["above"], dtype=np.float64)
        rec, times = record["values"], record["times"]
        if rec.ndim != 2 or rec.shape[1] != rec_idx.size or times.shape[0] != rec.shape[0]:
            raise ValueError("record buffers do not match the recorded signals")
        self.max_rows = rec.shape[0]
        self._keep += [rec_idx, stop_idx, below, above, rec, times]
        self._ctx = KcGs(
            units=self._units,
            loops=self._loops,
            loop_tolerance=float(timing.get("loop_tolerance", 0.0)),
            loop_max_iterations=int(timing.get("loop_max_iterations", 0)),
            y=writeable_address(y, "the signal vector"),
            order=order,
            n_order=n_order,
            reads=reads,
            n_reads=n_reads,
            actions=actions,
            action_sets=action_sets,
            n_actions=n_actions,
            resets=resets,
            n_resets=n_resets,
            extrapolated=extrapolated,
            n_extrapolated=n_extrapolated,
            start_time=self.start_time,
            step=self.step_size,
            n_steps=int(timing["n_steps"]),
            record_every=int(timing["record_every"]),
            times=writeable_address(times, "the record times"),
            rec=writeable_address(rec, "the record"),
            rec_idx=rec_idx.ctypes.data,
            n_rec=rec_idx.size,
            stop_idx=stop_idx.ctypes.data,
            stop_below=below.ctypes.data,
            stop_above=above.ctypes.data,
            n_stop=stop_idx.size,
        )
        function = library.kc_gs_run
        function.restype = c_int
        function.argtypes = None  # arguments are passed as ready ctypes values
        self._call = functools.partial(function, byref(self._ctx))

    @classmethod
    def build(
        cls,
        plans: Sequence[GsUnitPlan],
        loops: Sequence[GsLoopPlan],
        schedule: dict[str, object],
        y: np.ndarray,
        record: dict[str, np.ndarray],
        stops: dict[str, np.ndarray],
        timing: dict[str, float],
    ) -> GaussSeidelKernel | None:
        """The kernel for these units, or None where it does not apply.

        Parameters
        ----------
        plans : sequence of GsUnitPlan
            Every unit of the master with its buffers; indices below refer to it.
        loops : sequence of GsLoopPlan
            The algebraic loops to solve.
        schedule : dict
            ``order`` (stepping), ``reads``, ``actions`` with ``action_sets``
            (:data:`ACTION_GET`, :data:`ACTION_SET_GET`: the action is a unit;
            :data:`ACTION_LOOP`: it is the loop of that index), ``resets``,
            ``extrapolated``: unit indices, as the master's Gauss-Seidel plan.
        y : ndarray
            The master's signal vector.
        record : dict
            ``index`` (positions in y), ``values`` (rows x signals), ``times``.
        stops : dict
            ``index``, ``below``, ``above`` of the stop conditions, in order.
        timing : dict
            ``start_time`` [s], ``step`` [s], ``n_steps``, ``record_every``,
            ``loop_tolerance``, ``loop_max_iterations``.

        Returns
        -------
        GaussSeidelKernel or None
            None when a unit is neither an :class:`FmuUnit` (exactly) nor a
            Python unit with a native twin, or the libraries cannot be built.
        """
        blocks: list[NativeBlock | None] = []
        for plan in plans:
            if type(plan.unit) is FmuUnit:
                blocks.append(None)
                continue
            block = _native_block(plan.unit)
            if block is None:
                return None
            blocks.append(block)
        library = load_library("gs_kernel")
        if library is None:
            return None
        return cls(library, plans, blocks, loops, schedule, y, record, stops, timing)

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
        for slot in self._units:
            slot.stale = 1  # the Python side may have set inputs: evaluate afresh
        for slot, plan, (jacobian, inverse, _) in zip(
            self._loops, self.loops, self._loop_buffers, strict=False
        ):
            loop = plan.loop
            slot.n_iterations = 0
            slot.has_inverse = int(loop.inverse is not None)  # type: ignore[attr-defined]
            if loop.inverse is not None:  # type: ignore[attr-defined]
                inverse[...] = loop.inverse  # type: ignore[attr-defined]
                jacobian[...] = loop.jacobian  # type: ignore[attr-defined]
        code = self._call(c_long(max_steps))
        for slot, plan, (jacobian, inverse, iterations) in zip(
            self._loops, self.loops, self._loop_buffers, strict=False
        ):
            loop = plan.loop
            loop.iterations.extend(iterations[: slot.n_iterations].tolist())  # type: ignore[attr-defined]
            if slot.has_inverse:
                loop.inverse, loop.jacobian = inverse.copy(), jacobian.copy()  # type: ignore[attr-defined]
            elif code == FAILED and ctx.phase == _LOOP and ctx.status == _SINGULAR:
                loop.inverse, loop.jacobian = None, jacobian.copy()  # type: ignore[attr-defined]
        k_end, h = ctx.k, self.step_size
        if k_end > k:  # steps completed: every unit is where stepping from k_end - 1 left it
            stepped_time = self.start_time + (k_end - 1) * h + h
            for unit in self.units:
                unit.time = stepped_time  # type: ignore[attr-defined]
        if code == FAILED and ctx.phase == _DO_STEP:
            # the step from k_end failed at one unit: those stepped before it are at
            # t + h, the failing one at t (as FmuUnit.do_step leaves them)
            here = self.start_time + k_end * h
            for position in range(ctx.n_order):
                index = self._order[position]
                if index == ctx.failed_unit:
                    self.units[index].time = here  # type: ignore[attr-defined]
                    break
                self.units[index].time = here + h  # type: ignore[attr-defined]
        for unit in self.units:
            if isinstance(unit, PythonUnit):
                unit._stale = True
        return code, k_end, ctx.rows

    @property
    def stop_hit(self) -> int:
        """Index of the stop condition that ended the last :meth:`run`."""
        return self._ctx.stop_hit

    def error(self, time: float) -> UnitError | LoopError:
        """The failure of the last :meth:`run` (at ``time`` [s]) as the Python path raises it."""
        ctx = self._ctx
        if ctx.phase == _LOOP:
            slot = self._loops[ctx.failed_unit]
            units = self.loops[ctx.failed_unit].loop.units  # type: ignore[attr-defined]
            return LoopError(units, time, slot.failed_iterations, slot.residual)
        unit = self.units[ctx.failed_unit]
        block = self.blocks[ctx.failed_unit]
        if block is not None:
            return UnitError(unit.name, "evaluate", "error", unit.time, block.message)  # type: ignore[attr-defined]
        return unit._fail(PHASE_FUNCTIONS[ctx.phase], ctx.status)  # type: ignore[attr-defined]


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
    "GsUnitPlan",
]

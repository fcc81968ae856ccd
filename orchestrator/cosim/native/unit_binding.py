"""Binding units and the master's buffers to a kernel's per-unit struct.

Both kernels (:mod:`orchestrator.cosim.native.jacobi`,
:mod:`orchestrator.cosim.native.gauss_seidel`) describe each unit to C by a struct
with the same named fields for its FMU calls (``component``, ``set_real``,
``get_real``, ``do_step``, ``in_vr``, ``out_vr``) and its buffers
(:data:`BUFFER_FIELDS`, one run of fields in both): :func:`bind_fmu` and
:func:`bind_buffers` fill those from an FMU unit's
:meth:`~orchestrator.cosim.fmu.FmuUnit.native_handles` and a :class:`UnitBuffers`.
:func:`table_unit_call` and :func:`affine_steps` give the Gauss-Seidel kernel a built-in
Python unit as a table in time and a unit's connection transformations as
coefficients.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from ctypes import c_size_t, c_void_p
from dataclasses import dataclass

import numpy as np

from orchestrator.cosim.fmi_values import FmuHandles
from orchestrator.cosim.native import writeable_address
from orchestrator.cosim.python_unit import ConstantInputs, PiecewiseLinearInputs, PythonUnit
from orchestrator.cosim.ssp_transforms import LinearTransformation, UnitConversion

#: the built-in Python units the kernel evaluates as tables in time (np.interp in C)
TABLE_UNITS = (ConstantInputs, PiecewiseLinearInputs)
_STEP_LINEAR, _STEP_UNITS = 0, 1  # KC_STEP_* in gs_kernel.c


class KcTypedOutputs(ctypes.Structure):
    """An FMU unit's outputs by type (``KcTypedOutputs`` in kc_fmu_outputs.h): Real ones
    first, then Integer/Enumeration, then Boolean ones."""

    _fields_ = [
        ("n_real", c_size_t),
        ("get_integer", c_void_p),
        ("integer_vr", c_void_p),
        ("n_integer", c_size_t),
        ("get_boolean", c_void_p),
        ("boolean_vr", c_void_p),
        ("n_boolean", c_size_t),
        ("scratch", c_void_p),
    ]


#: the buffer fields of both kernels' unit structs, in their C order (:func:`bind_buffers`)
BUFFER_FIELDS = (
    ("n_in", c_size_t),
    ("in_src", c_void_p),
    ("in_buf", c_void_p),
    ("n_out", c_size_t),
    ("out", c_void_p),
)


@dataclass(frozen=True, eq=False)
class UnitBuffers:
    """A unit and the master's buffers for it; a kernel points into the arrays, which
    must stay allocated in place for its life (the master's do).

    Attributes
    ----------
    unit : Unit
        The unit.
    in_index : ndarray
        Positions in the signal vector of its connected inputs' sources.
    in_buf : ndarray
        Its inputs as set.
    out : ndarray
        Its outputs: its slice (a view) of the signal vector.
    in_prev, in_slope : ndarray or None
        Its inputs at the previous point and their slopes (input extrapolation; the
        Gauss-Seidel kernel).
    input_steps : sequence of (int, tuple of Step)
        Its connection transformations by input position
        (:attr:`~orchestrator.cosim.state.SystemState.input_steps`; the Gauss-Seidel
        kernel).
    """

    unit: object
    in_index: np.ndarray
    in_buf: np.ndarray
    out: np.ndarray
    in_prev: np.ndarray | None = None
    in_slope: np.ndarray | None = None
    input_steps: Sequence[tuple[int, tuple[object, ...]]] = ()

    @property
    def name(self) -> str:
        """The unit's name."""
        return self.unit.name  # type: ignore[attr-defined]


def bind_buffers(
    slot: ctypes.Structure, buffers: UnitBuffers, y: np.ndarray, keep: list[object]
) -> None:
    """Point ``slot``'s ``n_in``, ``in_src``, ``in_buf``, ``n_out``, ``out`` at the buffers.

    Everything pointed into is appended to ``keep``. Raises ValueError for a source
    outside ``y`` or an input buffer of another size (a master bug).
    """
    src = np.ascontiguousarray(buffers.in_index, dtype=np.intp)
    if src.size and (src.min() < 0 or src.max() >= y.size):
        raise ValueError(f"unit '{buffers.name}': input source outside y")
    if buffers.in_buf.size != src.size:
        raise ValueError(f"unit '{buffers.name}': input buffer size does not match its sources")
    keep += [src, buffers]
    slot.n_in = src.size
    slot.in_src = src.ctypes.data
    slot.in_buf = writeable_address(buffers.in_buf, "an input buffer")
    slot.n_out = buffers.out.size
    slot.out = writeable_address(buffers.out, "an output view")


def bind_fmu(
    slot: ctypes.Structure, handles: FmuHandles, buffers: UnitBuffers, keep: list[object]
) -> None:
    """Point ``slot``'s FMU calls (``component``, ``set_real``, ``get_real``, ``do_step``,
    ``in_vr``, ``out_vr``, ``typed``) at the unit's handles, after checking the buffer
    sizes."""
    if buffers.in_index.size != handles.n_in or buffers.out.size != handles.n_out:
        raise ValueError(f"unit '{buffers.name}': buffer sizes do not match its interface")
    typed = KcTypedOutputs(*handles.typed_outputs)
    if typed.n_real + typed.n_integer + typed.n_boolean != handles.n_out:
        raise ValueError(f"unit '{buffers.name}': typed outputs do not add up")
    keep.append(handles)
    slot.typed = typed
    slot.component = handles.component
    slot.set_real = handles.set_real
    slot.get_real = handles.get_real
    slot.do_step = handles.do_step
    slot.in_vr = handles.in_vr
    slot.out_vr = handles.out_vr


@dataclass(frozen=True, eq=False)
class TableUnitCall:
    """A built-in Python unit (:data:`TABLE_UNITS`) as the kernel evaluates it: each output
    ``np.interp`` of its row of ``values`` at the unit's time over ``times`` [s]."""

    unit: PythonUnit
    times: np.ndarray
    values: np.ndarray  # outputs x times, C order


def table_unit_call(unit: object) -> TableUnitCall | None:
    """The unit as the kernel evaluates it, if it is exactly one of :data:`TABLE_UNITS`
    (a subclass may change the calls); else None."""
    if type(unit) not in TABLE_UNITS:
        return None
    times, values = unit.interpolation_table()  # type: ignore[attr-defined]
    times = np.ascontiguousarray(times, dtype=np.float64)
    return TableUnitCall(unit, times, np.ascontiguousarray(values, dtype=np.float64))  # type: ignore[arg-type]


def affine_steps(
    input_steps: Sequence[tuple[int, tuple[object, ...]]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A unit's connection transformations (``SystemState.input_steps``) as the kernel
    applies them: positions in the input buffer, kinds, 4 coefficients each; None if one
    is not affine (a mapping: the Python path)."""
    positions, kinds, coefficients = [], [], []
    for position, steps in input_steps:
        for step in steps:
            if isinstance(step, LinearTransformation):
                kinds.append(_STEP_LINEAR)
                coefficients.append((float(step.factor), float(step.offset), 0.0, 1.0))
            elif isinstance(step, UnitConversion):
                source, target = step.source, step.target
                kinds.append(_STEP_UNITS)
                coefficients.append((source.factor, source.offset, target.offset, target.factor))
            else:
                return None
            positions.append(position)
    return (
        np.array(positions, dtype=np.intp),
        np.array(kinds, dtype=np.intc),
        np.array(coefficients, dtype=np.float64).reshape(-1, 4),
    )


__all__ = [
    "BUFFER_FIELDS",
    "KcTypedOutputs",
    "TABLE_UNITS",
    "TableUnitCall",
    "UnitBuffers",
    "affine_steps",
    "bind_buffers",
    "bind_fmu",
    "table_unit_call",
]

"""A kernel kept for a restarted master's next run is taken only while every unit makes
the same calls (kernel_reuse.same_calls): a changed table, another binding or other
buffers mean a kernel bound again."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from orchestrator.cosim.native.kernel_reuse import same_calls
from orchestrator.cosim.native.unit_binding import TableUnitCall
from orchestrator.cosim.native.unit_callback import CallbackUnit


class _Fmu:
    def __init__(self) -> None:
        self.handles = object()

    def native_handles(self) -> object:
        return self.handles


def _function_call(unit: object, binding: object, u_index: list[int]) -> SimpleNamespace:
    return SimpleNamespace(
        unit=unit, binding=binding, status_index=-1, u_index=np.array(u_index, dtype=np.intp)
    )


def test_the_same_calls_are_recognised_and_every_difference_is_seen() -> None:
    fmu, table_unit, called, block = _Fmu(), object(), object(), object()
    buffers = (np.zeros(2), np.zeros(1))
    binding = object()

    def calls(
        values: float = 20.0, in_buf: np.ndarray = buffers[0], bound: object = binding
    ) -> list[object | None]:
        return [
            None,
            TableUnitCall(table_unit, np.zeros(1), np.array([[0.0], [values]])),  # type: ignore[arg-type]
            CallbackUnit(called, in_buf, buffers[1]),
            _function_call(block, bound, [0, 1]),
        ]

    units = [fmu, table_unit, called, block]
    handles = [fmu.handles, None, None, None]
    assert same_calls(calls(), handles, calls(), units)
    assert not same_calls(calls(), handles, calls(values=21.0), units)  # the table changed
    assert not same_calls(calls(), handles, calls(in_buf=np.zeros(2)), units)  # new buffers
    assert not same_calls(calls(), handles, calls(bound=object()), units)  # another binding
    fmu.handles = object()  # the instance or its inputs changed
    assert not same_calls(calls(), handles, calls(), units)
    assert not same_calls(calls()[:3], handles[:3], calls(), units)

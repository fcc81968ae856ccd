"""When the Gauss-Seidel kernel of one run serves the next: a restarted master's.

A master restarted for the next run of a campaign keeps its buffers
(:meth:`SystemState.reset <orchestrator.cosim.state.SystemState.reset>`) and its record
arrays (:meth:`RunState.start <orchestrator.cosim.recording.RunState.start>`), so the
kernel bound to them last time is bound to what this run uses, as long as the settings
are the same and every unit makes the same calls: an FMU the same instance and value
references (:meth:`FmuUnit.native_handles` gives the same handles), a compiled function
the same binding, a table the same values, a called-back unit the same buffers. Then the
kernel is taken as it is, without binding it again (about a millisecond a run).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from orchestrator.cosim.native.unit_binding import TableUnitCall
from orchestrator.cosim.native.unit_callback import CallbackUnit


def run_key(settings: object, run: object) -> tuple:
    """What a kernel is bound to besides the system's buffers: the run's record and stop
    arrays (by identity) and the settings it reads (the algorithm's among them: the
    schedule follows from it and the plan)."""
    arrays = ("rec_idx", "rec", "times", "stop_idx", "stop_below", "stop_above")
    return (
        *(id(getattr(run, name)) for name in arrays),
        run.n_steps,  # type: ignore[attr-defined]
        run.record_every,  # type: ignore[attr-defined]
        settings.start_ns,  # type: ignore[attr-defined]
        settings.step_ns,  # type: ignore[attr-defined]
        settings.loop_tolerance,  # type: ignore[attr-defined]
        settings.loop_max_iterations,  # type: ignore[attr-defined]
        settings.max_step_retries > 0,  # type: ignore[attr-defined]
        settings.solve_loops,  # type: ignore[attr-defined]
        settings.input_extrapolation,  # type: ignore[attr-defined]
        settings.algorithm,  # type: ignore[attr-defined]  # the schedule: Gauss-Seidel's or Jacobi's
    )


def same_calls(
    kernel_calls: Sequence[object | None],
    kernel_handles: Sequence[object | None],
    calls: Sequence[object | None],
    units: Sequence[object],
) -> bool:
    """Whether a kernel that makes ``kernel_calls`` (None for an FMU, whose handles are
    ``kernel_handles``) makes the calls ``calls`` of ``units`` now."""
    if not len(kernel_calls) == len(calls) == len(units) == len(kernel_handles):
        return False
    for old, new, handles, unit in zip(kernel_calls, calls, kernel_handles, units, strict=True):
        if old is None or new is None:
            if old is not new or unit.native_handles() is not handles:  # type: ignore[attr-defined]
                return False
        elif type(old) is not type(new) or old.unit is not new.unit:  # type: ignore[attr-defined]
            return False
        elif isinstance(old, TableUnitCall):
            if not (_same_array(old.times, new.times) and _same_array(old.values, new.values)):  # type: ignore[attr-defined]
                return False
        elif isinstance(old, CallbackUnit):
            if old.in_buf is not new.in_buf or old.out is not new.out:  # type: ignore[attr-defined]
                return False
        elif (
            old.binding is not new.binding  # type: ignore[attr-defined]
            or old.status_index != new.status_index  # type: ignore[attr-defined]
            or not _same_array(old.u_index, new.u_index)  # type: ignore[attr-defined]
        ):
            return False
    return True


def _same_array(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()

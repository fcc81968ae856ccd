"""A run's progress: the point counter, the record rows, the stop conditions, the end.

:class:`RunState` is the master's own state during a run. At every point
(:meth:`RunState.arrive`) it has the point solved, records a row when the point is
a recorded one (every ``record_every``-th and the last), tests the stop conditions
in their order on consistent values, and ends the run at the stop time. Native
kernels write its record buffers and counters directly.
"""

from __future__ import annotations

import time as wallclock
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import (
    COMPLETED,
    ERROR,
    TERMINATED,
    RunSettings,
    Scenario,
    StopCondition,
)
from orchestrator.cosim.units import NUMERIC_KINDS, Unit, split_signal
from orchestrator.errors import ScenarioError, UnitTerminated


@dataclass(eq=False)
class RunState:
    """The master's state during a run (:meth:`start` builds it).

    Attributes
    ----------
    k : int
        The current point; its time ``t`` [s] is :meth:`time_of` ``(k)``, from the integer
        nanosecond clock.
    rows : int
        Rows recorded (``times[:rows]``, ``rec[:rows]``, ``rec_other[:rows]``).
    status, reason, error : str
        How the run ended (``completed`` / a stop condition's status / ``terminated``, a
        unit's own request / ``error``).
    ended : bool
        The run is over (units terminated, last point recorded).
    """

    n_steps: int
    clock: RunSettings
    record_every: int
    stops: list[StopCondition]
    stop_idx: np.ndarray
    stop_below: np.ndarray
    stop_above: np.ndarray
    rec_names: list[str]
    rec_idx: np.ndarray
    other_names: list[str]
    rec: np.ndarray
    times: np.ndarray
    y: np.ndarray
    units: dict[str, Unit]
    order: list[str]
    t: float
    started: float
    rec_other: list[list[object]] = field(default_factory=list)
    rows: int = 0
    k: int = 0
    status: str = COMPLETED
    reason: str = "stop time reached"
    error: str | None = None
    ended: bool = False

    @classmethod
    def start(
        cls,
        scenario: Scenario,
        signal_index: dict[str, int],
        units: dict[str, Unit],
        y: np.ndarray,
        order: list[str],
        previous: RunState | None = None,
    ) -> RunState:
        """A run of ``scenario`` at its start time, with room for every recorded row.

        ``previous``, the last run of the same master (restarted), lends its arrays where
        they are what this run needs (the same record and stop plan): a native kernel
        bound to them then serves this run too.

        Raises
        ------
        ScenarioError
            A stop signal is not a Real output, or a recorded signal is unknown.
        """
        run = scenario.run
        n_steps = run.n_steps
        stop_idx, stop_below, stop_above = _stop_arrays(scenario, signal_index)
        rec_names, rec_idx, other_names = _record_plan(scenario, signal_index, units)
        n_rows = n_steps // scenario.record_every + 2
        rec, times = np.empty((n_rows, len(rec_idx))), np.empty(n_rows)
        if previous is not None:
            same = all(
                mine.dtype == theirs.dtype
                and mine.shape == theirs.shape
                and mine.tobytes() == theirs.tobytes()
                for mine, theirs in (
                    (stop_idx, previous.stop_idx),
                    (stop_below, previous.stop_below),
                    (stop_above, previous.stop_above),
                    (rec_idx, previous.rec_idx),
                )
            )
            if same and previous.rec.shape == rec.shape:
                stop_idx, stop_below, stop_above = (
                    previous.stop_idx,
                    previous.stop_below,
                    previous.stop_above,
                )
                rec_idx, rec, times = previous.rec_idx, previous.rec, previous.times
        return cls(
            n_steps=n_steps,
            clock=run,
            record_every=scenario.record_every,
            stops=list(scenario.stop),
            stop_idx=stop_idx,
            stop_below=stop_below,
            stop_above=stop_above,
            rec_names=rec_names,
            rec_idx=rec_idx,
            other_names=other_names,
            rec=rec,
            times=times,
            y=y,
            units=units,
            order=order,
            t=run.start_time,
            started=wallclock.perf_counter(),
        )

    def arrive(self, solve_point: Callable[[float], None]) -> None:
        """At point k: solve it, record it, test the stop conditions, end at the stop time."""
        self.t = self.clock.point_time(self.k)
        solve_point(self.t)
        if self.k % self.record_every == 0 or self.k == self.n_steps:
            self.record_row()
        if self.stop_idx.size:
            values = self.y[self.stop_idx]
            hit = np.nonzero((values < self.stop_below) | (values > self.stop_above))[0]
            if hit.size:
                self.stop(int(hit[0]))
                return
        if self.k >= self.n_steps:
            self.end()

    def time_of(self, k: int) -> float:
        """Time of point ``k`` [s] (:meth:`~orchestrator.cosim.scenario.RunSettings.point_time`)."""
        return self.clock.point_time(k)

    def record_row(self) -> None:
        """Record the current point."""
        self.times[self.rows] = self.t
        self.rec[self.rows] = self.y[self.rec_idx]
        if self.other_names:
            del self.rec_other[self.rows :]
            self.rec_other.append([self.value(s) for s in self.other_names])
        self.rows += 1

    def value(self, signal: str) -> object:
        """The current value of ``unit.variable`` (any type), asked of the unit."""
        unit, var = split_signal(signal, self.units)
        return self.units[unit].get_value(var)

    def stop(self, index: int) -> None:
        """End the run by stop condition ``index`` (its status, and why and when)."""
        first = self.stops[index]
        self.status, self.reason = first.status, f"{first.describe()} at t = {self.t:.6g} s"
        self.end()

    def end(self) -> None:
        """Record the final point (if not yet) and terminate every unit."""
        if self.rows == 0 or self.times[self.rows - 1] != self.t:
            self.record_row()
        for name in self.order:
            self.units[name].terminate()
        self.ended = True

    def terminated(self, request: UnitTerminated) -> None:
        """End the run at the current point, the last consistent one, because a unit
        asked to (status ``terminated``); recorded and terminated as at the stop time."""
        self.status, self.reason = TERMINATED, str(request)
        self.end()

    def fail(self, exc: Exception) -> None:
        """End the run with status ``error`` (units are not terminated)."""
        self.status, self.reason, self.error = ERROR, str(exc), str(exc)
        self.ended = True

    def result(
        self,
        end_values: dict[str, object],
        units: dict[str, str],
        metadata: dict[str, object],
        types: dict[str, str] | None = None,
    ) -> RunResult:
        """The run so far: the recorded rows, how it ended, and the master's ``metadata``.

        ``units`` gives the SI unit of every recorded signal, ``types`` its FMI type."""
        return RunResult.build(
            types=types or {},
            times=self.times[: self.rows].copy(),
            values=self.rec[: self.rows].copy(),
            names=self.rec_names,
            other=self.rec_other[: self.rows],
            other_names=self.other_names,
            units=units,
            status=self.status,
            reason=self.reason,
            error=self.error,
            end_time=self.t,
            end_values=end_values,
            metadata=metadata,
        )

    def progress_line(self, now: float) -> str:
        """Where the run is at wall-clock ``now`` (``time.perf_counter``), with an estimate
        of the time left."""
        frac = self.k / max(self.n_steps, 1)
        eta = (now - self.started) * (1 - frac) / max(frac, 1e-9)
        return f"\r  t = {self.t:8.3f} s  {100 * frac:5.1f} %  eta {eta:5.1f} s"

    def restart_at(self, k: int, t: float, rows: int) -> None:
        """Go back to point ``k`` at ``t`` [s] with ``rows`` rows recorded, not ended."""
        self.k, self.t, self.rows = k, t, rows
        self.status, self.reason, self.error, self.ended = (
            "completed",
            "stop time reached",
            None,
            False,
        )


def _stop_arrays(
    scenario: Scenario, signal_index: dict[str, int]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions in the signal vector, lower and upper bounds of the stop conditions."""
    idx, below, above = [], [], []
    for i, s in enumerate(scenario.stop):
        if s.signal not in signal_index:
            raise ScenarioError(
                scenario.file, f"stop[{i}].signal", f"'{s.signal}' is not a numeric output"
            )
        idx.append(signal_index[s.signal])
        below.append(s.below if s.below is not None else -np.inf)
        above.append(s.above if s.above is not None else np.inf)
    return np.array(idx, dtype=np.intp), np.array(below), np.array(above)


def _record_plan(
    scenario: Scenario, signal_index: dict[str, int], units: dict[str, Unit]
) -> tuple[list[str], np.ndarray, list[str]]:
    """The recorded numeric outputs, their positions, and the other recorded variables.

    ``"all"`` is every numeric output (the signal vector: FMI 3 numeric arrays element by
    element) and every scalar String or Binary output; String and Binary arrays, which are
    not recorded, are named in one warning.
    """
    if scenario.record == "all":
        names = list(signal_index)
        arrays = []
        for unit_name, unit in units.items():
            for var in unit.interface.variables.values():
                if var.causality != "output" or var.kind in NUMERIC_KINDS:
                    continue
                if var.shape:
                    arrays.append(f"{unit_name}.{var.name}")
                elif var.kind in ("string", "binary"):
                    names.append(f"{unit_name}.{var.name}")
        if arrays:
            warnings.warn(
                f'record = "all" leaves out the array outputs {", ".join(arrays)} '
                "(String and Binary arrays are not recorded)",
                RuntimeWarning,
                stacklevel=4,
            )
    else:
        names = list(scenario.record)
    real, other = [], []
    for i, sig in enumerate(names):
        if sig in signal_index:
            real.append(sig)
            continue
        unit, var = split_signal(sig, units)
        if unit not in units or var not in units[unit].interface.variables:
            raise ScenarioError(scenario.file, f"record.signals[{i}]", f"unknown signal '{sig}'")
        other.append(sig)
    return real, np.array([signal_index[s] for s in real], dtype=np.intp), other


__all__ = ["RunState"]

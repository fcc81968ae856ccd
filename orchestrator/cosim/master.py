"""The master algorithm: couples units on a fixed communication step.

At every communication point t_k = t_0 + k·h (k an integer counter):

1. *Point solve* (``gauss-seidel``, the default): units are evaluated in the
   topological order of the direct-feedthrough graph (edge A -> B when an output
   of A feeds an input of B on which an output of B depends at the same
   instant, as the FMUs declare in their ModelStructure). Strongly connected
   groups of that graph are algebraic loops (two units whose outputs each depend
   at once on the other's, such as a force and an acceleration); they are solved
   by Newton's method on the loop's internal inputs, with a finite-difference
   Jacobian kept between points and refreshed when convergence slows. With
   ``solve_loops = false`` a loop is evaluated once in order, i.e. torn with a
   one-step delay.
   ``jacobi``: outputs read right after the step are passed to all inputs at
   once, as libcosim's fixed-step algorithm does (feedthrough paths lag by one
   step). With every unit an FMU, the step of all units is one call of a C
   kernel (``orchestrator/cosim/native/jacobi_kernel.c``; same calls, same results).
   In the default mode without step retries, a system of FMUs and function
   units (stateless Python units whose outputs a casadi Function computes) runs
   whole steps, loop solves, records and stop tests included, in a C kernel
   (``orchestrator/cosim/native/gs_kernel.c``; same calls, same results).
2. Record the point and test the stop conditions on consistent values.
3. Save every unit's state (if retries are enabled), step every unit over
   [t_k, t_k + h] with inputs held. A unit that rejects the step makes the
   master restore all states and retry the interval in two halves, up to
   ``max_step_retries`` times.

The parts live beside this module: :mod:`~orchestrator.cosim.assembly` (units,
parameters, connections), :mod:`~orchestrator.cosim.schedule` (the point's order and
loops), :mod:`~orchestrator.cosim.loops` (the Newton solve),
:mod:`~orchestrator.cosim.algorithms` (Gauss-Seidel, Jacobi, and their native
kernels) and :mod:`~orchestrator.cosim.recording` (record rows, stop conditions).
"""

from __future__ import annotations

import dataclasses
import logging
import sys
import time as wallclock
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.cosim.algorithms import Algorithm, python_algorithm
from orchestrator.cosim.assembly import (
    apply_parameters,
    build_units,
    collect_connections,
    derive_seed,
    text_connections,
)
from orchestrator.cosim.loops import LoopState
from orchestrator.cosim.recording import RunState
from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import RunSettings, Scenario
from orchestrator.cosim.schedule import Group, Plan, make_plan, strongly_connected_components
from orchestrator.cosim.ssp import read_ssd
from orchestrator.cosim.state import SystemState
from orchestrator.cosim.units import Unit, Variable, split_signal, typed_value
from orchestrator.errors import LoopError, UnitError, UnitTerminated

_log = logging.getLogger(__name__)


@dataclass
class MasterSnapshot:
    """A saved system state (:meth:`Master.snapshot`)."""

    units: dict[str, object]
    k: int
    t: float
    rows: int
    y: np.ndarray
    previous_inputs: dict[str, np.ndarray]
    inputs: dict[str, np.ndarray]
    loops: list[tuple]
    retried: int


class Master:
    """Build units from a scenario and run them.

    Parameters
    ----------
    scenario : Scenario
        The checked scenario.
    units : dict of str to Unit, optional
        Units to use instead of building them from the system (tests with mock
        units; campaign workers that reuse instances). Units given here are
        not closed by :meth:`close`.
    """

    use_jacobi_kernel: bool = True  # set False (class or instance) to force the Python path
    use_gs_kernel: bool = True  # set False (class or instance) to force the Python path

    def __init__(self, scenario: Scenario, units: dict[str, Unit] | None = None) -> None:
        self.scenario = scenario
        self.units: dict[str, Unit] = dict(units or {})
        self._owned: list[str] = []
        self.system = read_ssd(scenario.system)
        try:
            build_units(scenario, self.system, self.units, self._owned)
            self.seeds = apply_parameters(scenario, self.units)
            self.connections = collect_connections(scenario, self.units, self.system.connections)
            signal_connections, texts = text_connections(self.connections, self.units)
            extrapolating = {
                n for n, u in self.units.items() if getattr(u, "can_interpolate_inputs", False)
            }
            interfaces = {n: u.interface for n, u in self.units.items()}
            self.plan: Plan = make_plan(interfaces, signal_connections, extrapolating)
            for name, unit in self.units.items():
                unit.select_inputs(self.plan.inputs[name])
            self.state = SystemState.build(self.units, self.plan, texts, signal_connections)
            self._fresh = _fresh_states(self.units)
            self._signals: _SignalVariables | None = None
        except BaseException:
            self.close()
            raise

    def restart(self, scenario: Scenario) -> None:
        """Make this master ready to run ``scenario`` from the start, as a new one would.

        ``scenario`` must be this master's scenario with other parameter values or run seed
        (e.g. the next run of a campaign): same system, units, connections, stop conditions,
        records and run settings. Every unit goes back to its state before the first run
        (an FMU by ``fmi2Reset``/``fmi3Reset``, a Python unit to its saved state), takes
        the parameters of ``scenario``, and the master's buffers and loop Jacobians start
        afresh: the run gives the records of a new master, bit for bit.

        Raises
        ------
        ScenarioError
            A parameter value ``scenario`` sets is not valid (naming its key).
        UnitError
            A unit cannot be reset.
        """
        for name, unit in self.units.items():
            fresh = self._fresh.get(name)
            if fresh is None:
                unit.reset()  # type: ignore[attr-defined]
            else:
                unit.set_state(fresh)
        self.scenario = scenario
        self.seeds = apply_parameters(scenario, self.units)
        self.state.reset()  # the buffers a new master would have, in place
        if hasattr(self, "_run"):
            self._previous_run = self._run  # its record arrays serve the next run
            del self._run

    @property
    def can_restart(self) -> bool:
        """Whether :meth:`restart` works: every unit can be reset (FMUs) or was saved
        before its first run (Python units)."""
        return all(n in self._fresh or hasattr(u, "reset") for n, u in self.units.items())

    # ------------------------------------------------------------------ the plan

    @property
    def groups(self) -> list[Group]:
        """The point's evaluations in order (:attr:`Plan.groups`)."""
        return self.plan.groups

    @property
    def loops(self) -> list[LoopState]:
        """The algebraic loops with their solver state, in schedule order."""
        return self.state.loops

    @property
    def order(self) -> list[str]:
        """Every unit, in stepping order."""
        return self.plan.order

    @property
    def y(self) -> np.ndarray:
        """The signal vector: every unit's Real outputs at the current point."""
        return self.state.y

    @property
    def retried_steps(self) -> int:
        """Steps rejected by a unit and redone in halves so far."""
        return self.state.retried_steps

    # ------------------------------------------------------------------ stepping API

    def start(self) -> None:
        """Initialise every unit and solve the first communication point.

        Then :meth:`step` advances one communication step at a time,
        :meth:`snapshot` / :meth:`restore` save and restore the whole system
        (units and master) at a point, and :meth:`result` collects the run.
        A unit that fails ends the run with status ``error`` (no exception).
        """
        sc, settings = self.scenario, self.without_impossible_retries(self.scenario.run)
        self._run = RunState.start(
            sc,
            self.plan.signal_index,
            self.units,
            self.y,
            self.order,
            previous=getattr(self, "_previous_run", None),
        )
        self._previous_run = None
        self.algorithm: Algorithm = python_algorithm(self.state, settings)
        self.kernel_fallback: str | None = None  # why the run is on the Python path
        native_wanted = (
            self.use_jacobi_kernel if settings.algorithm == "jacobi" else self.use_gs_kernel
        )
        try:
            self.algorithm.initialize(settings.start_time)
            self._run.arrive(self.algorithm.solve_point)
            self.kernel_fallback = self._take_native() if native_wanted else None
        except UnitTerminated as request:
            self._run.terminated(request)
        except (UnitError, LoopError) as exc:
            self._run.fail(exc)

    def _take_native(self) -> str | None:
        """Switch to the algorithm's C kernel; where none applies, say why in one log line
        (once per run) and return the reason."""
        native = self.algorithm.native(self._run)
        if not isinstance(native, str):
            self.algorithm = native
            return None
        _log.info("scenario '%s' runs on the Python path: %s", self.scenario.name, native)
        return native

    def without_impossible_retries(self, settings: RunSettings) -> RunSettings:
        """``settings`` with ``max_step_retries = 0`` when a unit cannot save its state
        (a retry restores every unit) or cannot take a varying step (a retry halves it:
        FMI's ``canHandleVariableCommunicationStepSize``), with one warning naming those
        units."""
        if settings.max_step_retries == 0:
            return settings
        reasons = []
        for attribute, why in (
            ("can_save_state", "cannot save its state"),
            ("can_vary_step", "cannot take a varying communication step"),
        ):
            cannot = [n for n, u in self.units.items() if not getattr(u, attribute, True)]
            if cannot:
                reasons.append(f"unit {', '.join(repr(n) for n in cannot)} {why}")
        if not reasons:
            return settings
        warnings.warn(
            f"{'; '.join(reasons)}: steps are not retried "
            f"(max_step_retries = {settings.max_step_retries} ignored)",
            RuntimeWarning,
            stacklevel=3,
        )
        return dataclasses.replace(settings, max_step_retries=0)

    @property
    def running(self) -> bool:
        """True between :meth:`start` and the end of the run."""
        return hasattr(self, "_run") and not self._run.ended

    @property
    def time(self) -> float:
        """Time of the current communication point [s]."""
        return self._run.t

    def step(self) -> bool:
        """Advance one communication step; True while the run goes on."""
        return self.advance(1)

    def advance(self, max_steps: int) -> bool:
        """Advance up to ``max_steps`` communication steps (a native kernel does them in one
        call); True while the run goes on."""
        if self._run.ended:
            return False
        self._advance(max_steps)
        return not self._run.ended

    def _advance(self, max_steps: int) -> None:
        """Up to ``max_steps`` steps; a failing unit or loop ends the run with its error."""
        try:
            self.algorithm.advance(self._run, max_steps)
        except UnitTerminated as request:
            self._run.terminated(request)
        except (UnitError, LoopError) as exc:
            self._run.fail(exc)

    def snapshot(self) -> MasterSnapshot:
        """The whole system at the current point: every unit's state and the master's own
        (point counter, signal vector, loop Jacobians, extrapolation history, records)."""
        st, state = self._run, self.state
        return MasterSnapshot(
            units={n: u.get_state() for n, u in self.units.items()},
            k=st.k,
            t=st.t,
            rows=st.rows,
            y=self.y.copy(),
            previous_inputs={n: b.copy() for n, b in state.in_prev.items()},
            inputs={n: b.copy() for n, b in state.in_buf.items()},
            loops=[
                (
                    lp.jacobian.copy() if lp.jacobian is not None else None,
                    lp.inverse.copy() if lp.inverse is not None else None,
                    len(lp.iterations),
                )
                for lp in self.loops
            ],
            retried=state.retried_steps,
        )

    def restore(self, snap: MasterSnapshot) -> None:
        """Return to a :meth:`snapshot`: the run continues from there as it did then."""
        state = self.state
        for name, token in snap.units.items():
            self.units[name].set_state(token)
        self._run.restart_at(snap.k, snap.t, snap.rows)
        self.y[:] = snap.y
        for name, buf in snap.previous_inputs.items():
            state.in_prev[name][:] = buf
        for name, buf in snap.inputs.items():
            state.in_buf[name][:] = buf
        for lp, (jac, inv, n) in zip(self.loops, snap.loops, strict=True):
            lp.jacobian = None if jac is None else jac.copy()
            lp.inverse = None if inv is None else inv.copy()
            del lp.iterations[n:]
        state.retried_steps = snap.retried

    def free_snapshot(self, snap: MasterSnapshot) -> None:
        """Release the unit states of a snapshot."""
        for name, token in snap.units.items():
            self.units[name].free_state(token)
        snap.units.clear()

    def result(self) -> RunResult:
        """The run so far (all of it once ended)."""
        sc, run, st = self.scenario, self.scenario.run, self._run
        kernel = self.algorithm.kernel_name
        metadata = {
            "scenario": sc.name,
            "scenario_file": sc.file,
            "system": str(sc.system),
            "algorithm": run.algorithm,
            "solve_loops": run.solve_loops,
            "step": run.step,
            "master_seed": run.seed,
            "seeds": dict(self.seeds),
            "steps_done": st.k,
            "retried_steps": self.retried_steps,
            "jacobi_kernel": kernel == "jacobi_kernel",
            "gs_kernel": kernel == "gs_kernel",
            "kernel": kernel or "python",  # the path that stepped the run
            "kernel_fallback": self.kernel_fallback,  # why not a kernel
            "wall_time_s": wallclock.perf_counter() - st.started,
            "loops": [
                {
                    "units": lp.units,
                    # integers: their sum is exact, so this is numpy's mean, bit for bit
                    "mean_evaluations": sum(lp.iterations) / len(lp.iterations)
                    if lp.iterations
                    else 0.0,
                    "max_evaluations": int(max(lp.iterations)) if lp.iterations else 0,
                }
                for lp in self.loops
            ],
            "order": self.order,
        }
        signals = self._signal_variables()
        end_values = {
            name: typed_value(kind, self.y[i]) for name, i, kind in signals.end_value_kinds
        }
        recorded = st.rec_names + st.other_names
        variables = signals.variables
        for name in recorded:  # a recorded parameter is no signal
            if name not in variables:
                variables[name] = self._variable_of_signal(name)
        units = {s: variables[s].unit for s in recorded}
        types = {s: variables[s].type for s in recorded}
        return st.result(end_values, units, metadata, types)

    def _signal_variables(self) -> _SignalVariables:
        """The variable of every signal and the kind of each end value (fixed by the
        plan: found once per master, not once per run)."""
        if self._signals is None:
            variables = {s: self._variable_of_signal(s) for s in self.plan.signal_index}
            self._signals = _SignalVariables(
                variables,
                [(s, i, variables[s].kind) for s, i in self.plan.signal_index.items()],
            )
        return self._signals

    def run(self, progress: bool | None = None) -> RunResult:
        """Initialise, step to the stop time or a stop condition, and return the result.

        Parameters
        ----------
        progress : bool, optional
            Show a progress line on stderr; by default only when stderr is a
            terminal and the run lasts more than a second.

        Returns
        -------
        RunResult
            Never raises for a failing unit: the result then has status
            ``error``, the message, and every point recorded before it.
        """
        self.start()
        st = self._run
        show = sys.stderr.isatty() if progress is None else progress
        chunk = 500 if show else max(st.n_steps, 1)  # steps between progress lines
        last = st.started
        while not st.ended:
            self._advance(chunk)
            now = wallclock.perf_counter()
            if show and now - last > 0.5 and now - st.started > 1.0:
                last = now
                sys.stderr.write(st.progress_line(now))
                sys.stderr.flush()
        if show and wallclock.perf_counter() - st.started > 1.0:
            sys.stderr.write("\n")
        return self.result()

    def _variable_of_signal(self, signal: str) -> Variable:
        """The variable of ``unit.variable``."""
        unit, var = split_signal(signal, self.units)
        return self.units[unit].interface.variables[var]

    def close(self) -> None:
        """Free the units this master created."""
        for name in self._owned:
            unit = self.units.get(name)
            if unit is not None:
                try:
                    unit.close()
                except Exception:  # noqa: BLE001 - closing must not hide the first error
                    pass
        self._owned = []

    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _fresh_states(units: dict[str, Unit]) -> dict[str, object]:
    """The state of every unit without ``reset`` (Python units), saved before its first
    run; a unit whose state cannot be saved yet is left out (the master then cannot
    :meth:`~Master.restart`)."""
    saved = {}
    for name, unit in units.items():
        if hasattr(unit, "reset") or not unit.can_save_state:
            continue
        try:
            saved[name] = unit.get_state()
        except (AttributeError, UnitError):  # state that exists only once initialised
            continue
    return saved


@dataclasses.dataclass(frozen=True)
class _SignalVariables:
    variables: dict[str, Variable]  # signal (or recorded variable) -> its variable
    end_value_kinds: list[tuple[str, int, str]]  # (signal, index in y, kind)


def run(scenario: Scenario | str | Path, progress: bool | None = None) -> RunResult:
    """Run a scenario (object or TOML path) and return its result."""
    from orchestrator.cosim.scenario import load_scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    with Master(scenario) as master:
        return master.run(progress=progress)


__all__ = ["Master", "MasterSnapshot", "derive_seed", "run", "strongly_connected_components"]

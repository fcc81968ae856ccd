"""The master's algorithms with their stepping in C: adapters of the native kernels.

:class:`NativeJacobi` and :class:`NativeGaussSeidel` are the Python algorithms
(:class:`~orchestrator.cosim.algorithms.jacobi.Jacobi`,
:class:`~orchestrator.cosim.algorithms.gauss_seidel.GaussSeidel`) whose steps are done
by the kernels of :mod:`orchestrator.cosim.native` (same calls on the same buffers,
bit-identical results), :class:`KernelJacobi` the Jacobi mode on the Gauss-Seidel kernel
(for Python units and connection transformations, which the Jacobi kernel declines).
Initialisation, and the rollback of a rejected step and its retry in halves, stay on the
Python path. Imported only when a kernel is wanted.
"""

from __future__ import annotations

from orchestrator.cosim.algorithms.gauss_seidel import GaussSeidel
from orchestrator.cosim.algorithms.jacobi import Jacobi
from orchestrator.cosim.native.gauss_seidel import (
    ACTION_GET,
    ACTION_LOOP,
    ACTION_SET_GET,
    END,
    FAILED,
    STOP,
    GaussSeidelKernel,
    GsLoopPlan,
    GsRecord,
    GsSchedule,
    GsSettings,
    GsSystem,
)
from orchestrator.cosim.native.jacobi import JacobiKernel
from orchestrator.cosim.native.kernel_reuse import run_key
from orchestrator.cosim.native.unit_binding import UnitBuffers
from orchestrator.cosim.recording import RunState
from orchestrator.cosim.scenario import RunSettings
from orchestrator.cosim.state import SystemState
from orchestrator.errors import UnitError, UnitTerminated


class NativeJacobi(Jacobi):
    """Jacobi with every step one call of ``jacobi_kernel.c`` (every unit an FMU).

    Step retries are supported: the kernel saves the states as the Python path does,
    and a rejected step is rolled back and redone in halves on the Python path.
    """

    kernel_name = "jacobi_kernel"

    def __init__(self, state: SystemState, settings: RunSettings, kernel: JacobiKernel) -> None:
        super().__init__(state, settings)
        self._kernel = kernel

    @classmethod
    def build(cls, state: SystemState, settings: RunSettings) -> NativeJacobi | str:
        """The algorithm on the kernel, or why the kernel does not apply."""
        units = [
            UnitBuffers(state.units[n], state.in_index[n], state.in_buf[n], state.out_views[n])
            for n in state.plan.order
        ]
        kernel = JacobiKernel.build(units, state.y, save_states=settings.max_step_retries > 0)
        return kernel if isinstance(kernel, str) else cls(state, settings, kernel)

    def step(self, k: int, time: float, step: float) -> None:
        """One step by the kernel; a failure as on the Python path (UnitError, or
        rollback of a rejected step and a retry in two halves while retries are left)."""
        kernel = self._kernel
        if kernel.step(time, step):
            return
        error = kernel.error(time, step)
        saved = kernel.take_states(time)  # saved at time, if the failure was in the step
        units = self.state.units
        fatal = any(getattr(u, "fatal", False) for u in units.values())
        if isinstance(error, UnitTerminated) or fatal:  # a request, or no call allowed: no retry
            for name, token in saved.items():
                units[name].free_state(token)
            raise error
        if not saved:
            raise error
        states = {name: saved[name] for name in units}
        try:
            self.retry_in_halves(states, time, step, self.settings.max_step_retries)
        finally:
            for name, token in states.items():
                units[name].free_state(token)
        self.read_all()


def _kernel_units(state: SystemState) -> list[UnitBuffers]:
    """Every unit of ``state`` with its buffers, in the plan's order."""
    return [
        UnitBuffers(
            state.units[n],
            state.in_index[n],
            state.in_buf[n],
            state.out_views[n],
            state.in_prev[n],
            state.in_slope[n],
            state.input_steps.get(n, ()),
        )
        for n in state.plan.order
    ]


def _gs_system(
    state: SystemState,
    settings: RunSettings,
    run: RunState,
    schedule: GsSchedule,
    loops: list[GsLoopPlan],
) -> GaussSeidelKernel | str:
    """The Gauss-Seidel kernel on ``state`` with ``schedule`` and ``loops`` for ``run``,
    or why it does not apply."""
    record = GsRecord(run.rec_idx, run.rec, run.times, run.stop_idx, run.stop_below, run.stop_above)
    timing = GsSettings(
        clock=settings,
        n_steps=run.n_steps,
        record_every=run.record_every,
        loop_tolerance=settings.loop_tolerance,
        loop_max_iterations=settings.loop_max_iterations,
        save_states=settings.max_step_retries > 0,
    )
    system = GsSystem(_kernel_units(state), loops, schedule, state.y, record, timing)
    # a restarted master's buffers and record are the last run's: so may its kernel be
    key = run_key(settings, run)
    kernel = GaussSeidelKernel.build(system, state.kernels.get(key))  # type: ignore[arg-type]
    if not isinstance(kernel, str):
        state.kernels.clear()  # one kernel per buffers: the last run's
        state.kernels[key] = kernel
    return kernel


class KernelStepping:
    """Many steps per call of the Gauss-Seidel kernel (``gs_kernel.c``); a step a unit
    refuses is redone in halves on the Python path (step retries) and the kernel goes
    on after it. Mixed into a Python algorithm (its ``retry_in_halves``,
    ``solve_point``)."""

    kernel_name = "gs_kernel"
    settings: RunSettings
    state: SystemState

    def __init__(
        self, state: SystemState, settings: RunSettings, kernel: GaussSeidelKernel
    ) -> None:
        super().__init__(state, settings)  # type: ignore[call-arg]  # the algorithm's
        self._kernel = kernel

    def advance(self, run: RunState, max_steps: int) -> None:
        """Up to ``max_steps`` steps by the kernel, then end or fail as the Python path."""
        kernel = self._kernel
        end = run.k + max_steps
        try:
            while True:
                code, run.k, run.rows = kernel.run(run.k, run.rows, end - run.k)
                run.t = run.time_of(run.k)
                if code != FAILED:
                    break
                self.retry_refused_step(run, kernel.error(run.t))
                if run.ended or run.k >= end:
                    return
        finally:
            kernel.free_states()
        if code == STOP:
            run.stop(kernel.stop_hit)
        elif code == END:
            run.end()

    def retry_refused_step(self, run: RunState, error: Exception) -> None:
        """After the kernel failed at point ``run.k``: raise ``error``, or, for a refused
        step with retries left, roll every unit back to the kernel's saved states and redo
        the step in halves as ``step_all`` does, then arrive at the next point."""
        units = self.state.units
        retries = self.settings.max_step_retries
        refused = self._kernel.refused_step
        if not (retries and refused and isinstance(error, UnitError)) or any(
            getattr(u, "fatal", False) for u in units.values()
        ):
            raise error
        step = self.settings.point_time(run.k + 1) - run.t
        states = self._kernel.saved_states(run.t)
        self.retry_in_halves(states, run.t, step, retries)  # type: ignore[attr-defined]
        self.after_retried_step()
        run.k += 1
        run.arrive(self.solve_point)  # type: ignore[attr-defined]

    def after_retried_step(self) -> None:
        """What the Python step does after ``step_all`` (Gauss-Seidel: nothing)."""


class NativeGaussSeidel(KernelStepping, GaussSeidel):
    """Gauss-Seidel with whole steps, point solves, records and stop tests in
    ``gs_kernel.c``, many steps per call; with step retries the kernel saves every FMU's
    state before each step (into the same state object) and a refused step is rolled
    back and redone in halves on the Python path."""

    @classmethod
    def build(
        cls, state: SystemState, settings: RunSettings, run: RunState
    ) -> NativeGaussSeidel | str:
        """The algorithm on the kernel for ``run``, or why the kernel does not apply."""
        plan = state.plan
        position = {n: i for i, n in enumerate(plan.order)}
        loops: list[GsLoopPlan] = []
        actions: list[tuple[int, int]] = []
        loop_states = iter(state.loops)
        for group in plan.groups:
            loop = next(loop_states) if group.loop is not None else None
            if loop is not None and settings.solve_loops:
                actions.append((len(loops), ACTION_LOOP))
                loops.append(GsLoopPlan(loop, [position[n] for n in loop.units]))
                continue
            for n in group.units:
                kind = ACTION_SET_GET if state.in_buf[n].size else ACTION_GET
                actions.append((position[n], kind))
        extrapolated = plan.extrapolated if settings.input_extrapolation else []
        schedule = GsSchedule(
            order=[position[n] for n in plan.order],
            reads=[position[n] for n in plan.fresh_units],
            actions=[a for a, _ in actions],
            action_kinds=[kind for _, kind in actions],
            resets=[position[n] for n in plan.reset_inputs],
            extrapolated=[position[n] for n in extrapolated],
        )
        kernel = _gs_system(state, settings, run, schedule, loops)
        return kernel if isinstance(kernel, str) else cls(state, settings, kernel)


class KernelJacobi(KernelStepping, Jacobi):
    """Jacobi on the Gauss-Seidel kernel, for the systems ``jacobi_kernel.c`` does not
    take (Python units, connection transformations): every connected input set at the
    top of each step (the transfer), every unit stepped, every output read after it;
    no loop solve, no extrapolation; the record and stop tests in C, many steps per
    call. The same calls in the same order as :class:`Jacobi`."""

    @classmethod
    def build(cls, state: SystemState, settings: RunSettings, run: RunState) -> KernelJacobi | str:
        """The algorithm on the kernel for ``run``, or why the kernel does not apply."""
        order = state.plan.order
        schedule = GsSchedule(
            order=list(range(len(order))),
            reads=list(range(len(order))),
            actions=[],
            action_kinds=[],
            resets=[],
            extrapolated=[],
            transfers=[i for i, n in enumerate(order) if state.in_buf[n].size],
        )
        kernel = _gs_system(state, settings, run, schedule, [])
        return kernel if isinstance(kernel, str) else cls(state, settings, kernel)

    def after_retried_step(self) -> None:
        """Jacobi reads every output after the (retried) step."""
        self.read_all()


__all__ = ["KernelJacobi", "NativeGaussSeidel", "NativeJacobi"]

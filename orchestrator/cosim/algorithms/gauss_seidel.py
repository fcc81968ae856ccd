"""The point-solve (Gauss-Seidel) algorithm, the master's default, on the Python path.

At every communication point the units are evaluated in the order of the plan's
schedule (:mod:`orchestrator.cosim.schedule`): outputs without feedthrough are read
first, then each group in turn (gather a unit's inputs from the signal vector and
set them, then get its outputs), an algebraic loop solved by Newton's method
(:func:`orchestrator.cosim.loops.solve_loop`) or, with ``solve_loops = false``,
evaluated once in order (torn with a one-step delay); last, the inputs of units
whose sources were evaluated after them are set once more. A step extrapolates
the inputs linearly from the last two points (``input_extrapolation``) and steps
every unit with its inputs held, with rollback and retries in halves.
"""

from __future__ import annotations

import numpy as np

from orchestrator.cosim.algorithms.base import (
    Algorithm,
    SteppedAlgorithm,
    gs_kernel_obstacle,
    python_only_links,
)
from orchestrator.cosim.loops import LoopState, solve_loop
from orchestrator.cosim.recording import RunState
from orchestrator.cosim.scenario import RunSettings
from orchestrator.cosim.state import SystemState


class GaussSeidel(SteppedAlgorithm):
    """Gauss-Seidel coupling with the point solved in the plan's order.

    The calls and buffers of every evaluation are bound once, at construction: the
    stepping then does no dictionary look-ups.
    """

    def __init__(self, state: SystemState, settings: RunSettings) -> None:
        super().__init__(state, settings)
        units, plan = state.units, state.plan

        def setter(n: str) -> tuple:
            return (state.input_setter(n), state.in_index[n], state.in_buf[n])

        def getter(n: str) -> tuple:
            return (units[n].get_outputs, state.out_views[n])

        self._reads = [getter(n) for n in plan.fresh_units]
        self._actions: list[tuple] = []
        loops = iter(state.loops)
        for group in plan.groups:
            loop = next(loops) if group.loop is not None else None
            if loop is not None and settings.solve_loops:
                self._actions.append((None, loop))
                continue
            for n in group.units:
                self._actions.append((setter(n) if state.in_buf[n].size else None, getter(n)))
        self._resets = [setter(n) for n in plan.reset_inputs]
        self._slopes = [
            (units[n].set_input_slopes, state.in_buf[n], state.in_prev[n], state.in_slope[n])
            for n in plan.extrapolated
        ]

    def initialize(self, start_time: float) -> None:
        """Initialise every unit in order, then read every output that is meaningful
        before inputs are set: the first guesses of the loops (the schedule gives the
        others)."""
        state = self.state
        order = state.plan.order
        for name in order:
            state.units[name].initialize(start_time)
        fresh = state.plan.fresh_units
        for name in order:
            unit = state.units[name]
            if name in fresh or unit.outputs_valid_at_start:
                unit.get_outputs(state.out_views[name])

    def solve_point(self, time: float) -> None:
        """Evaluate the point's schedule at ``time`` [s], loops solved."""
        # outputs without feedthrough are final after the step; units whose outputs all
        # feed through are evaluated by the schedule only
        y = self.state.y
        take = y.take  # the method: np.take's dispatch wrapper costs ~2 us a call
        settings = self.settings
        for get_outputs, view in self._reads:
            get_outputs(view)
        for setter, getter in self._actions:
            if setter is None and isinstance(getter, LoopState):
                solve_loop(getter, y, time, settings.loop_tolerance, settings.loop_max_iterations)
                continue
            if setter is not None:
                set_inputs, index, buf = setter
                take(index, out=buf)
                set_inputs(buf)
            get_outputs, view = getter
            get_outputs(view)
        for set_inputs, index, buf in self._resets:
            take(index, out=buf)
            set_inputs(buf)
        if self.state.text_links:
            self.state.pass_texts()

    def step(self, k: int, time: float, step: float) -> None:
        """Extrapolate the inputs (if enabled) and step every unit from ``time``."""
        if self.settings.input_extrapolation:
            self.set_slopes(k, step)
        self.step_all(time, step, self.settings.max_step_retries)

    def set_slopes(self, k: int, h: float) -> None:
        """Linear extrapolation of each input over the coming step from the last two points."""
        for set_input_slopes, buf, prev, slope in self._slopes:
            if k > 0:
                np.subtract(buf, prev, out=slope)
                slope /= h
                set_input_slopes(slope)
            prev[:] = buf

    def prepare_interval(self, start: float) -> None:
        """A retried half step begins with the point solved at ``start``."""
        self.solve_point(start)

    def native(self, run: RunState) -> Algorithm | str:
        """The C kernel (``gs_kernel.c``), or why it does not apply: a recorded signal
        that is not a Real output, the run ended, String links or connection
        transformations, or a unit the kernel cannot call (or, with step retries, roll
        back): :meth:`~orchestrator.cosim.native.gauss_seidel.GaussSeidelKernel.build`."""
        state = self.state
        obstacle = gs_kernel_obstacle(run)
        if obstacle:
            return obstacle
        links = python_only_links(state)  # (transformations: the kernel's build decides)
        if links:
            return links
        from orchestrator.cosim.algorithms.native import NativeGaussSeidel

        return NativeGaussSeidel.build(state, self.settings, run)


__all__ = ["GaussSeidel"]

"""The master's signal vector and per-unit buffers, shared by the algorithms.

:class:`SystemState` holds the units, their :class:`~orchestrator.cosim.schedule.Plan`
and the arrays every algorithm (Python or native) reads and writes in place: the
signal vector ``y`` (every Real output), each unit's view of it, and each unit's
input buffers. The arrays are allocated once; native kernels point into them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from orchestrator.cosim.loops import LoopMember, LoopState
from orchestrator.cosim.schedule import Plan
from orchestrator.cosim.ssp import Connection
from orchestrator.cosim.ssp_transforms import Step, apply_steps
from orchestrator.cosim.units import Unit


@dataclass(eq=False)
class SystemState:
    """The units, their plan and the buffers of a run.

    Attributes
    ----------
    units : dict of str to Unit
        Every unit, by name.
    plan : Plan
        Signal positions and the point's schedule.
    y : ndarray
        The signal vector: every unit's Real outputs (:attr:`Plan.signal_index`).
    out_views : dict of str to ndarray
        Each unit's outputs, a view of ``y``.
    in_index : dict of str to ndarray
        Per unit, positions in ``y`` of its connected inputs' sources.
    in_buf : dict of str to ndarray
        Per unit, its inputs as last set.
    in_prev, in_slope : dict of str to ndarray
        Per unit, its inputs at the previous point and their slopes (input extrapolation).
    loops : list of LoopState
        The algebraic loops of the plan, with their solver state.
    text_links : list of Connection
        String and Binary connections, passed by name before every step (outside ``y``).
    input_steps : dict of str to list
        Per unit with transformed connected inputs: (position in its inputs, the steps of
        the connection: unit conversions and transformations), applied as the inputs are
        set (:meth:`input_setter`; on the Python path only).
    retried_steps : int
        Steps rejected by a unit and redone in halves so far.
    """

    units: dict[str, Unit]
    plan: Plan
    y: np.ndarray
    out_views: dict[str, np.ndarray]
    in_index: dict[str, np.ndarray]
    in_buf: dict[str, np.ndarray]
    in_prev: dict[str, np.ndarray]
    in_slope: dict[str, np.ndarray]
    loops: list[LoopState] = field(default_factory=list)
    retried_steps: int = 0
    text_links: list[Connection] = field(default_factory=list)
    input_steps: dict[str, list[tuple[int, tuple[Step, ...]]]] = field(default_factory=dict)
    #: native kernels bound to these buffers, by what else they are bound to (a run's
    #: record and settings): a restarted master's next run takes its kernel from here
    kernels: dict[tuple, object] = field(default_factory=dict)

    @classmethod
    def build(
        cls,
        units: dict[str, Unit],
        plan: Plan,
        text_links: list[Connection] | None = None,
        signal_links: list[Connection] | None = None,
    ) -> SystemState:
        """Allocate the buffers of ``plan`` for ``units``; ``text_links`` are the String
        and Binary connections, ``signal_links`` the others (those with steps on their
        way give :attr:`input_steps`)."""
        y = np.zeros(plan.n_signals)
        names = plan.names
        inputs = plan.inputs
        state = cls(
            units=units,
            plan=plan,
            y=y,
            out_views={n: y[plan.slices[n]] for n in names},
            in_index={n: np.array(plan.input_sources[n], dtype=np.intp) for n in names},
            in_buf={n: np.zeros(len(inputs[n])) for n in names},
            in_prev={n: np.zeros(len(inputs[n])) for n in names},
            in_slope={n: np.zeros(len(inputs[n])) for n in names},
            text_links=list(text_links or []),
        )
        for c in signal_links or []:
            if c.steps:
                position = inputs[c.target_unit].index(c.target_var)
                state.input_steps.setdefault(c.target_unit, []).append((position, c.steps))
        state.loops = [
            LoopState(
                units=loop.units,
                source_index=loop.source_index,
                members=[state.loop_member(n) for n in loop.units],
            )
            for loop in plan.loops
        ]
        return state

    def reset(self) -> None:
        """Every buffer back to zero and every loop without Jacobian or history, as
        :meth:`build` makes them, in place: a restarted master keeps its buffers, and
        the kernel bound to them (:attr:`kernels`) stays valid."""
        self.y.fill(0.0)
        for buffers in (self.in_buf, self.in_prev, self.in_slope):
            for buffer in buffers.values():
                buffer.fill(0.0)
        for loop in self.loops:
            loop.jacobian = loop.inverse = None
            loop.iterations = []
        self.retried_steps = 0

    def pass_texts(self, propagate: bool = True) -> None:
        """Every String and Binary connection's source value into its target.

        ``propagate`` (Gauss-Seidel, at the end of a point solve): a target's output that
        depends on its text input (a chain a -> b -> c) is passed on: the connections are
        passed until no value changes, at most once per connection. Without (Jacobi, at the
        top of a step): every source is read first, then every target set, all with the
        point's values, as libcosim passes them.
        """
        units = self.units
        if not propagate:
            values = [units[c.source_unit].get_value(c.source_var) for c in self.text_links]
            for c, value in zip(self.text_links, values, strict=True):
                units[c.target_unit].set_value(c.target_var, value)
            return
        passed: dict[int, object] = {}
        for _ in range(len(self.text_links)):
            changed = False
            for i, c in enumerate(self.text_links):
                value = units[c.source_unit].get_value(c.source_var)
                if i in passed and passed[i] == value:
                    continue
                units[c.target_unit].set_value(c.target_var, value)
                passed[i], changed = value, True
            if not changed:
                return

    def input_setter(self, name: str) -> Callable[[np.ndarray], None]:
        """Unit ``name``'s ``set_inputs``; for a unit with transformed inputs, one that
        first takes each of them through its connection's steps, in the buffer (which
        then holds the inputs as the unit got them)."""
        set_inputs = self.units[name].set_inputs
        transformed = self.input_steps.get(name)
        if not transformed:
            return set_inputs

        def set_transformed_inputs(values: np.ndarray) -> None:
            for position, steps in transformed:
                values[position] = apply_steps(steps, float(values[position]))
            set_inputs(values)

        return set_transformed_inputs

    def loop_member(self, name: str) -> LoopMember:
        """Unit ``name``'s calls and buffers as a loop solve uses them (a ``LoopMember``)."""
        unit = self.units[name]
        return (
            self.input_setter(name),
            self.in_index[name],
            self.in_buf[name],
            unit.get_outputs,
            self.out_views[name],
        )


__all__ = ["SystemState"]

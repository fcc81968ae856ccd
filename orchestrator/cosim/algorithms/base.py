"""What every master algorithm provides, and the stepping shared by the Python ones.

An :class:`Algorithm` couples the units of a :class:`~orchestrator.cosim.state.SystemState`:
it initialises them, solves a communication point, and advances the run by whole
communication steps, each ended by the run's arrival at the next point
(:meth:`~orchestrator.cosim.recording.RunState.arrive`: point solve, record, stop
test). The Python implementations step one unit call at a time
(:class:`SteppedAlgorithm`); a native one hands whole steps to a C kernel.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Protocol

from orchestrator.cosim.recording import RunState
from orchestrator.cosim.scenario import NANOSECONDS, RunSettings
from orchestrator.cosim.state import SystemState
from orchestrator.errors import UnitError, UnitTerminated


class Algorithm(Protocol):
    """A master algorithm bound to a system's state and run settings."""

    #: the C kernel that does the stepping (``"gs_kernel"``, ``"jacobi_kernel"``), or None
    kernel_name: str | None

    def initialize(self, start_time: float) -> None:
        """Initialise every unit at ``start_time`` [s] and read the outputs it makes valid."""

    def solve_point(self, time: float) -> None:
        """Make the signal vector consistent at communication point ``time`` [s]."""

    def advance(self, run: RunState, max_steps: int) -> None:
        """Up to ``max_steps`` communication steps, each with the run's arrival at the
        next point; stops early when the run ends.

        Raises
        ------
        UnitError, LoopError
            A unit or an algebraic loop failed (the master ends the run with it).
        """

    def native(self, run: RunState) -> Algorithm | str:
        """The same algorithm on a C kernel for this run, or why none applies (one line)."""


class SteppedAlgorithm(ABC):
    """The Python stepping of an algorithm: :meth:`step` by :meth:`step`.

    Subclasses provide :meth:`initialize`, :meth:`solve_point`, :meth:`step` and
    :meth:`prepare_interval`, and may offer a native twin (:meth:`native`).

    Parameters
    ----------
    state : SystemState
        The units, their plan and buffers.
    settings : RunSettings
        The scenario's run settings.
    """

    kernel_name: str | None = None

    def __init__(self, state: SystemState, settings: RunSettings) -> None:
        self.state = state
        self.settings = settings
        self._order = [state.units[n] for n in state.plan.order]
        # units whose completed step may ask to end the run after it (FMI 3.0's
        # terminateSimulation with fmi3OK): asked once the next point is reached
        self._requests = [
            u.termination_request for u in self._order if hasattr(u, "termination_request")
        ]

    def advance(self, run: RunState, max_steps: int) -> None:
        """Up to ``max_steps`` steps: :meth:`step`, then the arrival at the next point."""
        solve_point = self.solve_point
        point_time = self.settings.point_time
        for _ in range(max_steps):
            if run.ended:
                return
            # h_k = t_{k+1} - t_k of the integer-nanosecond clock (equal to the step up to
            # the last bits)
            self.step(run.k, run.t, point_time(run.k + 1) - run.t)
            run.k += 1
            run.arrive(solve_point)
            for take_request in self._requests:
                request = take_request()
                if request is not None and not run.ended:
                    raise request

    def native(self, run: RunState) -> Algorithm | str:
        """No native kernel (subclasses that have one say when it applies)."""
        return f"{type(self).__name__} has no native kernel"

    @abstractmethod
    def initialize(self, start_time: float) -> None:
        """Initialise every unit at ``start_time`` [s] and read the outputs it makes valid."""

    @abstractmethod
    def solve_point(self, time: float) -> None:
        """Make the signal vector consistent at communication point ``time`` [s]."""

    @abstractmethod
    def step(self, k: int, time: float, step: float) -> None:
        """Step the system from point ``k`` at ``time`` over ``step`` [s]."""

    @abstractmethod
    def prepare_interval(self, start: float) -> None:
        """Set the inputs of a retried part of a step that begins at ``start`` [s]."""

    def step_all(self, time: float, step: float, retries: int) -> None:
        """Step every unit over [time, time + step] with its inputs held.

        With ``retries`` > 0 every unit's state is saved first: a unit that rejects
        the step makes every unit return to ``time`` and the interval is redone in
        two halves (each prepared by :meth:`prepare_interval`), with one retry less.
        """
        units = self.state.units
        states = {n: u.get_state() for n, u in units.items()} if retries > 0 else None
        try:
            for unit in self._order:
                unit.do_step(time, step)
        except UnitError:
            if not states or any(getattr(u, "fatal", False) for u in units.values()):
                raise  # no retry: a fatal FMU takes no call to restore it
            self.retry_in_halves(states, time, step, retries)
        finally:
            if states:
                for name, token in states.items():
                    units[name].free_state(token)

    def retry_in_halves(
        self, states: dict[str, object], time: float, step: float, retries: int
    ) -> None:
        """Roll every unit back to ``states`` (saved at ``time``) and redo the interval
        in two halves; the caller frees the states.

        The halves meet at a whole nanosecond of the master's clock (each half's step is
        the difference of its ends, as for whole steps). A unit that asks to terminate in a
        half ends the run at ``time``: the signal vector is given back its values there
        (the last consistent point)."""
        units = self.state.units
        for name, token in states.items():
            units[name].set_state(token)
        at_time = self.state.y.copy()
        # the interval's ends are points of the nanosecond clock (or halves of them)
        start_ns, end_ns = round(time * NANOSECONDS), round((time + step) * NANOSECONDS)
        middle = ((start_ns + end_ns) // 2) / NANOSECONDS
        try:
            for start, end in ((time, middle), (middle, time + step)):
                self.prepare_interval(start)
                self.step_all(start, end - start, retries - 1)
        except UnitTerminated:
            self.state.y[:] = at_time
            raise
        self.state.retried_steps += 1


def python_only_links(state: SystemState) -> str | None:
    """Why the connections of ``state`` keep a run on the Python path (String or Binary
    links: the kernels pass numbers only), or None. (Affine connection transformations
    are applied in C; a mapping one keeps the Python path, said by the Gauss-Seidel
    kernel's build.)"""
    if state.text_links:
        return "String or Binary connections are passed on the Python path"
    return None


def gs_kernel_obstacle(run: RunState) -> str | None:
    """Why ``run`` cannot go on on the Gauss-Seidel kernel, which records in C (a recorded
    signal that is not a Real output, or the run ended at its start), or None."""
    if run.other_names:
        return f"recorded signals that are not Real outputs ({', '.join(run.other_names)})"
    if run.ended:
        return "the run ended at its start"
    return None


__all__ = ["Algorithm", "SteppedAlgorithm", "gs_kernel_obstacle", "python_only_links"]

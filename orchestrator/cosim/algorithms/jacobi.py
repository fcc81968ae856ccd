"""The Jacobi algorithm (libcosim's fixed-step algorithm) on the Python path.

Outputs read right after the step are passed to all inputs at once: every
feedthrough path lags by one step, there is no point solve. The initialisation
follows libcosim's ``fixed_step_algorithm::initialize`` (:meth:`Jacobi.initialize`).
"""

from __future__ import annotations

from orchestrator.cosim.algorithms.base import (
    Algorithm,
    SteppedAlgorithm,
    gs_kernel_obstacle,
    python_only_links,
)
from orchestrator.cosim.recording import RunState
from orchestrator.cosim.scenario import RunSettings
from orchestrator.cosim.state import SystemState


class Jacobi(SteppedAlgorithm):
    """Jacobi coupling: transfer, step every unit, read every output.

    The transfer and the read are bound once, at construction: ``y.take`` into each
    unit's input buffer and ``set_inputs``; ``get_outputs`` into each unit's view of
    ``y``, in the plan's order.
    """

    def __init__(self, state: SystemState, settings: RunSettings) -> None:
        super().__init__(state, settings)
        units, order = state.units, state.plan.order
        self._transfers = [
            (state.input_setter(n), state.in_index[n], state.in_buf[n])
            for n in order
            if state.in_buf[n].size
        ]
        self._reads = [(units[n].get_outputs, state.out_views[n]) for n in order]

    def initialize(self, start_time: float) -> None:
        """Initialise every unit the way libcosim's fixed-step algorithm does.

        ``fixed_step_algorithm::initialize`` with N units: enter
        initialisation mode; N rounds of *set the pending inputs, read the
        outputs, transfer along the connections* (the first round sets only
        the start values); then set the last transferred inputs, leave
        initialisation mode, read the outputs and transfer once more. The
        first ``fmi2DoStep`` sees the inputs of that last transfer (ours is
        the transfer at the top of the first step). Units that cannot split
        their initialisation (no ``enter_initialization``) are initialised
        at once at the start.

        The rounds matter for FMUs whose initial state depends on their
        inputs (DrydenWind draws its initial filter state with scales for
        the altitude input): they see the connected values, not only the
        start values.
        """
        units = self.state.units
        split = {}
        for name in self.state.plan.order:
            unit = units[name]
            enter = getattr(unit, "enter_initialization", None)
            split[name] = enter is not None
            if enter is not None:
                enter(start_time)
            else:
                unit.initialize(start_time)
        self.read_all()
        for _ in range(len(units) - 1):
            self.transfer()
            self.read_all()
        self.transfer()
        for name in self.state.plan.order:
            if split[name]:
                units[name].exit_initialization()  # type: ignore[attr-defined]
        self.read_all()

    def solve_point(self, time: float) -> None:
        """Nothing to solve: the outputs were read right after the step (and every input is
        set at the top of the next, :meth:`transfer`)."""

    def step(self, k: int, time: float, step: float) -> None:
        """Transfer the outputs to the inputs, step every unit, read the outputs."""
        self.transfer()
        self.step_all(time, step, self.settings.max_step_retries)
        self.read_all()

    def transfer(self) -> None:
        """Every connected input set from the signal vector, and every String and Binary
        input from its source (:meth:`SystemState.pass_texts`): all of them the values of
        the same point, as libcosim passes them."""
        take = self.state.y.take  # the method: np.take's dispatch wrapper costs ~2 us a call
        for set_inputs, index, buf in self._transfers:
            take(index, out=buf)
            set_inputs(buf)
        if self.state.text_links:
            self.state.pass_texts(propagate=False)

    def read_all(self) -> None:
        """Every unit's outputs into the signal vector."""
        for get_outputs, view in self._reads:
            get_outputs(view)

    def prepare_interval(self, start: float) -> None:
        """A retried part of a step begins with the outputs read and transferred."""
        self.read_all()
        self.transfer()

    def native(self, run: RunState) -> Algorithm | str:
        """The C kernel, or why none applies: ``jacobi_kernel.c`` when every unit is an FMU
        unit and no connection is transformed
        (:meth:`~orchestrator.cosim.native.jacobi.JacobiKernel.build`), else the
        Gauss-Seidel kernel in Jacobi's order (:class:`~orchestrator.cosim.algorithms.
        native.KernelJacobi`: Python units and affine transformations in C); String links
        keep the Python path."""
        state = self.state
        links = python_only_links(state)
        if links:
            return links
        from orchestrator.cosim.algorithms.native import KernelJacobi, NativeJacobi

        if not state.input_steps:
            native = NativeJacobi.build(state, self.settings)
            if not isinstance(native, str):
                return native
        return gs_kernel_obstacle(run) or KernelJacobi.build(state, self.settings, run)


__all__ = ["Jacobi"]

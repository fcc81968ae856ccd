"""A made-up :class:`~orchestrator.cosim.function_block.FunctionBlock` for the core's tests.

Not the kite's law: a generic block that exercises what any block may have, for the
tests of :mod:`orchestrator.cosim.function_unit` and the Gauss-Seidel kernel's native
call (tests/cosim/test_function_unit_kernel.py). It closes the plant's open inputs::

    u_alpha = gain (alpha_set - alpha) + trim[0]       [V]
    u_e     = u_e0 + trim[1] reel_speed                [V]
    margin  = sqrt(alpha - alpha_floor)                [rad^0.5], NaN below the floor
    status  = 1 while alpha < alpha_min                (code OUT_OF_RANGE), else 0

with the table ``trim`` = (pitch trim [V], reel-speed gain [V.s/m]). Both ways a block
can fail are there: a status code (``alpha < alpha_min``) and an output that is not
finite (``alpha < alpha_floor``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from orchestrator.cosim.function_block import (
    BlockFailure,
    BlockParameter,
    BlockTable,
    FunctionBlock,
)
from orchestrator.cosim.function_unit import FunctionUnit
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.errors import UnitError

#: the block's status code: alpha below alpha_min
OUT_OF_RANGE = 1

PARAMETERS = (
    BlockParameter("alpha_set", 0.0, "rad", "pitch set point"),
    BlockParameter("gain", 0.0, "V/rad", "pitch feedback gain"),
    BlockParameter("u_e0", 20.0, "V", "motor voltage at zero reel speed"),
    BlockParameter("alpha_min", -1.5, "rad", "smallest admissible alpha"),
    BlockParameter("alpha_floor", -1.5, "rad", "alpha below which margin is not finite"),
)


def made_up_block(trim: tuple[float, float] = (0.5, 2.0)) -> FunctionBlock:
    """The block (module docstring), its table ``trim`` defaulting to ``trim``."""
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", len(PARAMETERS))
    table = ca.SX.sym("trim", 2)
    alpha, reel_speed = u[0], u[1]
    alpha_set, gain, u_e0, alpha_min, alpha_floor = (p[i] for i in range(len(PARAMETERS)))
    y = ca.vertcat(
        gain * (alpha_set - alpha) + table[0],
        u_e0 + table[1] * reel_speed,
        ca.sqrt(alpha - alpha_floor),
        ca.if_else(alpha < alpha_min, float(OUT_OF_RANGE), 0.0),
    )
    return FunctionBlock(
        identifier="MadeUpFeedback",
        function=ca.Function("made_up_feedback", [u, p, table], [y]),
        inputs=("alpha", "reel_speed"),
        outputs=("u_alpha", "u_e", "margin", "status"),
        parameters=PARAMETERS,
        tables=(BlockTable("trim", np.array(trim, dtype=np.float64), "pitch trim, reel gain"),),
        signal_units={
            "alpha": "rad",
            "reel_speed": "m/s",
            "u_alpha": "V",
            "u_e": "V",
            "margin": "",
            "status": "1",
        },
        status="status",
        failures=(BlockFailure(OUT_OF_RANGE, "is below alpha_min", "alpha"),),
        description="A made-up feedback for the core's tests.",
    )


class MadeUpFeedback(FunctionUnit):
    """The made-up block as a Python unit (options: its parameters by name)."""

    def default_block(self) -> FunctionBlock:
        return made_up_block()


class OverriddenFeedback(MadeUpFeedback):
    """A subclass that changes ``evaluate``: the kernel must not bypass it."""

    def evaluate(self, time: float) -> None:
        super().evaluate(time)
        self.y[0] *= 0.5


class PlainFeedback(PythonUnit):
    """The pitch law of the block (trim 0.5 V, u_e = 20 V) as a plain Python unit, not a
    function unit: the kernel calls it back. Options: ``gain``, ``alpha_set``,
    ``fail_at`` (its evaluation raises ValueError from that time [s] on),
    ``refuse_at`` (a step of more than 7.5 ms from that time [s] is refused: a step
    retry's halves are taken)."""

    inputs = ("alpha", "reel_speed")
    outputs = ("u_alpha", "u_e")
    feedthrough = {"u_alpha": {"alpha"}}

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.gain = self.alpha_set = 0.0
        self.fail_at = self.refuse_at = float("inf")

    def configure(self, options: dict[str, object]) -> None:
        o = dict(options)
        self.gain = float(o.pop("gain", 0.0))  # type: ignore[arg-type]
        self.alpha_set = float(o.pop("alpha_set", 0.0))  # type: ignore[arg-type]
        self.fail_at = float(o.pop("fail_at", float("inf")))  # type: ignore[arg-type]
        self.refuse_at = float(o.pop("refuse_at", float("inf")))  # type: ignore[arg-type]
        super().configure(o)

    def advance(self, time: float, step: float) -> None:
        if abs(time - self.refuse_at) < 1e-9 and step > 0.0075:
            raise UnitError(self.name, "advance", "discard", time, "made-up refusal")

    def evaluate(self, time: float) -> None:
        if time >= self.fail_at:
            raise ValueError(f"made-up failure at {time!r}")
        self.y[:] = (self.gain * (self.alpha_set - self.u[0]) + 0.5, 20.0)


class StatefulFeedback(PlainFeedback):
    """The plain feedback with its gain as saved state: the kernel cannot roll it back."""

    state_attributes = ("gain",)


__all__ = [
    "MadeUpFeedback",
    "OUT_OF_RANGE",
    "OverriddenFeedback",
    "PlainFeedback",
    "StatefulFeedback",
    "made_up_block",
]

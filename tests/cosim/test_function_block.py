"""FunctionBlock and FunctionUnit on a made-up block (the core knows no kite).

The block: a square root with a gain, ``y = (k·√u₀, u₁ + c, status)``, status 1 when
u₀ < 0 (outside its domain), parameters k > 0 and c.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from orchestrator.cosim.function_block import (
    NON_FINITE_OUTPUT,
    BlockFailure,
    BlockParameter,
    FunctionBlock,
)
from orchestrator.cosim.function_unit import FunctionUnit
from orchestrator.errors import UnitError


def root_block() -> FunctionBlock:
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", 2)
    status = ca.if_else(u[0] < 0, 1.0, 0.0)
    y = ca.vertcat(p[0] * ca.sqrt(ca.fmax(u[0], 0.0)), u[1] + p[1], status)
    return FunctionBlock(
        identifier="Root",
        function=ca.Function("root", [u, p], [y]),
        inputs=("x", "z"),
        outputs=("root", "shifted", "status"),
        parameters=(
            BlockParameter("gain", 2.0, "1", "k", 0.0, minimum_open=True),
            BlockParameter("offset", 0.5, "m", "c", -10.0, 10.0),
        ),
        signal_units={"x": "m2", "z": "m", "root": "m", "shifted": "m", "status": "1"},
        status="status",
        failures=(BlockFailure(1, "is negative: no square root", "x"),),
    )


def test_feedthrough_comes_from_the_functions_sparsity() -> None:
    # root depends on x only, shifted on z only, and status on x through its if_else
    # condition: casadi's structural Jacobian keeps a condition's dependencies, which a
    # master needs to evaluate a status after the inputs it tests
    assert root_block().feedthrough() == {"root": {"x"}, "shifted": {"z"}, "status": {"x"}}


def test_unit_evaluates_the_block_with_its_parameters() -> None:
    unit = FunctionUnit("r", root_block())
    unit.configure({"gain": 3.0})
    unit.initialize(0.0)
    unit.set_inputs(np.array([4.0, 1.0]))
    out = np.zeros(3)
    unit.get_outputs(out)
    # exact in IEEE arithmetic: √4 = 2, 1 + 0.5 = 1.5
    assert out.tolist() == [6.0, 1.5, 0.0]
    assert unit.parameter("offset") == 0.5


def test_a_failure_names_the_signal_and_its_value() -> None:
    unit = FunctionUnit("r", root_block())
    unit.configure({})
    unit.initialize(0.0)
    unit.set_inputs(np.array([-1.0, 0.0]))
    with pytest.raises(UnitError) as info:
        unit.get_outputs(np.zeros(3))
    assert info.value.status == "discard"
    assert "x = -1 m2 is negative: no square root" in str(info.value)


def test_a_non_finite_output_is_a_failure() -> None:
    block = root_block()
    u, y = np.array([4.0, math.inf]), block.evaluate([4.0, math.inf])
    code, message = block.failure(u, y)  # type: ignore[misc]
    assert code == NON_FINITE_OUTPUT
    assert message.startswith("output shifted is not finite (inputs x = 4, z = inf")


@pytest.mark.parametrize(
    ("options", "text"),
    [
        ({"gain": 0.0}, "gain = 0.0 must be greater than 0.0"),
        ({"offset": 11.0}, "offset = 11.0 must be at most 10.0"),
        ({"gain": float("nan")}, "option gain = nan is not a number"),
        ({"gain": "2"}, "option gain = '2' is not a number"),
        ({"slope": 1.0}, "unknown options ['slope']"),
    ],
)
def test_bad_parameters_are_refused_by_name(options: dict, text: str) -> None:
    unit = FunctionUnit("r", root_block())
    with pytest.raises(UnitError, match="unit 'r'") as info:
        unit.configure(options)
    assert text in str(info.value)


def test_a_block_that_does_not_match_its_function_is_refused() -> None:
    u = ca.SX.sym("u", 1)
    p = ca.SX.sym("p", 1)
    with pytest.raises(ValueError, match="block Bad"):
        FunctionBlock("Bad", ca.Function("bad", [u, p], [u + p]), ("a", "b"), ("c",), ())

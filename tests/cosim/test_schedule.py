"""The point's schedule from a hand-made description of units: no FMU, no unit instance."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.cosim.schedule import make_plan, strongly_connected_components
from orchestrator.cosim.ssp import Connection
from orchestrator.cosim.units import UnitInterface, Variable


def interface(
    inputs: list[str], outputs: list[str], feedthrough: dict[str, set[str]]
) -> UnitInterface:
    """A unit's interface with Real inputs and outputs."""
    variables = {n: Variable(n, "input") for n in inputs}
    variables.update({n: Variable(n, "output") for n in outputs})
    return UnitInterface(variables, inputs, outputs, feedthrough)


def connect(*pairs: str) -> list[Connection]:
    """Connections from ``"unit.output -> unit.input"`` strings."""
    out = []
    for pair in pairs:
        src, dst = (side.strip().split(".") for side in pair.split("->"))
        out.append(Connection(src[0], src[1], dst[0], dst[1]))
    return out


def test_two_units_feeding_through_to_each_other_are_one_algebraic_loop() -> None:
    """a.y = f(a.u), b.y = g(b.u), a.y -> b.u, b.y -> a.u: one loop of both units,
    torn at both connections (the tear values are the two outputs)."""
    units = {
        "a": interface(["u"], ["y"], {"y": {"u"}}),
        "b": interface(["u"], ["y"], {"y": {"u"}}),
    }
    plan = make_plan(units, connect("a.y -> b.u", "b.y -> a.u"))
    assert len(plan.loops) == 1
    assert sorted(plan.loops[0].units) == ["a", "b"]
    tear = sorted(plan.loops[0].source_index.tolist())
    assert tear == sorted([plan.signal_index["a.y"], plan.signal_index["b.y"]])
    assert [g.loop is not None for g in plan.groups] == [True]


def test_a_feedthrough_chain_is_evaluated_from_its_source() -> None:
    """src (no feedthrough) -> g1 -> g2, given in the reverse order: the schedule
    evaluates g1 before g2, there is no loop, and src is read right after the step."""
    units = {
        "g2": interface(["u"], ["y"], {"y": {"u"}}),
        "g1": interface(["u"], ["y"], {"y": {"u"}}),
        "src": interface([], ["x"], {}),
    }
    plan = make_plan(units, connect("src.x -> g1.u", "g1.y -> g2.u"))
    assert plan.loops == []
    assert [g.units for g in plan.groups] == [["g1"], ["g2"]]
    assert plan.order == ["g1", "g2", "src"]  # scheduled units first, then the others
    assert plan.fresh_units == ["src"]
    assert plan.reset_inputs == []  # every source is evaluated before its reader


def test_a_path_through_an_input_without_feedthrough_is_no_loop() -> None:
    """a -> b -> a through b's input that b's output does not depend on (an integrator):
    no loop, only a is evaluated at the point, and b's input is set at its end."""
    units = {
        "a": interface(["u"], ["y"], {"y": {"u"}}),
        "b": interface(["u"], ["y"], {}),
    }
    plan = make_plan(units, connect("a.y -> b.u", "b.y -> a.u"), extrapolating={"b"})
    assert plan.loops == []
    assert [g.units for g in plan.groups] == [["a"]]
    assert plan.reset_inputs == ["b"]  # b is not evaluated by the schedule at all
    assert plan.extrapolated == ["b"]
    assert plan.inputs == {"a": ["u"], "b": ["u"]}
    np.testing.assert_array_equal(plan.input_sources["b"], [plan.signal_index["a.y"]])


def _reach(edges: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = {start}, [start]
    while todo:
        for w in edges.get(todo.pop(), ()):
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


@pytest.mark.parametrize("seed", range(20))
def test_components_are_the_strongly_connected_sets_in_reverse_topological_order(
    seed: int,
) -> None:
    """Random graphs against the definition: two nodes share a component exactly when
    each reaches the other; a component's edges lead only to components listed before it."""
    rng = np.random.default_rng(seed)
    nodes = [f"n{i}" for i in range(int(rng.integers(1, 40)))]
    edges = {v: {w for w in nodes if rng.random() < 0.08} for v in nodes}
    components = strongly_connected_components(nodes, edges)
    assert sorted(v for c in components for v in c) == sorted(nodes)
    reach = {v: _reach(edges, v) for v in nodes}
    where = {v: i for i, c in enumerate(components) for v in c}
    for v in nodes:
        for w in nodes:
            assert (where[v] == where[w]) == (w in reach[v] and v in reach[w])
        for w in edges[v]:
            assert where[w] <= where[v]  # reverse topological: successors first
    for c in components:
        assert c == sorted(c, key=nodes.index)


def test_a_chain_of_thousands_of_units_is_scheduled_in_order() -> None:
    """No recursion: a feedthrough chain far deeper than Python's recursion limit."""
    nodes = [f"u{i}.y" for i in range(5000)]
    edges = {v: ({nodes[i + 1]} if i + 1 < len(nodes) else set()) for i, v in enumerate(nodes)}
    components = strongly_connected_components(nodes, edges)
    assert [c[0] for c in reversed(components)] == nodes


def test_an_output_a_loop_reads_is_evaluated_before_the_loop() -> None:
    """a.z depends on a.v only (from a source), and c, a member of the a-b-c loop, reads
    it. A loop takes all its members' inputs before it evaluates their outputs, so a.z
    must be fresh before the loop: a's own evaluation for it stays before the loop and
    is not merged into it (as the dive's kite.ddtheta is, read by its wind estimator)."""
    units = {
        "s": interface([], ["x"], {}),
        "a": interface(["u", "v"], ["y", "z"], {"y": {"u"}, "z": {"v"}}),
        "b": interface(["p", "k"], ["w"], {"w": {"p", "k"}}),
        "c": interface(["m", "n"], ["q"], {"q": {"m", "n"}}),
    }
    links = ("s.x -> a.v", "a.y -> b.p", "b.w -> a.u", "a.y -> c.m", "a.z -> c.n", "c.q -> b.k")
    plan = make_plan(units, connect(*links))
    assert [(g.units, g.loop is not None) for g in plan.groups] == [
        (["a"], False),
        (["a", "b", "c"], True),
    ]
    tear = plan.loops[0].source_index.tolist()
    assert plan.signal_index["a.z"] not in tear

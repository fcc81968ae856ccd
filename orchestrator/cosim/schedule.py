"""The schedule of a communication point, from the units' declared feedthrough.

:func:`make_plan` turns the units' interfaces and the connections into a
:class:`Plan`: where every output lives in the master's signal vector, which
inputs each unit has connected and where their sources are, and the order of
evaluations at a point: the topological order of the direct-feedthrough graph,
whose strongly connected components are the algebraic loops. It needs no
running unit, only :class:`~orchestrator.cosim.units.UnitInterface` objects, so
it can be computed and tested on a hand-made description.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from orchestrator.cosim.ssp import Connection
from orchestrator.cosim.units import UnitInterface


def strongly_connected_components(nodes: list[str], edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm, with an explicit stack (a chain of thousands of units is as
    deep); components come out in reverse topological order, each in ``nodes`` order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    for root in nodes:
        if root in index:
            continue
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        work = [(root, iter(sorted(edges.get(root, ()))))]  # (node, its edges left)
        while work:
            v, successors = work[-1]
            w = next(successors, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges.get(w, ())))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:  # back in the caller: its low takes the callee's
                caller = work[-1][0]
                low[caller] = min(low[caller], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                out.append(comp)
    position = {v: i for i, v in enumerate(nodes)}
    return [sorted(comp, key=position.__getitem__) for comp in out]


@dataclass(frozen=True, eq=False)
class LoopPlan:
    """An algebraic loop: its units, and the positions in the signal vector of the
    sources of its internal inputs (the tear values)."""

    units: list[str]
    source_index: np.ndarray


@dataclass(frozen=True)
class Group:
    """One entry of the point's schedule: a unit evaluated alone, or the units of a loop."""

    units: list[str]
    loop: LoopPlan | None = None


@dataclass(frozen=True, eq=False)
class Plan:
    """Where the signals live and in which order a point is evaluated.

    Attributes
    ----------
    names : list of str
        The units, in the order they were given.
    signal_index : dict of str to int
        ``"unit.output"`` -> position in the signal vector (Real outputs only).
    slices : dict of str to slice
        Each unit's outputs in the signal vector.
    n_signals : int
        Length of the signal vector.
    inputs : dict of str to list of str
        Each unit's connected inputs, in connection order.
    input_sources : dict of str to list of int
        Per unit, positions in the signal vector of its inputs' sources.
    input_source_units : dict of str to list of str
        Per unit, the unit feeding each of its inputs.
    extrapolated : list of str
        Units with connected inputs that take input slopes.
    groups : list of Group
        The point's evaluations in order.
    loops : list of LoopPlan
        The algebraic loops, in schedule order.
    order : list of str
        Every unit, scheduled ones first: the stepping and initialisation order.
    reset_inputs : list of str
        Units whose inputs are set once more at the end of the point (a source was
        evaluated after them, or they were not evaluated at all).
    fresh_units : list of str
        Units with an output without feedthrough: read right after the step.
    """

    names: list[str]
    signal_index: dict[str, int]
    slices: dict[str, slice]
    n_signals: int
    inputs: dict[str, list[str]]
    input_sources: dict[str, list[int]]
    input_source_units: dict[str, list[str]]
    extrapolated: list[str]
    groups: list[Group]
    loops: list[LoopPlan]
    order: list[str]
    reset_inputs: list[str]
    fresh_units: list[str]


def make_plan(
    interfaces: Mapping[str, UnitInterface],
    connections: Sequence[Connection],
    extrapolating: Collection[str] = (),
) -> Plan:
    """The plan of a system.

    Parameters
    ----------
    interfaces : mapping of str to UnitInterface
        Every unit's interface, by name, in the master's unit order.
    connections : sequence of Connection
        The checked connections (Real output -> input, every input fed once).
    extrapolating : collection of str
        Units that take input slopes (``can_interpolate_inputs``).

    Returns
    -------
    Plan
    """
    names = list(interfaces)
    slices: dict[str, slice] = {}
    signal_index: dict[str, int] = {}
    offset = 0
    for name in names:
        outs = interfaces[name].output_names
        slices[name] = slice(offset, offset + len(outs))
        for j, o in enumerate(outs):
            signal_index[f"{name}.{o}"] = offset + j
        offset += len(outs)
    inputs: dict[str, list[str]] = {n: [] for n in names}
    input_sources: dict[str, list[int]] = {n: [] for n in names}
    input_source_units: dict[str, list[str]] = {n: [] for n in names}
    for c in connections:
        inputs[c.target_unit].append(c.target_var)
        input_sources[c.target_unit].append(signal_index[f"{c.source_unit}.{c.source_var}"])
        input_source_units[c.target_unit].append(c.source_unit)
    extrapolated = [n for n in names if inputs[n] and n in extrapolating]
    groups, node_set = _schedule_point(interfaces, connections, inputs, signal_index)
    last: dict[str, int] = {n: -1 for n in names}
    for i, g in enumerate(groups):
        for u in g.units:
            last[u] = i
    reset_inputs = [
        n
        for n in names
        if inputs[n] and (last[n] < 0 or any(last[s] > last[n] for s in input_source_units[n]))
    ]
    scheduled = [u for g in groups for u in g.units]
    order = list(dict.fromkeys(scheduled + names))
    fresh_units = [
        n for n in order if any(f"{n}.{o}" not in node_set for o in interfaces[n].output_names)
    ]
    return Plan(
        names=names,
        signal_index=signal_index,
        slices=slices,
        n_signals=offset,
        inputs=inputs,
        input_sources=input_sources,
        input_source_units=input_source_units,
        extrapolated=extrapolated,
        groups=groups,
        loops=[g.loop for g in groups if g.loop is not None],
        order=order,
        reset_inputs=reset_inputs,
        fresh_units=fresh_units,
    )


_Action = tuple[list[str], set[str], LoopPlan | None]  # units, outputs produced, loop


def _schedule_point(
    interfaces: Mapping[str, UnitInterface],
    connections: Sequence[Connection],
    inputs: dict[str, list[str]],
    signal_index: dict[str, int],
) -> tuple[list[Group], set[str]]:
    """Order the evaluations of a communication point from the declared feedthrough.

    Nodes are the outputs that depend at the same instant on a connected input;
    an edge runs from such an output to every output it reaches through a
    connection and a declared dependency. Strongly connected components are the
    algebraic loops (their tear variables: the loop's own connected inputs);
    the condensed graph, in topological order, is the evaluation schedule.
    Outputs without feedthrough are fresh once read after a step.

    Returns the groups and the set of nodes (``"unit.output"`` with feedthrough).
    """
    ft_inputs: dict[str, dict[str, set[str]]] = {}
    for n, interface in interfaces.items():
        connected = set(inputs[n])
        ft_inputs[n] = {
            o: deps & connected
            for o, deps in interface.feedthrough.items()
            if deps & connected and o in interface.output_names
        }
    owner = {f"{n}.{o}": n for n in interfaces for o in ft_inputs[n]}
    nodes = list(owner)
    node_set = set(nodes)
    edges: dict[str, set[str]] = {v: set() for v in nodes}
    for c in connections:
        src = f"{c.source_unit}.{c.source_var}"
        if src not in node_set:
            continue
        for o, deps in ft_inputs[c.target_unit].items():
            if c.target_var in deps:
                edges[src].add(f"{c.target_unit}.{o}")
    sources: dict[str, list[str]] = {n: [] for n in interfaces}
    for c in connections:  # one pass: a unit's sources in connection order
        if c.target_unit in sources:
            sources[c.target_unit].append(f"{c.source_unit}.{c.source_var}")
    components = strongly_connected_components(nodes, edges)
    components.reverse()  # topological order
    actions: list[_Action] = []
    for comp in components:
        members = set(comp)
        owners = list(dict.fromkeys(owner[v] for v in comp))
        loop = None
        if len(comp) > 1 or comp[0] in edges[comp[0]]:
            src = [signal_index[s] for u in owners for s in sources[u] if s in members]
            loop = LoopPlan(units=owners, source_index=np.array(src, dtype=np.intp))
        actions.append((owners, members, loop))
    _merge_evaluations(actions, edges, sources)
    return [Group(units=owners, loop=loop) for owners, _, loop in actions], node_set


def _merge_evaluations(
    actions: list[_Action], edges: dict[str, set[str]], sources: dict[str, list[str]]
) -> None:
    """Fewer evaluations: one of a unit can move to the next evaluation of the same
    unit when nothing in between reads what it produces, or to the previous one
    when nothing it needs is produced from there on (``actions`` changed in place)."""

    def needs(produced: set[str], since: list[_Action]) -> bool:
        made = {v for a in since for v in a[1]}
        return any(w in produced for v in made for w in edges[v])

    def reads(unit: str, signals: set[str]) -> bool:
        return any(s in signals for s in sources[unit])

    merged = True
    while merged:
        merged = False
        for p, (owners, produced, loop) in enumerate(actions):
            if loop is not None:
                continue
            unit = owners[0]
            later = next((q for q in range(p + 1, len(actions)) if unit in actions[q][0]), None)
            if later is not None:
                consumers = {u for a in actions[p + 1 : later] for u in a[0]}
                if actions[later][2] is not None:
                    # a loop takes its members' inputs before it evaluates their outputs:
                    # what it reads must be fresh before its first residual
                    consumers.update(actions[later][0])
                if not any(reads(u, produced) for u in consumers):
                    actions[later][1].update(produced)
                    del actions[p]
                    merged = True
                    break
            earlier = next((q for q in range(p - 1, -1, -1) if unit in actions[q][0]), None)
            if earlier is not None and not needs(produced, actions[earlier:p]):
                actions[earlier][1].update(produced)
                del actions[p]
                merged = True
                break


__all__ = ["Group", "LoopPlan", "Plan", "make_plan", "strongly_connected_components"]

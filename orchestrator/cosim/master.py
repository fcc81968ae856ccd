"""The master algorithm: couples units on a fixed communication step.

At every communication point t_k = t_0 + k·h (k an integer counter):

1. *Point solve* (``gauss-seidel``, the default): units are evaluated in the
   topological order of the direct-feedthrough graph (edge A -> B when an output
   of A feeds an input of B on which an output of B depends at the same
   instant, as the FMUs declare in their ModelStructure). Strongly connected
   groups of that graph are algebraic loops (kite ``tension`` <-> winch
   ``reel_acceleration``); they are solved by Newton's method on the loop's
   internal inputs, with a finite-difference Jacobian kept between points and
   refreshed when convergence slows. With ``solve_loops = false`` a loop is
   evaluated once in order, i.e. torn with a one-step delay.
   ``jacobi``: outputs read right after the step are passed to all inputs at
   once, as libcosim's fixed-step algorithm does (feedthrough paths lag by one
   step). With every unit an FMU, the step of all units is one call of a C
   kernel (``orchestrator/cosim/native/jacobi_kernel.c``; same calls, same results).
   In the default mode without step retries, a system of FMUs and stateless
   Python units with a native twin (the dive's reference, controller and
   monitor) runs whole steps, loop solves, records and stop tests included, in a
   C kernel (``orchestrator/cosim/native/gs_kernel.c``; same calls, same results).
2. Record the point and test the stop conditions on consistent values.
3. Save every unit's state (if retries are enabled), step every unit over
   [t_k, t_k + h] with inputs held. A unit that rejects the step makes the
   master restore all states and retry the interval in two halves, up to
   ``max_step_retries`` times.
"""

from __future__ import annotations

import sys
import time as wallclock
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from orchestrator.cosim.loops import invert_small, newton_step
from orchestrator.cosim.python_unit import python_unit_class
from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import Scenario, StopCondition
from orchestrator.cosim.ssp import Connection, read_ssd
from orchestrator.cosim.units import Unit
from orchestrator.errors import LoopError, ScenarioError, UnitError

if TYPE_CHECKING:
    from orchestrator.cosim.native.gauss_seidel import GaussSeidelKernel
    from orchestrator.cosim.native.jacobi import JacobiKernel


def derive_seed(master_seed: int, unit_name: str) -> int:
    """Seed of one unit from the run's master seed (stable across processes)."""
    seq = np.random.SeedSequence([master_seed & 0xFFFFFFFF, zlib.crc32(unit_name.encode())])
    return int(seq.generate_state(1, dtype=np.uint32)[0] & 0x7FFFFFFF)


def strongly_connected_components(nodes: list[str], edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm; components come out in reverse topological order."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            out.append(sorted(comp, key=nodes.index))

    for v in nodes:
        if v not in index:
            visit(v)
    return out


@dataclass
class _Loop:
    units: list[str]
    # positions in the global output vector Y of the sources of the loop's internal inputs
    source_index: np.ndarray
    jacobian: np.ndarray | None = None
    inverse: np.ndarray | None = None  # of the Jacobian, kept between points
    iterations: list[int] = field(default_factory=list)
    members: list | None = None  # bound methods and buffers, built on first use


@dataclass
class _RunState:
    """The master's own state during a run (see :meth:`Master.start`)."""

    n_steps: int
    stop_idx: np.ndarray
    stop_below: np.ndarray
    stop_above: np.ndarray
    rec_names: list[str]
    rec_idx: np.ndarray
    other_names: list[str]
    rec: np.ndarray
    times: np.ndarray
    t: float
    started: float
    rec_other: list[list[object]] = field(default_factory=list)
    rows: int = 0
    k: int = 0
    status: str = "completed"
    reason: str = "stop time reached"
    error: str | None = None
    ended: bool = False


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


@dataclass
class _Group:
    units: list[str]
    loop: _Loop | None = None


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

    def __init__(self, scenario: Scenario, units: dict[str, Unit] | None = None) -> None:
        self.scenario = scenario
        self.units: dict[str, Unit] = {}
        self._owned: list[str] = []
        self.seeds: dict[str, int] = {}
        self.retried_steps = 0
        file = scenario.file
        system = read_ssd(scenario.system)
        self.system = system
        given = dict(units or {})
        try:
            for name, fmu_path in system.components.items():
                if name in given:
                    self.units[name] = given.pop(name)
                    continue
                override = scenario.units.get(name)
                path = override.fmu if override and override.fmu else fmu_path
                if not path.exists():
                    raise ScenarioError(file, f"units.{name}.fmu", f"FMU not found: {path}")
                from orchestrator.cosim.fmu import FmuUnit

                self.units[name] = FmuUnit(name, path)
                self._owned.append(name)
            for name in scenario.units:
                if name not in self.units:
                    raise ScenarioError(
                        file, f"units.{name}", f"no component '{name}' in {system.source}"
                    )
            for name, spec in scenario.python_units.items():
                key = f"python_units.{name}"
                if name in self.units:
                    raise ScenarioError(
                        file, key, f"name '{name}' is already a component of the system"
                    )
                if name in given:
                    self.units[name] = given.pop(name)
                    continue
                try:
                    cls = python_unit_class(spec.class_name)
                except ValueError as exc:
                    raise ScenarioError(file, f"{key}.class", str(exc)) from exc
                unit = cls(name)
                try:
                    unit.set_parameters(dict(spec.options))
                except UnitError as exc:
                    raise ScenarioError(file, f"{key}.options", exc.detail or str(exc)) from exc
                self.units[name] = unit
                self._owned.append(name)
            self.units.update(given)  # extra mock units
            self._apply_parameters()
            self.connections = self._collect_connections(system.connections)
            self._plan()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ setup

    def _apply_parameters(self) -> None:
        file = self.scenario.file
        for name, unit in self.units.items():
            override = self.scenario.units.get(name)
            values: dict[str, object] = {}
            for key, value in (override.parameters if override else {}).items():
                where = f"units.{name}.parameters.{key}"
                var_name, value_si = key, value
                if key not in unit.interface.variables and key.endswith("_deg"):
                    var_name = key[:-4]
                    if var_name in unit.interface.variables:
                        if unit.interface.variables[var_name].unit != "rad":
                            raise ScenarioError(
                                file, where, f"{var_name} is not an angle (unit rad)"
                            )
                        if isinstance(value, bool) or not isinstance(value, int | float):
                            raise ScenarioError(file, where, f"must be a number, got {value!r}")
                        value_si = float(np.radians(value))
                var = unit.interface.variables.get(var_name)
                if var is None:
                    raise ScenarioError(file, where, f"unit '{name}' has no variable '{var_name}'")
                if var.causality not in ("parameter", "input"):
                    raise ScenarioError(
                        file, where, f"{var_name} is an {var.causality}, not settable"
                    )
                expected = {
                    "Real": (int, float),
                    "Integer": (int,),
                    "Boolean": (bool,),
                    "String": (str,),
                }
                ok = isinstance(value_si, expected[var.type]) and (
                    var.type == "Boolean" or not isinstance(value_si, bool)
                )
                if not ok:
                    raise ScenarioError(file, where, f"{var_name} is {var.type}, got {value_si!r}")
                values[var_name] = value_si
            seed_var = unit.interface.variables.get("seed")
            if seed_var is not None and seed_var.causality == "parameter" and "seed" not in values:
                values["seed"] = derive_seed(self.scenario.run.seed, name)
            if "seed" in values:
                self.seeds[name] = int(values["seed"])  # type: ignore[arg-type]
            for var_name, value in values.items():  # one by one: the error names its key
                try:
                    unit.set_parameters({var_name: value})
                except UnitError as exc:
                    where = f"units.{name}.parameters.{var_name}"
                    raise ScenarioError(file, where, str(exc)) from exc

    def _collect_connections(self, from_system: list[Connection]) -> list[Connection]:
        file = self.scenario.file
        conns = list(from_system)
        for src, dst in self.scenario.connections:
            su, sv = src.split(".", 1)
            du, dv = dst.split(".", 1)
            conns.append(Connection(su, sv, du, dv))
        targets: dict[tuple[str, str], Connection] = {}
        for i, c in enumerate(conns):
            key = f"connections[{i - len(from_system)}]" if i >= len(from_system) else f"system {c}"
            for unit in (c.source_unit, c.target_unit):
                if unit not in self.units:
                    raise ScenarioError(file, key, f"unknown unit '{unit}' in {c}")
            sv = self.units[c.source_unit].interface.variables.get(c.source_var)
            dv = self.units[c.target_unit].interface.variables.get(c.target_var)
            if sv is None:
                raise ScenarioError(
                    file, key, f"unit '{c.source_unit}' has no variable '{c.source_var}'"
                )
            if dv is None:
                raise ScenarioError(
                    file, key, f"unit '{c.target_unit}' has no variable '{c.target_var}'"
                )
            if sv.causality != "output":
                raise ScenarioError(file, key, f"{c.source_unit}.{c.source_var} is not an output")
            if dv.causality != "input":
                raise ScenarioError(file, key, f"{c.target_unit}.{c.target_var} is not an input")
            if sv.type != dv.type:
                raise ScenarioError(file, key, f"type mismatch in {c}: {sv.type} -> {dv.type}")
            if sv.type != "Real":
                raise ScenarioError(
                    file, key, f"only Real signals can be connected ({c} is {sv.type})"
                )
            if (c.target_unit, c.target_var) in targets:
                raise ScenarioError(
                    file,
                    key,
                    f"{c.target_unit}.{c.target_var} is already fed by "
                    f"{targets[(c.target_unit, c.target_var)]}",
                )
            targets[(c.target_unit, c.target_var)] = c
        return conns

    def _plan(self) -> None:
        names = list(self.units)
        self._slices: dict[str, slice] = {}
        offset = 0
        self._signal_index: dict[str, int] = {}
        for name in names:
            outs = self.units[name].interface.output_names
            self._slices[name] = slice(offset, offset + len(outs))
            for j, o in enumerate(outs):
                self._signal_index[f"{name}.{o}"] = offset + j
            offset += len(outs)
        self.y = np.zeros(offset)
        self._out_views = {n: self.y[self._slices[n]] for n in names}
        # inputs per unit, in connection order
        self._inputs: dict[str, list[str]] = {n: [] for n in names}
        self._input_src: dict[str, list[int]] = {n: [] for n in names}
        self._input_src_unit: dict[str, list[str]] = {n: [] for n in names}
        for c in self.connections:
            self._inputs[c.target_unit].append(c.target_var)
            self._input_src[c.target_unit].append(
                self._signal_index[f"{c.source_unit}.{c.source_var}"]
            )
            self._input_src_unit[c.target_unit].append(c.source_unit)
        self._in_index = {n: np.array(self._input_src[n], dtype=np.intp) for n in names}
        self._in_buf = {n: np.zeros(len(self._inputs[n])) for n in names}
        self._in_prev = {n: np.zeros(len(self._inputs[n])) for n in names}
        self._in_slope = {n: np.zeros(len(self._inputs[n])) for n in names}
        self._extrapolated = [
            n
            for n in names
            if self._inputs[n] and getattr(self.units[n], "can_interpolate_inputs", False)
        ]
        for n in names:
            self.units[n].select_inputs(self._inputs[n])
        self._schedule_point(names)

    def _schedule_point(self, names: list[str]) -> None:
        """Order the evaluations of a communication point from the declared feedthrough.

        Nodes are the outputs that depend at the same instant on a connected input;
        an edge runs from such an output to every output it reaches through a
        connection and a declared dependency. Strongly connected components are the
        algebraic loops (their tear variables: the loop's own connected inputs);
        the condensed graph, in topological order, is the evaluation schedule.
        Outputs without feedthrough are fresh once read after a step.
        """
        ft_inputs: dict[str, dict[str, set[str]]] = {}
        for n in names:
            connected = set(self._inputs[n])
            ft_inputs[n] = {
                o: deps & connected
                for o, deps in self.units[n].interface.feedthrough.items()
                if deps & connected and o in self.units[n].interface.output_names
            }
        nodes = [f"{n}.{o}" for n in names for o in ft_inputs[n]]
        node_set = set(nodes)
        edges: dict[str, set[str]] = {v: set() for v in nodes}
        for c in self.connections:
            src = f"{c.source_unit}.{c.source_var}"
            if src not in node_set:
                continue
            for o, deps in ft_inputs[c.target_unit].items():
                if c.target_var in deps:
                    edges[src].add(f"{c.target_unit}.{o}")
        components = strongly_connected_components(nodes, edges)
        components.reverse()  # topological order
        actions: list[tuple[list[str], set[str], _Loop | None]] = []
        for comp in components:
            members = set(comp)
            owners = list(dict.fromkeys(v.split(".", 1)[0] for v in comp))
            looped = len(comp) > 1 or comp[0] in edges[comp[0]]
            loop = None
            if looped:
                src = [
                    self._signal_index[f"{su}.{sv}"]
                    for u in owners
                    for (su, sv), _ in self._connected_sources(u)
                    if f"{su}.{sv}" in members
                ]
                loop = _Loop(units=owners, source_index=np.array(src, dtype=np.intp))
            actions.append((owners, members, loop))

        # Fewer evaluations: one of a unit can move to the next evaluation of the same
        # unit when nothing in between reads what it produces, or to the previous one
        # when nothing it needs is produced from there on.
        def needs(
            produced: set[str], since: list[tuple[list[str], set[str], _Loop | None]]
        ) -> bool:
            made = {v for a in since for v in a[1]}
            return any(w in produced for v in made for w in edges[v])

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
                    if not any(self._reads(u, produced) for u in consumers):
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
        self.groups = [_Group(units=owners, loop=loop) for owners, _, loop in actions]
        self.loops = [g.loop for g in self.groups if g.loop is not None]
        last: dict[str, int] = {n: -1 for n in names}
        for i, g in enumerate(self.groups):
            for u in g.units:
                last[u] = i
        # inputs set once more before the step when a source was evaluated after the
        # unit (or the unit was not evaluated at the point at all)
        self._reset_inputs = [
            n
            for n in names
            if self._inputs[n]
            and (last[n] < 0 or any(last[s] > last[n] for s in self._input_src_unit[n]))
        ]
        scheduled = [u for g in self.groups for u in g.units]
        self.order = list(dict.fromkeys(scheduled + names))
        self._fresh_units = [
            n
            for n in self.order
            if any(f"{n}.{o}" not in node_set for o in self.units[n].interface.output_names)
        ]

    def _connected_sources(self, unit: str) -> list[tuple[tuple[str, str], str]]:
        """((source unit, source output), input) for every connected input of ``unit``."""
        return [
            ((c.source_unit, c.source_var), c.target_var)
            for c in self.connections
            if c.target_unit == unit
        ]

    def _reads(self, unit: str, signals: set[str]) -> bool:
        """Does ``unit`` have an input connected to one of ``signals``?"""
        return any(f"{su}.{sv}" in signals for (su, sv), _ in self._connected_sources(unit))

    # ------------------------------------------------------------------ point solve

    def _set_and_get(self, name: str) -> None:
        unit = self.units[name]
        buf = self._in_buf[name]
        if buf.size:
            self.y.take(self._in_index[name], out=buf)
            unit.set_inputs(buf)
        unit.get_outputs(self._out_views[name])

    def _gs_plan(self) -> tuple[list, list, list, list]:
        """Bound methods and buffers of the Gauss-Seidel point, built once: the reads of
        fresh outputs, the scheduled actions, the final input sets, the extrapolations."""
        plan = getattr(self, "_gs_cached_plan", None)
        if plan is None:

            def setter(n: str) -> tuple:
                return (self.units[n].set_inputs, self._in_index[n], self._in_buf[n])

            reads = [(self.units[n].get_outputs, self._out_views[n]) for n in self._fresh_units]
            actions = []
            for group in self.groups:
                if group.loop is not None and self.scenario.run.solve_loops:
                    actions.append((None, group.loop))
                    continue
                for n in group.units:
                    actions.append(
                        (
                            setter(n) if self._in_buf[n].size else None,
                            (self.units[n].get_outputs, self._out_views[n]),
                        )
                    )
            resets = [setter(n) for n in self._reset_inputs]
            slopes = [
                (
                    self.units[n].set_input_slopes,
                    self._in_buf[n],
                    self._in_prev[n],
                    self._in_slope[n],
                )
                for n in self._extrapolated
            ]
            plan = self._gs_cached_plan = (reads, actions, resets, slopes)
        return plan

    def _loop_residual(self, loop: _Loop, z: np.ndarray, t: float) -> np.ndarray:
        # put z in place of the loop's sources, evaluate the members in order
        y = self.y
        y[loop.source_index] = z
        members = loop.members
        if members is None:
            members = loop.members = [
                (
                    self.units[n].set_inputs,
                    self._in_index[n],
                    self._in_buf[n],
                    self.units[n].get_outputs,
                    self._out_views[n],
                )
                for n in loop.units
            ]
        for set_inputs, index, buf, _, _ in members:
            y.take(index, out=buf)
            set_inputs(buf)
        for _, _, _, get_outputs, view in members:
            get_outputs(view)
        return y[loop.source_index] - z

    def _solve_loop(self, loop: _Loop, t: float) -> None:
        run = self.scenario.run
        z = self.y[loop.source_index]  # a copy (fancy indexing)
        # the sources' values at entry are the previous point's: a good predictor
        r = self._loop_residual(loop, z, t)
        # the scale is fixed at entry, so a diverging iterate cannot pass the test
        inv_scale = 1.0 / (1.0 + abs(z))
        tolerance = run.loop_tolerance
        iterations = 1
        previous = np.inf
        norm = (abs(r) * inv_scale).max()
        while norm > tolerance:
            if iterations >= run.loop_max_iterations:
                loop.iterations.append(iterations)
                raise LoopError(loop.units, t, iterations, float(abs(r).max()))
            if loop.inverse is None or norm > 0.25 * previous:
                jacobian = self._loop_jacobian(loop, z, r, t)
                iterations += len(z)
                loop.jacobian = jacobian
                # fixed-order elimination, not LAPACK: the native kernel repeats it bit for bit
                loop.inverse = invert_small(jacobian)
                if loop.inverse is None:
                    raise LoopError(loop.units, t, iterations, float(abs(r).max()))
            previous = norm
            z = newton_step(z, loop.inverse, r)
            r = self._loop_residual(loop, z, t)
            norm = (abs(r) * inv_scale).max()
            iterations += 1
        loop.iterations.append(iterations)

    def _loop_jacobian(self, loop: _Loop, z: np.ndarray, r: np.ndarray, t: float) -> np.ndarray:
        n = len(z)
        jac = np.empty((n, n))
        for j in range(n):
            dz = 1e-6 * max(1.0, abs(z[j]))
            zp = z.copy()
            zp[j] += dz
            jac[:, j] = (self._loop_residual(loop, zp, t) - r) / dz
        self._loop_residual(loop, z, t)  # leave the units at z
        return jac

    def _point_gauss_seidel(self, t: float) -> None:
        # outputs without feedthrough are final after the step; units whose outputs all
        # feed through are evaluated by the schedule only
        reads, actions, resets, _ = self._gs_plan()
        take = self.y.take  # the method: np.take's dispatch wrapper costs ~2 us a call
        for get_outputs, view in reads:
            get_outputs(view)
        for setter, getter in actions:
            if setter is None and isinstance(getter, _Loop):
                self._solve_loop(getter, t)
                continue
            if setter is not None:
                set_inputs, index, buf = setter
                take(index, out=buf)
                set_inputs(buf)
            get_outputs, view = getter
            get_outputs(view)
        for set_inputs, index, buf in resets:
            take(index, out=buf)
            set_inputs(buf)

    def _set_slopes(self, k: int, h: float) -> None:
        """Linear extrapolation of each input over the coming step from the last two points."""
        for set_input_slopes, buf, prev, slope in self._gs_plan()[3]:
            if k > 0:
                np.subtract(buf, prev, out=slope)
                slope /= h
                set_input_slopes(slope)
            prev[:] = buf

    def _jacobi_plan(self) -> tuple[list[tuple], list[tuple]]:
        """Bound methods and buffers of the transfer and the read, built once.

        The stepping loop then does no dictionary look-ups: ``y.take`` into
        each unit's input buffer and ``set_inputs``; ``get_outputs`` into each
        unit's view of ``y`` (``y`` is allocated once, in ``_plan``).
        """
        plan = getattr(self, "_jacobi_cached_plan", None)
        if plan is None:
            transfers = [
                (self.units[n].set_inputs, self._in_index[n], self._in_buf[n])
                for n in self.order
                if self._in_buf[n].size
            ]
            reads = [(self.units[n].get_outputs, self._out_views[n]) for n in self.order]
            plan = self._jacobi_cached_plan = (transfers, reads)
        return plan

    def _transfer_jacobi(self) -> None:
        take = self.y.take  # the method: np.take's dispatch wrapper costs ~2 us a call
        for set_inputs, index, buf in self._jacobi_plan()[0]:
            take(index, out=buf)
            set_inputs(buf)

    def _read_all(self) -> None:
        for get_outputs, view in self._jacobi_plan()[1]:
            get_outputs(view)

    def _initialize_jacobi(self, start_time: float) -> None:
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
        split = {}
        for name in self.order:
            unit = self.units[name]
            enter = getattr(unit, "enter_initialization", None)
            split[name] = enter is not None
            if enter is not None:
                enter(start_time)
            else:
                unit.initialize(start_time)
        self._read_all()
        for _ in range(len(self.units) - 1):
            self._transfer_jacobi()
            self._read_all()
        self._transfer_jacobi()
        for name in self.order:
            if split[name]:
                self.units[name].exit_initialization()  # type: ignore[attr-defined]
        self._read_all()

    # ------------------------------------------------------------------ stepping

    def _step_all(self, t: float, h: float, retries: int) -> None:
        states = {n: u.get_state() for n, u in self.units.items()} if retries > 0 else None
        try:
            for name in self.order:
                self.units[name].do_step(t, h)
        except UnitError:
            if not states:
                raise
            # roll every unit back to t and redo the interval in two halves
            for name, token in states.items():
                self.units[name].set_state(token)
            for start in (t, t + h / 2):
                if self.scenario.run.algorithm == "jacobi":
                    self._read_all()
                    self._transfer_jacobi()
                else:
                    self._point_gauss_seidel(start)
                self._step_all(start, h / 2, retries - 1)
            self.retried_steps += 1
        finally:
            if states:
                for name, token in states.items():
                    self.units[name].free_state(token)

    # ------------------------------------------------------------------ native Jacobi kernel
    # algorithm = "jacobi" with every unit an FmuUnit: one foreign call per step
    # (orchestrator/cosim/native/jacobi_kernel.c) does _transfer_jacobi + _step_all + _read_all,
    # with the same FMI calls on the same buffers (bit-identical results). Step retries
    # are supported: the kernel saves the states as _step_all does, and a rejected step
    # is rolled back here and redone in halves on the Python path. The initialisation,
    # recording, stop conditions and the stepping API are the same for both paths.

    use_jacobi_kernel: bool = True  # set False (class or instance) to force the Python path
    _jacobi_kernel: JacobiKernel | None = None  # the kernel of the current run, if used

    def _make_jacobi_kernel(self) -> JacobiKernel | None:
        """The native Jacobi step for this run, or None (then the Python path is used)."""
        if not self.use_jacobi_kernel:
            return None
        from orchestrator.cosim.native.jacobi import JacobiKernel

        run = self.scenario.run
        return JacobiKernel.build(
            [self.units[n] for n in self.order],
            [self._in_index[n] for n in self.order],
            [self._in_buf[n] for n in self.order],
            [self._out_views[n] for n in self.order],
            self.y,
            run.step,
            save_states=run.max_step_retries > 0,
        )

    def _step_jacobi_kernel(self, kernel: JacobiKernel, t: float, h: float, retries: int) -> None:
        """One Jacobi step by the kernel; a failure as on the Python path (UnitError, or
        rollback of a rejected step and a retry in two halves while retries are left)."""
        if kernel.step(t):
            return
        error = kernel.error(t)
        states = kernel.take_states(t)  # saved at t, if the failure was in the step
        if not states:
            raise error
        try:  # as _step_all: roll every unit back to t and redo the interval in two halves
            for name in self.units:
                self.units[name].set_state(states[name])
            for start in (t, t + h / 2):
                self._read_all()
                self._transfer_jacobi()
                self._step_all(start, h / 2, retries - 1)
            self.retried_steps += 1
        finally:
            for name in self.units:
                self.units[name].free_state(states[name])
        self._read_all()

    # ------------------------------------------------------------------ native Gauss-Seidel kernel
    # The default mode without step retries, every unit an FmuUnit or a Python unit with
    # a native twin: orchestrator/cosim/native/gs_kernel.c does _set_slopes + _step_all +
    # _arrive (point with its loop solves, record row, stop test) for many steps per
    # call, with the same calls on the same buffers (bit-identical results). Ending,
    # failing, snapshots and results stay in Python.

    use_gs_kernel: bool = True  # set False (class or instance) to force the Python path
    _gs_kernel: GaussSeidelKernel | None = None  # the kernel of the current run, if used

    def _make_gs_kernel(self) -> GaussSeidelKernel | None:
        """The native Gauss-Seidel stepping for this run, or None (the Python path)."""
        run, st = self.scenario.run, self._run
        if (
            not self.use_gs_kernel
            or run.algorithm == "jacobi"
            or run.max_step_retries > 0
            or st.other_names
        ):
            return None
        from orchestrator.cosim.native.gauss_seidel import (
            ACTION_GET,
            ACTION_LOOP,
            ACTION_SET_GET,
            GaussSeidelKernel,
            GsLoopPlan,
            GsUnitPlan,
        )

        names = self.order
        position = {n: i for i, n in enumerate(names)}
        plans = [
            GsUnitPlan(
                self.units[n],
                self._in_index[n],
                self._in_buf[n],
                self._in_prev[n],
                self._in_slope[n],
                self._out_views[n],
            )
            for n in names
        ]
        loops: list[GsLoopPlan] = []
        actions: list[tuple[int, int]] = []
        for group in self.groups:
            if group.loop is not None and run.solve_loops:
                actions.append((len(loops), ACTION_LOOP))
                loops.append(GsLoopPlan(group.loop, [position[n] for n in group.loop.units]))
                continue
            for n in group.units:
                kind = ACTION_SET_GET if self._in_buf[n].size else ACTION_GET
                actions.append((position[n], kind))
        schedule = {
            "order": [position[n] for n in self.order],
            "reads": [position[n] for n in self._fresh_units],
            "actions": [a for a, _ in actions],
            "action_sets": [kind for _, kind in actions],
            "resets": [position[n] for n in self._reset_inputs],
            "extrapolated": [position[n] for n in self._extrapolated]
            if run.input_extrapolation
            else [],
        }
        return GaussSeidelKernel.build(
            plans,
            loops,
            schedule,
            self.y,
            {"index": st.rec_idx, "values": st.rec, "times": st.times},
            {"index": st.stop_idx, "below": st.stop_below, "above": st.stop_above},
            {
                "start_time": run.start_time,
                "step": run.step,
                "n_steps": st.n_steps,
                "record_every": self.scenario.record_every,
                "loop_tolerance": run.loop_tolerance,
                "loop_max_iterations": run.loop_max_iterations,
            },
        )

    def _advance_gs_kernel(self, max_steps: int) -> None:
        """Up to ``max_steps`` steps by the kernel, then end or fail as the Python path."""
        from orchestrator.cosim.native.gauss_seidel import END, FAILED, STOP

        st, run = self._run, self.scenario.run
        kernel = self._gs_kernel
        code, st.k, st.rows = kernel.run(st.k, st.rows, max_steps)  # type: ignore[union-attr]
        st.t = run.start_time + st.k * run.step
        try:
            if code == FAILED:
                raise kernel.error(st.t)  # type: ignore[union-attr]
            if code == STOP:
                self._stop(kernel.stop_hit)  # type: ignore[union-attr]
            elif code == END:
                self._end()
        except (UnitError, LoopError) as exc:
            self._fail(exc)

    # ------------------------------------------------------------------ run

    def _stop_arrays(self, stops: list[StopCondition]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        idx, below, above = [], [], []
        for i, s in enumerate(stops):
            if s.signal not in self._signal_index:
                raise ScenarioError(
                    self.scenario.file, f"stop[{i}].signal", f"'{s.signal}' is not a Real output"
                )
            idx.append(self._signal_index[s.signal])
            below.append(s.below if s.below is not None else -np.inf)
            above.append(s.above if s.above is not None else np.inf)
        return np.array(idx, dtype=np.intp), np.array(below), np.array(above)

    def _record_plan(self) -> tuple[list[str], np.ndarray, list[str]]:
        file = self.scenario.file
        if self.scenario.record == "all":
            names = list(self._signal_index)
        else:
            names = list(self.scenario.record)
        real, other = [], []
        for i, sig in enumerate(names):
            if sig in self._signal_index:
                real.append(sig)
                continue
            unit, _, var = sig.partition(".")
            if unit not in self.units or var not in self.units[unit].interface.variables:
                raise ScenarioError(file, f"record.signals[{i}]", f"unknown signal '{sig}'")
            other.append(sig)
        return real, np.array([self._signal_index[s] for s in real], dtype=np.intp), other

    # ------------------------------------------------------------------ stepping API

    def start(self) -> None:
        """Initialise every unit and solve the first communication point.

        Then :meth:`step` advances one communication step at a time,
        :meth:`snapshot` / :meth:`restore` save and restore the whole system
        (units and master) at a point, and :meth:`result` collects the run.
        A unit that fails ends the run with status ``error`` (no exception).
        """
        sc, run = self.scenario, self.scenario.run
        n_steps = int(round((run.stop_time - run.start_time) / run.step))
        stop_idx, stop_below, stop_above = self._stop_arrays(sc.stop)
        rec_names, rec_idx, other_names = self._record_plan()
        n_rows = n_steps // sc.record_every + 2
        self._run = _RunState(
            n_steps=n_steps,
            stop_idx=stop_idx,
            stop_below=stop_below,
            stop_above=stop_above,
            rec_names=rec_names,
            rec_idx=rec_idx,
            other_names=other_names,
            rec=np.empty((n_rows, len(rec_idx))),
            times=np.empty(n_rows),
            t=run.start_time,
            started=wallclock.perf_counter(),
        )
        self._jacobi_kernel = None
        self._gs_kernel = None
        try:
            if run.algorithm == "jacobi":
                self._initialize_jacobi(run.start_time)
                self._jacobi_kernel = self._make_jacobi_kernel()
            else:
                for name in self.order:
                    self.units[name].initialize(run.start_time)
                # every output that is meaningful before inputs are set, at its initial
                # value: the first guesses of the loops (the others come from the schedule)
                for name in self.order:
                    unit = self.units[name]
                    if name in self._fresh_units or unit.outputs_valid_at_start:
                        unit.get_outputs(self._out_views[name])
            self._arrive()
            if not self._run.ended:
                self._gs_kernel = self._make_gs_kernel()
        except (UnitError, LoopError) as exc:
            self._fail(exc)

    def _arrive(self) -> None:
        """At point k: solve it (Gauss-Seidel), record it, test the stop conditions."""
        st, sc, run = self._run, self.scenario, self.scenario.run
        st.t = run.start_time + st.k * run.step
        if run.algorithm != "jacobi":
            self._point_gauss_seidel(st.t)
        if st.k % sc.record_every == 0 or st.k == st.n_steps:
            self._record_row()
        if st.stop_idx.size:
            values = self.y[st.stop_idx]
            hit = np.nonzero((values < st.stop_below) | (values > st.stop_above))[0]
            if hit.size:
                self._stop(int(hit[0]))
                return
        if st.k >= st.n_steps:
            self._end()

    def _stop(self, index: int) -> None:
        """End the run by stop condition ``index`` (its status, and why and when)."""
        st, first = self._run, self.scenario.stop[index]
        st.status, st.reason = first.status, f"{first.describe()} at t = {st.t:.6g} s"
        self._end()

    def _record_row(self) -> None:
        st = self._run
        st.times[st.rows] = st.t
        st.rec[st.rows] = self.y[st.rec_idx]
        if st.other_names:
            del st.rec_other[st.rows :]
            st.rec_other.append([self._value(s) for s in st.other_names])
        st.rows += 1

    def _end(self) -> None:
        st = self._run
        if st.rows == 0 or st.times[st.rows - 1] != st.t:  # the final point is recorded
            self._record_row()
        for name in self.order:
            self.units[name].terminate()
        st.ended = True

    def _fail(self, exc: Exception) -> None:
        st = self._run
        st.status, st.reason, st.error = "error", str(exc), str(exc)
        st.ended = True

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
        st, run = self._run, self.scenario.run
        if st.ended:
            return False
        if self._gs_kernel is not None:  # native Gauss-Seidel fast path
            self._advance_gs_kernel(1)
            return not st.ended
        try:
            if self._jacobi_kernel is not None:  # native Jacobi fast path
                self._step_jacobi_kernel(self._jacobi_kernel, st.t, run.step, run.max_step_retries)
            else:
                if run.algorithm == "jacobi":
                    self._transfer_jacobi()
                elif run.input_extrapolation:
                    self._set_slopes(st.k, run.step)
                self._step_all(st.t, run.step, run.max_step_retries)
                if run.algorithm == "jacobi":
                    self._read_all()
            st.k += 1
            self._arrive()
        except (UnitError, LoopError) as exc:
            self._fail(exc)
        return not st.ended

    def snapshot(self) -> MasterSnapshot:
        """The whole system at the current point: every unit's state and the master's own
        (point counter, signal vector, loop Jacobians, extrapolation history, records)."""
        st = self._run
        return MasterSnapshot(
            units={n: u.get_state() for n, u in self.units.items()},
            k=st.k,
            t=st.t,
            rows=st.rows,
            y=self.y.copy(),
            previous_inputs={n: b.copy() for n, b in self._in_prev.items()},
            inputs={n: b.copy() for n, b in self._in_buf.items()},
            loops=[
                (
                    lp.jacobian.copy() if lp.jacobian is not None else None,
                    lp.inverse.copy() if lp.inverse is not None else None,
                    len(lp.iterations),
                )
                for lp in self.loops
            ],
            retried=self.retried_steps,
        )

    def restore(self, snap: MasterSnapshot) -> None:
        """Return to a :meth:`snapshot`: the run continues from there as it did then."""
        st = self._run
        for name, token in snap.units.items():
            self.units[name].set_state(token)
        st.k, st.t, st.rows = snap.k, snap.t, snap.rows
        st.status, st.reason, st.error, st.ended = "completed", "stop time reached", None, False
        self.y[:] = snap.y
        for name, buf in snap.previous_inputs.items():
            self._in_prev[name][:] = buf
        for name, buf in snap.inputs.items():
            self._in_buf[name][:] = buf
        for lp, (jac, inv, n) in zip(self.loops, snap.loops, strict=True):
            lp.jacobian = None if jac is None else jac.copy()
            lp.inverse = None if inv is None else inv.copy()
            del lp.iterations[n:]
        self.retried_steps = snap.retried

    def free_snapshot(self, snap: MasterSnapshot) -> None:
        """Release the unit states of a snapshot."""
        for name, token in snap.units.items():
            self.units[name].free_state(token)
        snap.units.clear()

    def result(self) -> RunResult:
        """The run so far (all of it once ended)."""
        sc, run, st = self.scenario, self.scenario.run, self._run
        end_values = {name: float(self.y[i]) for name, i in self._signal_index.items()}
        wall = wallclock.perf_counter() - st.started
        names = st.rec_names + st.other_names
        units_meta = {s: self._unit_units(s.split(".")[0], s) for s in names}
        return RunResult.build(
            times=st.times[: st.rows].copy(),
            values=st.rec[: st.rows].copy(),
            names=st.rec_names,
            other=st.rec_other[: st.rows],
            other_names=st.other_names,
            units=units_meta,
            status=st.status,
            reason=st.reason,
            error=st.error,
            end_time=st.t,
            end_values=end_values,
            metadata={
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
                "jacobi_kernel": self._jacobi_kernel is not None,
                "gs_kernel": self._gs_kernel is not None,
                "wall_time_s": wall,
                "loops": [
                    {
                        "units": lp.units,
                        "mean_evaluations": float(np.mean(lp.iterations)) if lp.iterations else 0.0,
                        "max_evaluations": int(max(lp.iterations)) if lp.iterations else 0,
                    }
                    for lp in self.loops
                ],
                "order": self.order,
            },
        )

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
        if self._gs_kernel is not None:  # native steps, in chunks for the progress line
            chunk = st.n_steps if not show else 500
            last = st.started
            while not st.ended:
                self._advance_gs_kernel(chunk)
                now = wallclock.perf_counter()
                if show and now - last > 0.5 and now - st.started > 1.0:
                    last = now
                    self._show_progress(now)
            if show and wallclock.perf_counter() - st.started > 1.0:
                sys.stderr.write("\n")
        elif not show:
            step = self.step
            while step():
                pass
        else:
            last = st.started
            while self.step():
                now = wallclock.perf_counter()
                if now - last > 0.5 and now - st.started > 1.0:
                    last = now
                    self._show_progress(now)
            if wallclock.perf_counter() - st.started > 1.0:
                sys.stderr.write("\n")
        return self.result()

    def _show_progress(self, now: float) -> None:
        st = self._run
        frac = st.k / max(st.n_steps, 1)
        eta = (now - st.started) * (1 - frac) / max(frac, 1e-9)
        sys.stderr.write(f"\r  t = {st.t:8.3f} s  {100 * frac:5.1f} %  eta {eta:5.1f} s")
        sys.stderr.flush()

    def _unit_units(self, unit: str, signal: str) -> str:
        var = signal.split(".", 1)[1]
        return self.units[unit].interface.variables[var].unit

    def _value(self, signal: str) -> object:
        unit, _, var = signal.partition(".")
        return self.units[unit].get_value(var)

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


def run(scenario: Scenario | str | Path, progress: bool | None = None) -> RunResult:
    """Run a scenario (object or TOML path) and return its result."""
    from orchestrator.cosim.scenario import load_scenario

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    with Master(scenario) as master:
        return master.run(progress=progress)

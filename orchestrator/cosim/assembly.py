"""Assembling a system from a scenario: its units, their parameters, its connections.

:func:`build_units` creates the FMU units of the system structure and the Python
units of the scenario (or takes given instances), :func:`apply_parameters` checks
and sets the scenario's parameter values (degrees to radians, types, derived
seeds), :func:`collect_connections` checks every connection. Each error names the
scenario key it comes from (:class:`~orchestrator.errors.ScenarioError`).
"""

from __future__ import annotations

import dataclasses
import warnings
import zlib

import numpy as np

from orchestrator.cosim.python_unit import python_unit_class
from orchestrator.cosim.scenario import Scenario
from orchestrator.cosim.ssp import Connection, SystemDescription
from orchestrator.cosim.ssp_transforms import UnitConversion, resolve_steps
from orchestrator.cosim.units import (
    NUMERIC_KINDS,
    Unit,
    Variable,
    integer_range,
    not_settable,
    split_signal,
)
from orchestrator.errors import ScenarioError, UnitError

#: the TOML types a value of each kind of variable may have in a scenario (an Enumeration
#: also takes an item's name; a Binary a hexadecimal string)
_VALUE_TYPES = {
    "real": (int, float),
    "integer": (int,),
    "boolean": (bool,),
    "string": (str,),
    "binary": (str, bytes),  # bytes: an SSP ssv:Binary
}


def derive_seed(master_seed: int, unit_name: str) -> int:
    """Seed of one unit from the run's master seed (stable across processes)."""
    seq = np.random.SeedSequence([master_seed & 0xFFFFFFFF, zlib.crc32(unit_name.encode())])
    return int(seq.generate_state(1, dtype=np.uint32)[0] & 0x7FFFFFFF)


def build_units(
    scenario: Scenario, system: SystemDescription, units: dict[str, Unit], owned: list[str]
) -> None:
    """Create the system's units into ``units`` (in system order, then the Python units).

    Parameters
    ----------
    scenario : Scenario
        The checked scenario.
    system : SystemDescription
        Its system structure.
    units : dict of str to Unit
        On entry the given instances (used instead of building those names; extra
        ones are kept as they are); on return every unit, in order.
    owned : list of str
        Filled with the names of the units created here (the caller closes them,
        also when this raises half-way).
    """
    file = scenario.file
    given = dict(units)
    units.clear()
    for name, fmu_path in system.components.items():
        if name in given:
            units[name] = given.pop(name)
            continue
        override = scenario.units.get(name)
        path = override.fmu if override and override.fmu else fmu_path
        if not path.exists():
            raise ScenarioError(file, f"units.{name}.fmu", f"FMU not found: {path}")
        from orchestrator.cosim.fmu import open_fmu

        try:
            units[name] = open_fmu(name, path, strict=scenario.run.strict)
        except UnitError as exc:
            raise ScenarioError(file, f"units.{name}.fmu", exc.detail or str(exc)) from exc
        except ScenarioError as exc:  # the FMU file itself: named with the scenario's key
            raise ScenarioError(file, f"units.{name}.fmu", str(exc)) from exc
        owned.append(name)
    for name in scenario.units:
        if name not in units:
            raise ScenarioError(file, f"units.{name}", f"no component '{name}' in {system.source}")
    for name, spec in scenario.python_units.items():
        key = f"python_units.{name}"
        if name in units:
            raise ScenarioError(file, key, f"name '{name}' is already a component of the system")
        if name in given:
            units[name] = given.pop(name)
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
        units[name] = unit
        owned.append(name)
    units.update(given)  # extra mock units


def apply_parameters(scenario: Scenario, units: dict[str, Unit]) -> dict[str, int]:
    """Check and set the scenario's parameter values of every unit.

    A key ``<name>_deg`` sets the angle ``<name>`` (unit rad) in degrees. A unit
    with a ``seed`` parameter not given gets one derived from the run's seed
    (:func:`derive_seed`).

    Returns
    -------
    dict of str to int
        The seed set in each unit that has one.
    """
    seeds: dict[str, int] = {}
    for name, unit in units.items():
        override = scenario.units.get(name)
        values: dict[str, object] = {}
        unmatched = []
        for key, value in (override.parameters if override else {}).items():
            if override and key in override.origins:
                if key not in unit.interface.variables:  # ignored, as SSP 1.0 says
                    unmatched.append(f"{key} ({override.origins[key]})")
                    continue
                _check_bound_unit(scenario.file, name, unit, key, override.bound_units.get(key))
            var_name, value_si = _typed_value(scenario.file, name, unit, key, value)
            values[var_name] = value_si
        if unmatched:
            warnings.warn(
                f"{scenario.system}: values bound to unit '{name}' that are no variable of "
                f"it, ignored as SSP 1.0 says: {'; '.join(unmatched)}",
                RuntimeWarning,
                stacklevel=3,
            )
        seed_var = unit.interface.variables.get("seed")
        if seed_var is not None and seed_var.causality == "parameter" and "seed" not in values:
            values["seed"] = derive_seed(scenario.run.seed, name)
        if "seed" in values:
            seeds[name] = int(values["seed"])  # type: ignore[arg-type]
        for var_name, value in values.items():  # one by one: the error names its key
            try:
                unit.set_parameters({var_name: value})
            except UnitError as exc:
                where = f"units.{name}.parameters.{var_name}"
                raise ScenarioError(scenario.file, where, str(exc)) from exc
    return seeds


def _check_bound_unit(file: str, name: str, unit: Unit, key: str, bound: str | None) -> None:
    """A value the system binds in a unit (``ssv:Real unit``) other than its variable's is
    refused (bound values are not converted); one bound in a unit to a variable that
    declares none is taken as it is, with a warning."""
    declared = unit.interface.variables[key].unit
    if bound and not declared:
        warnings.warn(
            f"{file}: units.{name}.parameters.{key}: the system binds it in {bound}, the "
            "variable declares no unit: taken as it is",
            RuntimeWarning,
            stacklevel=4,
        )
    if bound and declared and bound != declared:
        raise ScenarioError(
            file,
            f"units.{name}.parameters.{key}",
            f"the system binds it in {bound}, the variable is in {declared}: bound values "
            "are not converted",
        )


def _typed_value(file: str, name: str, unit: Unit, key: str, value: object) -> tuple[str, object]:
    """(variable name, value in SI units) of the scenario's ``units.<name>.parameters.<key>``."""
    where = f"units.{name}.parameters.{key}"
    variables = unit.interface.variables
    var_name, value_si = key, value
    if key not in variables and key.endswith("_deg"):
        var_name = key[:-4]
        if var_name in variables:
            if variables[var_name].unit != "rad":
                raise ScenarioError(file, where, f"{var_name} is not an angle (unit rad)")
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ScenarioError(file, where, f"must be a number, got {value!r}")
            value_si = float(np.radians(value))
    var = variables.get(var_name)
    if var is None:
        raise ScenarioError(file, where, f"unit '{name}' has no variable '{var_name}'")
    problem = not_settable(var)
    if problem:
        raise ScenarioError(file, where, problem)
    if var.shape or isinstance(value_si, list):
        return var_name, _array_value(file, where, var, value_si)
    if var.type == "Enumeration" and isinstance(value_si, str):
        return var_name, _enumeration_value(file, where, var, value_si)
    accepted = _VALUE_TYPES.get(var.kind)
    if accepted is None:
        raise ScenarioError(file, where, f"{var_name} is {var.type}: not settable")
    ok = isinstance(value_si, accepted) and (
        var.kind == "boolean" or not isinstance(value_si, bool)
    )
    if not ok:
        raise ScenarioError(file, where, f"{var_name} is {var.type}, got {value_si!r}")
    if var.type == "Enumeration" and var.items and value_si not in dict(var.items).values():
        raise ScenarioError(
            file, where, f"{var_name} = {value_si} is no item of its Enumeration ({_items(var)})"
        )
    return var_name, value_si


def _array_value(file: str, where: str, var: Variable, value: object) -> list[object]:
    """The scenario's value of an FMI 3 array ``var``: a list (flat or nested by dimension)
    of its size, each element a value of its type (an Enumeration item by value)."""
    if not var.shape:
        raise ScenarioError(file, where, f"{var.name} is a scalar {var.type}, got a list")
    values = list(np.ravel(np.asarray(value, dtype=object)))
    size = int(np.prod(var.shape))
    if len(values) != size:
        shape = "x".join(str(d) for d in var.shape)
        raise ScenarioError(
            file, where, f"{var.name} is {var.type}[{shape}]: {size} values, got {len(values)}"
        )
    accepted = _VALUE_TYPES.get(var.kind)
    for value_i in values:
        ok = (
            accepted is not None
            and isinstance(value_i, accepted)
            and (var.kind == "boolean" or not isinstance(value_i, bool))
        )
        if not ok:
            raise ScenarioError(file, where, f"{var.name} is {var.type}[], got {value_i!r}")
    return values


def _items(var: Variable) -> str:
    """An Enumeration's items as ``name=value, ...``."""
    return ", ".join(f"{name}={value}" for name, value in var.items)


def _enumeration_value(file: str, where: str, var: Variable, item: str) -> int:
    """The value of Enumeration ``var``'s item named ``item``."""
    values = dict(var.items)
    if item not in values:
        raise ScenarioError(
            file, where, f"{var.name} has no item '{item}' (its items: {_items(var) or 'none'})"
        )
    return values[item]


#: the kinds connected outside the signal vector (:func:`text_connections`)
TEXT_KINDS = frozenset({"string", "binary"})


def connectable(source: Variable, target: Variable, check_units: bool = True) -> str | None:
    """Why an output ``source`` cannot feed an input ``target``, or None when it can
    (``check_units`` False: their units are not compared, the system converted them or
    asked for no conversion):
    scalars of the same type; reals of either FMI version (Real, Float64, Float32: a
    Float32 input takes the nearest float); an integer into an integer type that holds
    every value of the source's (Integer -> Int64, not Int32 -> Int8); an integer
    (Integer, Enumeration, Int<b>) into a Real/Float (exact up to 2**53, as SSP's implicit
    Integer-to-Real conversion). Enumerations connect to Enumerations only."""
    for var in (source, target):
        if var.shape:
            return f"{var.name} is an array: arrays are not connected"
        if var.kind not in NUMERIC_KINDS | TEXT_KINDS:
            return f"{var.name} is {var.type}: not connectable"
    if check_units and source.unit and target.unit and source.unit != target.unit:
        return (
            f"the units differ ({source.unit} -> {target.unit}): unit conversion is not supported"
        )
    if source.type == target.type:
        return None
    enumerations = {source.type, target.type} & {"Enumeration"}
    if source.kind == target.kind == "real":  # Real, Float64 (and Float32: its nearest float)
        return None
    if source.kind == target.kind == "integer" and not enumerations:
        low, high = integer_range(source.type)
        target_low, target_high = integer_range(target.type)
        if target_low <= low and high <= target_high:  # every value fits (Int8 -> Int32)
            return None
        return f"{source.type} -> {target.type}: not every {source.type} value fits"
    if source.kind == "integer" and target.kind == "real":
        return None
    return f"type mismatch: {source.type} -> {target.type}"


def _fmu_unit_conversion(
    units: dict[str, Unit], c: Connection, source: Variable, target: Variable
) -> tuple[UnitConversion | None, str | None]:
    """The conversion between two FMU variables' own units where they differ and the
    system declares none for the connectors: (conversion, None) from the FMUs'
    ``UnitDefinitions`` (None when the two are the same unit under two names), or
    (None, why not): a unit its FMU does not define, units of different dimensions."""
    if not (source.unit and target.unit) or source.unit == target.unit:
        return None, None
    ends = ((c.source_unit, source.unit), (c.target_unit, target.unit))
    definitions = []
    for unit_name, unit in ends:
        definition = units[unit_name].interface.unit_definitions.get(unit)
        if definition is None:
            return None, (
                f"the units differ ({source.unit} -> {target.unit}) and unit '{unit_name}' "
                f"does not define {unit} (its UnitDefinitions): no unit conversion"
            )
        definitions.append(definition)
    if definitions[0].exponents != definitions[1].exponents:
        return None, (
            f"the units differ ({source.unit} -> {target.unit}) and are not of the same "
            f"dimension ({definitions[0]} and {definitions[1]}): no unit conversion"
        )
    if definitions[0] == definitions[1]:
        return None, None
    return UnitConversion(source.unit, target.unit, *definitions), None


def _units_problem(c: Connection, source: Variable, target: Variable) -> str | None:
    """Why the units a system declares for a connection's connectors contradict its FMU
    variables' units, or None (a connector unit is the FMU variable's, where both say)."""
    for declared, var in zip(c.units, (source, target), strict=True):
        if declared and var.unit and declared != var.unit:
            return f"the system declares {var.name} in {declared}, its FMU in {var.unit}"
    return None


def text_connections(
    connections: list[Connection], units: dict[str, Unit]
) -> tuple[list[Connection], list[Connection]]:
    """The checked connections split into (signals, texts): String and Binary ones are not
    in the signal vector; the master passes them by name (``get_value`` / ``set_value``)."""
    signals, texts = [], []
    for c in connections:
        kind = units[c.source_unit].interface.variables[c.source_var].kind
        (texts if kind in TEXT_KINDS else signals).append(c)
    return signals, texts


def collect_connections(
    scenario: Scenario, units: dict[str, Unit], from_system: list[Connection]
) -> list[Connection]:
    """The system's connections and the scenario's, checked: known units and
    variables, output to input, types that connect (:func:`connectable`), units that
    agree or are converted (:func:`_units_problem`), the steps on a connection's way
    that apply to its ends (:func:`~orchestrator.cosim.ssp_transforms.resolve_steps`;
    an Enumeration mapping resolved to values), every input fed once."""
    file = scenario.file
    conns = list(from_system)
    for src, dst in scenario.connections:
        su, sv = split_signal(src, units)
        du, dv = split_signal(dst, units)
        conns.append(Connection(su, sv, du, dv))
    targets: dict[tuple[str, str], Connection] = {}
    for i, c in enumerate(conns):
        key = f"connections[{i - len(from_system)}]" if i >= len(from_system) else f"system {c}"
        for unit in (c.source_unit, c.target_unit):
            if unit not in units:
                raise ScenarioError(file, key, f"unknown unit '{unit}' in {c}")
        sv = units[c.source_unit].interface.variables.get(c.source_var)
        dv = units[c.target_unit].interface.variables.get(c.target_var)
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
        problem = _units_problem(c, sv, dv)
        if problem is None and not (c.suppress_unit_conversion or any(c.units)):
            conversion, problem = _fmu_unit_conversion(units, c, sv, dv)
            if conversion is not None:  # before the system's own steps, as SSP orders them
                conns[i] = c = dataclasses.replace(c, steps=(conversion, *c.steps))
        # units compared here only where one connector declares a unit: with both the
        # system converted them, with none the FMUs' definitions did (above)
        one_declared = any(c.units) and not all(c.units) and not c.suppress_unit_conversion
        problem = problem or connectable(sv, dv, check_units=one_declared)
        if problem:
            raise ScenarioError(file, key, f"{c}: {problem}")
        if c.steps:
            steps, problem = resolve_steps(c.steps, sv, dv)
            if problem:
                raise ScenarioError(file, key, f"{c}: {problem}")
            conns[i] = c = dataclasses.replace(c, steps=steps)
        if (c.target_unit, c.target_var) in targets:
            fed_by = targets[(c.target_unit, c.target_var)]
            raise ScenarioError(
                file, key, f"{c.target_unit}.{c.target_var} is already fed by {fed_by}"
            )
        targets[(c.target_unit, c.target_var)] = c
    return conns


__all__ = [
    "apply_parameters",
    "build_units",
    "collect_connections",
    "connectable",
    "derive_seed",
    "text_connections",
]

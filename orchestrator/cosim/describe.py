"""What an FMU, a system or a scenario declares: every variable a scenario can name, as data.

``kitecosim describe`` prints these descriptions (:mod:`orchestrator.cli.describe`), so that a
user can write a scenario without reading XML:

- :func:`describe_fmu`: an ``.fmu`` (FMI 1.0, 2.0 or 3.0, read by fmpy): model, FMI version,
  model identifiers and kinds, co-simulation capability flags, DefaultExperiment, GUID or
  instantiation token, and one :class:`VariableRow` per model variable;
- :func:`describe_system`: an SSP system (``.ssd`` or its folder): each component's FMU, the
  values its ParameterBindings set, its connections and DefaultExperiment;
- :func:`describe_scenario`: a scenario: its system with the scenario applied by the master's
  own assembly (FMUs swapped, parameter values checked and converted, seeds derived from
  ``run.seed``), its Python units' declared interfaces, connections, stop conditions,
  recorded signals and run settings. Nothing is loaded or run.

Names are a scenario's own: ``unit.variable`` (``kite.theta``), parameters under
``[units.<unit>.parameters]``. :meth:`Description.to_json` is what ``--json`` prints.
:func:`~orchestrator.cosim.fmu.read_description` reads a model description, strictly
validated or not, as the master does.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from orchestrator.cosim.assembly import apply_parameters, build_units, collect_connections
from orchestrator.cosim.fmi_description import (
    INTERFACES,
    read_description,
    read_interface,
    refusal,
    variable_of,
)
from orchestrator.cosim.scenario import (
    STOP_BOUNDS,
    RunSettings,
    Scenario,
    UnitOverride,
    dump_scenario,
    flat_unit_tables,
    parse_scenario,
    read_scenario_document,
)
from orchestrator.cosim.ssp import SystemDescription, read_ssd
from orchestrator.cosim.units import NUMERIC_KINDS, XML_BOOLEANS, UnitInterface, kind_of
from orchestrator.errors import ScenarioError

#: the co-simulation capability flags of FMI 2.0, as the XML and fmpy spell them
FMI2_CAPABILITIES = tuple(
    "canHandleVariableCommunicationStepSize canInterpolateInputs maxOutputDerivativeOrder "
    "canGetAndSetFMUstate canSerializeFMUstate canRunAsynchronuously "
    "canBeInstantiatedOnlyOncePerProcess canNotUseMemoryManagementFunctions "
    "providesDirectionalDerivative needsExecutionTool".split()
)
#: those of FMI 3.0, as the XML spells them (fmpy's attributes write ``FMUstate``)
FMI3_CAPABILITIES = tuple(
    "canHandleVariableCommunicationStepSize fixedInternalStepSize maxOutputDerivativeOrder "
    "recommendedIntermediateInputSmoothness canGetAndSetFMUState canSerializeFMUState "
    "providesIntermediateUpdate mightReturnEarlyFromDoStep canReturnEarlyAfterIntermediateUpdate "
    "hasEventMode providesEvaluateDiscreteStates providesAdjointDerivatives "
    "providesPerElementDependencies canBeInstantiatedOnlyOncePerProcess needsExecutionTool".split()
)

# -- the data ----------------------------------------------------------------------------------


@dataclass
class VariableRow:
    """One variable of a unit, as a scenario names it.

    Attributes
    ----------
    unit_name : str
        The unit's instance name in the system or scenario (``""`` for an FMU described alone).
    name : str
        The variable's name (``unit_name.name`` in a scenario's signals).
    causality, variability, initial : str
        As the FMU declares them (fmpy's defaults where it omits them; ``""`` for a Python unit).
    type : str
        The FMI type of the FMU's version (``Real``, ``Integer``, ``Enumeration``... in FMI 2.0;
        ``Float64``, ``Int32``... in FMI 3.0).
    unit : str
        Its unit (or its declared type's), ``""`` if none.
    start, min, max : object
        Declared values, typed (float, int, bool, str; a list for an array); None if absent.
    description : str
    items : list of [str, int] or None
        An enumeration's items: name, value.
    dimensions : list of int or str, or None
        An FMI 3.0 array's dimensions: a size, or the name of the variable that holds it.
    depends_on : list of str or None
        An output's inputs at the same instant (its direct feedthrough, from the
        ModelStructure; every input where it declares none); None for other variables.
    dependencies_declared : bool
        False for an output whose dependencies the ModelStructure does not state.
    value : object
        The value a run starts from: ``start``, or the value the system or scenario sets (SI).
    set_by : str
        ``""`` (the FMU's start), ``system`` (a ParameterBinding), ``scenario``, ``derived``
        (completed by the caller, e.g. a dive's start state) or ``run.seed`` (a seed derived
        from the run's master seed).
    set_as : str
        The scenario's key and value where they differ from ``name = value``
        (``theta_start_deg = 70.0``).
    """

    unit_name: str
    name: str
    causality: str
    variability: str
    type: str
    unit: str = ""
    start: object = None
    min: object = None
    max: object = None
    description: str = ""
    initial: str = ""
    items: list[list[object]] | None = None
    dimensions: list[int | str] | None = None
    depends_on: list[str] | None = None
    dependencies_declared: bool = True
    value: object = None
    set_by: str = ""
    set_as: str = ""

    @property
    def signal(self) -> str:
        """``unit.variable`` (the bare name for an FMU described alone)."""
        return f"{self.unit_name}.{self.name}" if self.unit_name else self.name


@dataclass
class UnitDescription:
    """One unit: an FMU (``kind = "fmu"``) or a Python unit (``"python"``).

    ``name`` is its instance name (``""`` for an FMU described alone), ``source`` its FMU file
    or its class as the scenario names it. ``info`` holds JSON-ready facts: of an FMU its model
    name, FMI version, model identifiers, kinds, capability flags, DefaultExperiment, GUID or
    instantiation token and generation tool; of a Python unit its class and options.
    ``problems`` are what fmpy's validation refused (the description was read without it),
    ``notes`` one line each on what kitecosim cannot do with it or where its FMU comes from.
    """

    name: str
    kind: str
    source: str
    info: dict[str, Any] = field(default_factory=dict)
    variables: list[VariableRow] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@dataclass
class Description:
    """A described FMU, system or scenario (``kind``), read from ``path``.

    ``info`` holds JSON-ready facts of the whole: a system's DefaultExperiment; a scenario's
    system, run settings (each ``{"value", "origin"}``), stop conditions and recorded
    signals. ``connections`` are ``{"from": "u.v", "to": "u.v", "origin": "system" |
    "scenario"}``.
    """

    kind: str
    path: str
    name: str
    info: dict[str, Any] = field(default_factory=dict)
    units: list[UnitDescription] = field(default_factory=list)
    connections: list[dict[str, str]] = field(default_factory=list)

    def variables(self) -> list[VariableRow]:
        """Every unit's variables, in unit order."""
        return [row for unit in self.units for row in unit.variables]

    def to_json(self) -> dict[str, object]:
        """JSON-ready data (``kitecosim describe --json``): ``variables`` lists every variable
        (the fields of :class:`VariableRow`, ``unit_name`` naming its unit), ``units`` each
        unit's other facts."""
        return {
            "kind": self.kind,
            "path": self.path,
            "name": self.name,
            "info": self.info,
            "units": [
                {k: v for k, v in dataclasses.asdict(u).items() if k != "variables"}
                for u in self.units
            ],
            "variables": [dataclasses.asdict(row) for row in self.variables()],
            "connections": self.connections,
        }


# -- an FMU ------------------------------------------------------------------------------------


def describe_fmu(path: Path | str, strict: bool = False) -> Description:
    """Describe one FMU (see the module docstring); raises as
    :func:`~orchestrator.cosim.fmu.read_description`."""
    unit, _ = _fmu_unit("", Path(path), strict)
    return Description("fmu", str(path), str(unit.info["model_name"] or ""), units=[unit])


def _fmu_unit(name: str, path: Path, strict: bool) -> tuple[UnitDescription, Any]:
    """The description of the FMU ``path`` as unit ``name``, and its model description."""

    md, problems = read_description(path, strict)
    unit = UnitDescription(name, "fmu", str(path), _fmu_info(md), _fmu_rows(name, md), problems)
    refused = refusal(md, path)
    if refused:
        unit.notes.append(refused)
    return unit, md


def _fmu_info(md: Any) -> dict[str, Any]:
    """The JSON-ready facts of a model description (its header)."""
    version = str(md.fmiVersion)
    interfaces = {k: getattr(md, a) for k, a in INTERFACES if getattr(md, a, None) is not None}
    experiment = md.defaultExperiment
    return {
        "model_name": md.modelName,
        "description": md.description or "",
        "fmi_version": version,
        "model_identifiers": {kind: i.modelIdentifier for kind, i in interfaces.items()},
        "kinds": list(interfaces),
        "capabilities": _capabilities(md.coSimulation, version),
        "default_experiment": None
        if experiment is None
        else {
            key: _typed("Real", getattr(experiment, attribute))
            for key, attribute in (
                ("start", "startTime"),
                ("stop", "stopTime"),
                ("step", "stepSize"),
                ("tolerance", "tolerance"),
            )
        },
        ("instantiation_token" if version.startswith("3.") else "guid"): md.guid,
        "generation_tool": " ".join(t for t in (md.generationTool, md.generationDateAndTime) if t),
    }


def _capabilities(cs: Any, version: str) -> dict[str, object]:
    """Capability flag -> value of the co-simulation interface (none for FMI 1.0, whose
    capabilities fmpy does not read, or without co-simulation)."""
    if cs is None or version.startswith("1."):
        return {}
    flags = FMI2_CAPABILITIES if version.startswith("2.") else FMI3_CAPABILITIES
    found: dict[str, object] = {}
    for flag in flags:
        value = getattr(cs, flag.replace("FMUState", "FMUstate"), None)
        if isinstance(value, str):  # fmpy keeps FMI 3.0's fixedInternalStepSize as text
            value = _typed("Float64", value)
        if value is not None:
            found[flag] = value
    return found


def _typed(fmi_type: str, text: object) -> object:
    """A declared value in its Python type (a list for an array's space-separated values);
    text that does not read as the type stays text (a description read without validation)."""
    kind = kind_of(fmi_type)
    if not isinstance(text, str) or kind not in NUMERIC_KINDS:
        return text  # None, String, Binary (hex), Clock
    words = text.split()
    if len(words) > 1:
        return [_typed(fmi_type, word) for word in words]
    word = text.strip()
    try:
        if kind == "real":
            return float(word)
        if kind == "integer":
            return int(word)
    except ValueError:
        return text
    return XML_BOOLEANS.get(word, text)


def _fmu_rows(unit_name: str, md: Any) -> list[VariableRow]:
    """One row per model variable, in the order of the model description; its name, type,
    unit, causality, variability, initial and items as the master reads them."""

    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    depends = {
        unknown.variable.name: (list(inputs), False)  # no attribute: every input
        if unknown.dependencies is None
        else ([d.name for d in unknown.dependencies if d.causality == "input"], True)
        for unknown in md.outputs
    }
    rows = []
    for v in md.modelVariables:
        declared, var = v.declaredType, variable_of(v)
        start = _typed(v.type, v.start)
        # an output the ModelStructure does not list depends on every input
        on, stated = depends.get(v.name, (list(inputs), False))
        description = v.description or ""
        if v.alias is not None:
            description = f"alias of {v.alias.name}" + (f": {description}" if description else "")
        rows.append(
            VariableRow(
                unit_name=unit_name,
                name=var.name,
                causality=var.causality or "",
                variability=var.variability or "",
                initial=var.initial or "",
                type=var.type,
                unit=var.unit,
                start=start,
                min=_typed(v.type, v.min if v.min is not None else getattr(declared, "min", None)),
                max=_typed(v.type, v.max if v.max is not None else getattr(declared, "max", None)),
                description=description,
                items=[list(item) for item in var.items] or None,
                dimensions=[
                    d.start if d.start is not None else d.variable.name for d in v.dimensions
                ]
                or None,
                depends_on=on if v.causality == "output" else None,
                dependencies_declared=stated if v.causality == "output" else True,
                value=start,
            )
        )
    return rows


# -- a system and a scenario -------------------------------------------------------------------


def describe_system(path: Path | str, strict: bool = False) -> Description:
    """Describe an SSP system (a ``SystemStructure.ssd`` or its folder): each component's FMU
    with the values its ParameterBindings set (``set_by = "system"``), the connections and
    the DefaultExperiment.

    Raises
    ------
    ScenarioError
        For the system file (:func:`~orchestrator.cosim.ssp.read_ssd`), an FMU it names that
        is missing or unreadable (:func:`~orchestrator.cosim.fmu.read_description`), or a
        bound value the FMU does not take (an unknown variable, the wrong type), as a run of
        the system would.
    """
    system = read_ssd(Path(path))
    # the bound values go through the master's checks and conversions, as a scenario's
    overrides = {
        name: UnitOverride(
            parameters=dict(values),
            origins=dict(system.parameter_origins.get(name, {})),
            bound_units=dict(system.parameter_units.get(name, {})),
        )
        for name, values in system.parameters.items()
    }
    scenario = Scenario(system.name, system.source, Path(path), units=overrides)
    return _assemble(scenario, system, strict, "system", {}, ())


def describe_scenario(
    path: Path | str,
    strict: bool = False,
    document: dict | None = None,
    derived: Collection[str] = (),
) -> Description:
    """Describe a scenario: its system with the scenario applied as the master applies it.

    Parameters
    ----------
    path : Path or str
        The scenario file (relative paths start from its folder).
    strict : bool
        As :func:`~orchestrator.cosim.fmu.read_description`, for every FMU.
    document : dict, optional
        The scenario's TOML document as it will run, where the caller completed it (a dive's
        derived start state); by default the file's.
    derived : collection of str
        Dotted keys of ``document`` that the caller derived
        (``units.kite.parameters.theta_start``, ``python_units.controller.options.mass``):
        marked ``derived``, not ``scenario``.

    Raises
    ------
    ScenarioError
        As loading and assembling the scenario for a run would (naming the file and the key),
        and as :func:`~orchestrator.cosim.fmu.read_description` for its FMUs.
    """
    data, file = read_scenario_document(path)
    data = data if document is None else document
    scenario = parse_scenario(data, file)
    system = read_ssd(scenario.system)
    desc = _assemble(scenario, system, strict or scenario.run.strict, "scenario", data, derived)
    written = data.get("run", {})
    defaults = dataclasses.asdict(RunSettings())
    experiments = [u.info["default_experiment"] or {} for u in desc.units if u.kind == "fmu"]
    run = {}
    for key, value in dataclasses.asdict(scenario.run).items():
        fmu_key = {"start_time": "start", "stop_time": "stop", "step": "step"}.get(key)
        if key in written:
            origin = "scenario"
        elif key in ("start_time", "stop_time") and getattr(system, key) is not None:
            origin = "system"  # its DefaultExperiment
        elif fmu_key and any(e.get(fmu_key) == value for e in experiments):
            origin = "FMU DefaultExperiment"
        else:
            origin = "default" if value == defaults[key] else "derived"
        run[key] = {"value": value, "origin": origin}
    desc.info = {
        "description": scenario.description,
        "system": str(scenario.system),
        "run": run,
        "stop": [
            {**dataclasses.asdict(stop), "written": _bound_as_written(table)}
            for stop, table in zip(scenario.stop, data.get("stop", []), strict=True)
        ],
        "record": {"signals": scenario.record, "every": scenario.record_every},
    }
    return desc


def _bound_as_written(stop: dict) -> str:
    """A ``[[stop]]`` table's bound as the scenario writes it where it is in degrees
    (``above_deg = 90.0``), else ``""``."""
    key = next(k for k in STOP_BOUNDS if k in stop)
    return f"{key} = {variable_literal(stop[key])}" if key.endswith("_deg") else ""


class _DeclaredUnit:
    """An FMU unit as its declaration: what the master's assembly (:func:`build_units`,
    :func:`apply_parameters`, :func:`collect_connections`) reads of a unit (its interface)
    and the parameter values it would set. Nothing is loaded or run."""

    def __init__(self, name: str, interface: UnitInterface) -> None:
        self.name = name
        self.interface = interface
        self.values: dict[str, object] = {}

    def set_parameters(self, values: dict[str, object]) -> None:
        self.values.update(values)


def _assemble(
    scenario: Scenario,
    system: SystemDescription,
    strict: bool,
    kind: str,
    data: dict,
    derived: Collection[str],
) -> Description:
    """The description of ``scenario`` (its TOML document ``data``, ``{}`` for a bare system)
    on ``system``, assembled by the master's own functions."""

    units: list[UnitDescription] = []
    declared: dict[str, _DeclaredUnit] = {}
    for name, fmu_path in system.components.items():
        override = scenario.units.get(name)
        fmu = override.fmu if override is not None and override.fmu is not None else fmu_path
        if not fmu.exists():  # a swapped FMU is checked when the scenario is read
            raise ScenarioError(str(system.source), f"Component {name}", f"FMU not found: {fmu}")
        unit, md = _fmu_unit(name, fmu, strict)
        if fmu != fmu_path:
            unit.notes.append(f"FMU from units.{name}.fmu, instead of the system's {fmu_path}")
        units.append(unit)
        declared[name] = _DeclaredUnit(name, read_interface(md))
    built: dict[str, Any] = dict(declared)
    owned: list[str] = []  # the Python units built, in the scenario's order
    try:
        build_units(scenario, system, built, owned)
        apply_parameters(scenario, built)
        connections = collect_connections(scenario, built, system.connections)
    finally:
        for name in owned:
            built[name].close()
    written = flat_unit_tables(data.get("units", {}))
    for unit in units:
        values = declared[unit.name].values
        override = scenario.units.get(unit.name) or UnitOverride()
        for row in unit.variables:
            if row.name in values:
                origin = _origin(
                    written.get(unit.name, {}).get("parameters", {}),
                    derived,
                    system.parameter_origins.get(unit.name, {}),
                    override.overridden,
                    bool(data),
                    row,
                )
                if origin is not None:  # a bare system's derived seed is not its own
                    row.value, (row.set_by, row.set_as) = values[row.name], origin
    for name in owned:
        options = data.get("python_units", {}).get(name, {}).get("options", {})
        units.append(
            _python_unit(
                name, scenario.python_units[name].class_name, built[name], options, derived
            )
        )
    n_system = len(system.connections)
    return Description(
        kind=kind,
        path=str(scenario.path or system.source),
        name=scenario.name,
        info={"default_experiment": {"start": system.start_time, "stop": system.stop_time}},
        units=units,
        connections=[
            {
                "from": f"{c.source_unit}.{c.source_var}",
                "to": f"{c.target_unit}.{c.target_var}",
                "origin": "system" if i < n_system else "scenario",
                "steps": [str(step) for step in c.steps],
            }
            for i, c in enumerate(connections)
        ],
    )


def _origin(
    written: dict,
    derived: Collection[str],
    bound: dict[str, str],
    overridden: dict[str, str],
    scenario: bool,
    row: VariableRow,
) -> tuple[str, str] | None:
    """(set_by, set_as) of a value the assembly sets in ``row``'s variable: ``written`` is the
    scenario's ``[units.<unit>.parameters]``, ``bound`` where the system binds each of the
    unit's values, ``overridden`` the scenario keys that replace one of them (-> where)."""
    for key in (row.name, f"{row.name}_deg"):
        if key in written:
            dotted = f"units.{row.unit_name}.parameters.{key}"
            label = "derived" if dotted in derived else "scenario"
            details = [] if key == row.name else [f"{key} = {variable_literal(written[key])}"]
            if key in overridden:
                details.append(f"over the system's, {overridden[key]}")
            return label, ", ".join(details)
    if row.name in bound:
        return "system", bound[row.name]
    if scenario and row.name == "seed":
        return "run.seed", ""
    return None


def _python_unit(
    name: str, class_name: str, unit: Any, options: dict, derived: Collection[str]
) -> UnitDescription:
    """A Python unit's description: its class, options and declared interface."""
    cls = type(unit)
    interface: UnitInterface = unit.interface
    rows = [
        VariableRow(
            unit_name=name,
            name=v.name,
            causality=v.causality,
            variability="",
            type=v.type,
            unit=v.unit,
            start=v.start,
            value=v.start,
            depends_on=[
                i for i in interface.input_names if i in interface.feedthrough.get(v.name, ())
            ]
            if v.causality == "output"
            else None,
        )
        for v in interface.variables.values()
    ]
    doc = (cls.__doc__ or "").strip().splitlines()
    info = {
        "class": class_name,
        "python_class": f"{cls.__module__}:{cls.__qualname__}",
        "doc": doc[0] if doc else "",
        "options": dict(options),
        "derived_options": [o for o in options if f"python_units.{name}.options.{o}" in derived],
    }
    return UnitDescription(name, "python", class_name, info, rows)


def variable_literal(value: object) -> str:
    """A value as a scenario's TOML writes it (``7.0``, ``true``, ``"naca4415.csv"``, a table
    inline), spelt by :func:`~orchestrator.cosim.scenario.dump_scenario`; ``repr`` for a value
    TOML cannot write (NaN, an infinity)."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {variable_literal(v)}" for k, v in value.items()) + " }"
    try:
        return dump_scenario({"v": value}).removeprefix("v = ").rstrip("\n")
    except ScenarioError:
        return repr(value)

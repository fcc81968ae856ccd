"""The verb ``describe``: every variable of an FMU, a system or a scenario, as a table.

``kitecosim describe PATH [--json] [--strict]`` takes an ``.fmu``, an SSP system (its
``.ssd`` or the folder holding ``SystemStructure.ssd``) or a scenario ``.toml``. It prints
each unit's header and one row per variable (causality, variability, initial, type, unit,
start, range, the inputs an output depends on, what sets it, description), then the connections,
the values set and, for a scenario, its run settings, stop conditions and recorded signals.
The data is :mod:`orchestrator.cosim.describe`'s; this module lays it out. A dive scenario is
described as it runs: completed with what ``kitecosim dive`` derives (marked ``derived``).
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrator.cli.run import STRICT_HELP, ensure_used_fmus
from orchestrator.errors import UsageError

if TYPE_CHECKING:  # fmpy and the core load when the verb runs, not at every start
    from orchestrator.cosim.describe import Description, UnitDescription, VariableRow

#: the table's columns; one that is empty in every row of a unit is left out
COLUMNS = (
    "variable",
    "causality",
    "variability",
    "initial",
    "type",
    "unit",
    "start",
    "range",
    "depends on",
    "set by",
    "description",
)
#: what PATH may be, for the messages
ACCEPTED = (
    "an .fmu, an SSP system (.ssd, a folder with SystemStructure.ssd, or an .ssp archive) or a "
    "scenario .toml"
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the verb ``describe`` to ``sub``."""
    p = sub.add_parser(
        "describe",
        help="list every variable of an FMU, an SSP system or a scenario (causality, type, "
        "unit, start, range, description), as a table or --json",
    )
    p.add_argument("path", help=ACCEPTED)
    p.add_argument("--json", action="store_true", help="print JSON instead of the table")
    p.add_argument("--strict", action="store_true", help=STRICT_HELP)
    p.set_defaults(func=_cmd_describe)


def _cmd_describe(args: argparse.Namespace) -> int:
    from orchestrator.cosim.fmi_description import validation_warning

    desc = describe_path(Path(args.path), args.strict)
    for unit in desc.units:
        if unit.problems:
            warnings.warn(validation_warning(unit.source, unit.problems), stacklevel=1)
    if args.json:
        print(json.dumps(desc.to_json(), indent=2, default=str))
    else:
        print("\n".join(text_lines(desc)))
    return 0


def describe_path(path: Path, strict: bool) -> Description:
    """The description of ``path``, by what it is (see the module docstring).

    Raises
    ------
    UsageError
        ``path`` does not exist or is none of the kinds described.
    ScenarioError
        As :mod:`orchestrator.cosim.describe` (a file that cannot be read, strict validation).
    """
    from orchestrator.cosim.describe import describe_fmu

    if not path.exists():
        raise UsageError("path", f"{path}: no such file or folder", str(path))
    suffix = path.suffix.lower()
    if path.is_dir():
        if not (path / "SystemStructure.ssd").is_file():
            raise UsageError(
                "path", f"{path}: a folder without SystemStructure.ssd (describe takes {ACCEPTED})"
            )
        return _describe_system(path, strict)
    if suffix == ".fmu":
        return describe_fmu(path, strict)
    if suffix in (".ssd", ".ssp"):  # an archive is read from its unpacked copy (ssp.py)
        return _describe_system(path, strict)
    if suffix == ".toml":
        return _describe_scenario(path, strict)
    raise UsageError("path", f"{path}: not a kind of file describe takes ({ACCEPTED})")


def _describe_system(path: Path, strict: bool) -> Description:
    """A system's description; kitecosim's own FMUs built first if it uses them."""
    from orchestrator.cosim.describe import describe_system
    from orchestrator.cosim.scenario import Scenario

    ensure_used_fmus(Scenario(path.stem, None, path), None)
    return describe_system(path, strict)


def _describe_scenario(path: Path, strict: bool) -> Description:
    """A scenario's description (kitecosim's own FMUs built first if it uses them); a dive
    scenario completed as ``kitecosim dive`` runs it."""
    from orchestrator.cosim.describe import describe_scenario
    from orchestrator.cosim.scenario import parse_scenario, read_scenario_document
    from orchestrator.dive.scenarios import DERIVED, complete_dive_scenario, is_dive_scenario

    data, file = read_scenario_document(path)
    dive = is_dive_scenario(data)
    checked = parse_scenario(data, file)  # the file's own keys first, as `run` checks them
    ensure_used_fmus(checked, data if dive else None)
    if not dive:
        return describe_scenario(file, strict)
    setup = complete_dive_scenario(data, file)
    derived = [key for key in DERIVED if not _states(data, key)]
    return describe_scenario(file, strict, setup.document, derived)


def provenance_lines(path: Path, strict: bool) -> list[str]:
    """What comes from where in a scenario, as ``validate --scenario`` prints it: its
    connections (the system's or its own, with the steps on their way), every value set
    (by the scenario, over which of the system's bindings, by the system and where, or
    derived) and the run settings (scenario, the system's or an FMU's DefaultExperiment,
    default)."""
    lines = []
    for title, body in _sections(_describe_scenario(Path(path), strict)):
        if title.startswith(("connections", "values set", "run")):
            lines += [title, *("  " + text for text in body or ["(none)"])]
    return lines


def _states(document: dict, dotted: str) -> bool:
    """Does the scenario document state the key ``a.b.c`` (or ``a.b.c_deg``) itself?"""
    *tables, key = dotted.split(".")
    for name in tables:
        document = document.get(name, {}) if isinstance(document, dict) else {}
    return isinstance(document, dict) and (key in document or f"{key}_deg" in document)


# -- text --------------------------------------------------------------------------------------


def text_lines(desc: Description) -> list[str]:
    """The description as the lines ``kitecosim describe`` prints."""
    lines = [f"{desc.kind} {desc.name}: {desc.path}"]
    lines += _labelled(_description_header(desc))
    for unit in desc.units:
        if unit.name:
            lines += ["", f"unit {unit.name}: {unit.source}"]
        lines += _labelled(unit_header(unit))
        lines += ["", *table([variable_cells(row) for row in unit.variables])]
    for title, body in _sections(desc):
        lines += ["", title, *("  " + text for text in body or ["(none)"])]
    return lines


def _labelled(pairs: list[tuple[str, str]]) -> list[str]:
    width = max((len(label) for label, _ in pairs), default=0)
    return [f"  {label.ljust(width)}  {text}" for label, text in pairs]


def table(rows: list[list[str]]) -> list[str]:
    """Rows of cells (:data:`COLUMNS`) as aligned lines under a header line; a column that is
    empty in every row is left out."""
    if not rows:
        return ["  (no variables)"]
    keep = [i for i in range(len(COLUMNS)) if i == 0 or any(row[i] for row in rows)]
    grid = [[COLUMNS[i] for i in keep]] + [[row[i] for i in keep] for row in rows]
    widths = [max(len(line[j]) for line in grid) for j in range(len(keep))]
    return [
        "  " + "  ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)).rstrip()
        for line in grid
    ]


def _literal(row: VariableRow, value: object) -> str:
    """A value as a scenario writes it; an enumeration's with its item's name."""
    from orchestrator.cosim.describe import variable_literal

    if value is None:
        return ""
    text = variable_literal(value)
    names = [name for name, number in row.items or () if number == value]
    return f"{text} ({names[0]})" if names and not isinstance(value, bool) else text


def variable_cells(row: VariableRow) -> list[str]:
    """The text of each of :data:`COLUMNS` for one variable."""
    from orchestrator.cosim.describe import variable_literal

    kind = row.type
    if row.dimensions:
        kind += "[" + ", ".join(str(d) for d in row.dimensions) + "]"
    span = ""
    if row.min is not None or row.max is not None:
        low = "" if row.min is None else variable_literal(row.min)
        high = "" if row.max is None else variable_literal(row.max)
        span = f"{low} .. {high}".strip()
    depends = ""
    if row.depends_on is not None:
        if not row.dependencies_declared and row.depends_on:
            depends = "every input (not declared)"
        else:
            depends = ", ".join(row.depends_on) or "-"
    set_by = row.set_by
    details = [row.set_as] if row.set_as else []
    if set_by and row.start is not None and row.start != row.value:
        details.append(f"FMU start {_literal(row, row.start)}")
    if set_by and details:
        set_by += " (" + ", ".join(details) + ")"
    description = row.description
    if row.items:
        items = ", ".join(f"{name}={number}" for name, number in row.items)
        description = f"[{items}] {description}".rstrip()
    return [
        row.signal,
        row.causality,
        row.variability,
        row.initial,
        kind,
        row.unit,
        _literal(row, row.value),
        span,
        depends,
        set_by,
        description,
    ]


def unit_header(unit: UnitDescription) -> list[tuple[str, str]]:
    """(label, text) lines that head a unit's table."""
    from orchestrator.cosim.describe import variable_literal

    info = unit.info
    if unit.kind == "python":
        named = info["class"]
        if named != info["python_class"]:
            named += f" ({info['python_class']})"
        lines = [("class", named)]
        if info["doc"]:
            lines.append(("about", info["doc"]))
        for key, value in info["options"].items():
            mark = "  (derived)" if key in info["derived_options"] else ""
            lines.append(("option", f"options.{key} = {variable_literal(value)}{mark}"))
        lines.append(("in a scenario", f"[python_units.{unit.name}], signals {unit.name}.<name>"))
        return lines
    model = info["model_name"] + (f": {info['description']}" if info["description"] else "")
    identifiers = ", ".join(f"{i} ({kind})" for kind, i in info["model_identifiers"].items())
    lines = [
        ("model", model),
        ("FMI version", info["fmi_version"]),
        ("model identifier", identifiers or "none"),
        ("kind", ", ".join(info["kinds"]) or "none declared"),
    ]
    flags = info["capabilities"]
    if flags:
        has = [
            f if v is True else f"{f}={variable_literal(v)}"
            for f, v in flags.items()
            if v is not False
        ]
        lines.append(("capabilities", ", ".join(has) or "none"))
        lacks = [f for f, v in flags.items() if v is False]
        if lacks:
            lines.append(("lacks", ", ".join(lacks)))
    lines.append(("default experiment", _experiment(info["default_experiment"])))
    for key, label in (("guid", "GUID"), ("instantiation_token", "instantiationToken")):
        if key in info:
            lines.append((label, str(info[key])))
    if info["generation_tool"]:
        lines.append(("generated by", info["generation_tool"]))
    if unit.name:
        lines.append(
            ("in a scenario", f"[units.{unit.name}.parameters], signals {unit.name}.<name>")
        )
    lines += [("note", note) for note in unit.notes]
    lines += [("not valid", problem) for problem in unit.problems]
    return lines


def _experiment(experiment: dict[str, float | None] | None) -> str:
    if not experiment or all(v is None for v in experiment.values()):
        return "none"
    return ", ".join(f"{k} {v:g}" for k, v in experiment.items() if v is not None)


def _description_header(desc: Description) -> list[tuple[str, str]]:
    """(label, text) lines that head a system's or a scenario's description."""
    info = desc.info
    lines: list[tuple[str, str]] = []
    if desc.kind == "fmu":
        return lines
    if desc.kind == "scenario":
        about = info["description"].strip().splitlines()
        if about:
            lines.append(("about", about[0] + (" ..." if len(about) > 1 else "")))
        lines.append(("system", info["system"]))
    else:
        lines.append(("default experiment", _experiment(info["default_experiment"])))
    lines.append(("units", ", ".join(u.name for u in desc.units)))
    return lines


def _sections(desc: Description) -> list[tuple[str, list[str]]]:
    """(title, lines) of the parts after the units: connections, values set, and for a
    scenario its run settings, stop conditions and recorded signals."""
    from orchestrator.cosim.describe import variable_literal

    if desc.kind == "fmu":
        return []
    links = [
        f"{c['from']} -> {c['to']}  ({c['origin']})"
        + (f"  [{'; '.join(c['steps'])}]" if c.get("steps") else "")
        for c in desc.connections
    ]
    values = [
        f"{row.signal} = {variable_literal(row.value)}  ({row.set_by}"
        + (f": {row.set_as}" if row.set_as else "")
        + ")"
        for row in desc.variables()
        if row.set_by
    ]
    title = "parameter bindings" if desc.kind == "system" else "values set"
    sections = [(f"connections ({len(links)})", links), (f"{title} ({len(values)})", values)]
    if desc.kind == "scenario":
        info = desc.info
        run = [
            f"{k} = {variable_literal(s['value'])}  ({s['origin']})" for k, s in info["run"].items()
        ]
        stops = [
            f"{s['signal']} {'<' if s['below'] is not None else '>'} "
            f"{s['below'] if s['below'] is not None else s['above']!r}"
            + (f" ({s['written']})" if s["written"] else "")
            + f" -> {s['status']}"
            for s in info["stop"]
        ]
        every = info["record"]["every"]
        signals = info["record"]["signals"]
        sections += [
            ("run", run),
            (f"stop conditions ({len(stops)})", stops),
            (
                "record" + (f" (every {every} points)" if every > 1 else ""),
                [signals] if isinstance(signals, str) else list(signals),
            ),
        ]
    return sections

"""The sources of a block's FMI 2.0 co-simulation FMU, generated from its FunctionBlock.

:func:`write_block_fmu` writes, into one folder (a build output, never committed):

- ``<Id>_casadi.c`` / ``.h``: the casadi-generated C of ``block.function`` (casadi's
  function ABI, ``casadi_int`` = ``long long``), its symbols prefixed with the model
  identifier so that they clash with nothing;
- ``<Id>_block.c``: the block for the FMU glue of ``models/common`` -- the data struct
  (one double per parameter, input and output), the value references and the variable
  table (``KC_REAL_PARAMETER``/``INPUT``/``OUTPUT`` rows with the parameters' defaults
  and ranges), the failure messages of the status output, and the :c:type:`KcBlock`
  that ``models/common/block/kc_block.c`` evaluates;
- ``modelDescription.xml``: the parameters (start, min, max and the kitecosim
  ``minExclusive`` annotation, as the plant FMUs declare them), inputs and outputs with
  units and descriptions, the ModelStructure from :meth:`FunctionBlock.feedthrough`,
  the SourceFiles, a GUID derived from the content;
- ``resources/``: the files the block's tables are read from.

Everything comes from the FunctionBlock: its names, units, descriptions, parameter
ranges, dependencies and failure texts are not repeated anywhere by hand. The FMU is
algebraic (no state): its outputs are the function of the inputs last set, evaluated
when they are read and in every ``fmi2DoStep``; a failed evaluation (a non-zero status,
an output that is not finite) is ``fmi2Discard`` with the text of
:meth:`FunctionBlock.failure_message`.

A table ``t`` of block ``Id`` is loaded by ``KC_TABLE_LOADER(Id_load_t)``, which a
hand-written C file given in ``sources`` defines (``models/common/block/kc_block.h``).
The build (CMake, :mod:`orchestrator.kite.fmus`) compiles the folder's C files with
the glue and :attr:`FmuSources.sources`.
"""

from __future__ import annotations

import fcntl
import hashlib
import math
import re
import tempfile
import uuid
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrator.cosim.physical_units import BASE_UNITS
from orchestrator.errors import InvalidValueError
from orchestrator.paths import REPO_ROOT

if TYPE_CHECKING:  # casadi and numpy load only to generate (FmuSources is light)
    import casadi as ca

    from orchestrator.cosim.function_block import FunctionBlock

__all__ = [
    "BLOCK_GLUE_DIR",
    "GLUE_DIR",
    "FmuSources",
    "base_units",
    "write_block_fmu",
]

#: the FMU glue every kitecosim FMU is built on
GLUE_DIR = REPO_ROOT / "models" / "common"
#: the glue of block FMUs (kc_block.c, kc_block.h)
BLOCK_GLUE_DIR = GLUE_DIR / "block"
#: name of the kitecosim ``<Tool>`` annotation (as the plant FMUs declare it)
TOOL_NAME = "kitecosim"
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"
_CASADI_OPTIONS = {"with_header": True, "main": False, "casadi_int": "long long int"}


@dataclass(frozen=True)
class FmuSources:
    """The sources of one FMU whose model folder is not under ``models/``.

    Attributes
    ----------
    identifier : str
        Model identifier.
    folder : Path
        ``modelDescription.xml``, ``resources/`` and the FMU's own ``.c``/``.h`` files.
    sources : tuple of Path
        Further ``.c``/``.h`` files compiled into it and packed into ``sources/``.
    """

    identifier: str
    folder: Path
    sources: tuple[Path, ...] = ()


# -- units --------------------------------------------------------------------------

_DERIVED: dict[str, dict[str, int]] = {
    "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "Hz": {"s": -1},
}
_TOKEN = re.compile(r"\s*(?:(?P<name>[A-Za-z]+)(?P<exp>[+-]?\d+)?|(?P<op>[./()])|(?P<one>1))")


def base_units(unit: str) -> dict[str, int]:
    """The SI base-unit exponents of a unit string (Modelica's unit syntax, SI names).

    ``"m/(s.rad)"`` -> ``{"m": 1, "s": -1, "rad": -1}``; ``"1"`` -> ``{}``.

    Raises
    ------
    InvalidValueError
        For a string that is not a product/quotient of known SI units.
    """
    tokens: list[tuple[str, str, int]] = []
    position = 0
    while position < len(unit):
        match = _TOKEN.match(unit, position)
        if match is None or match.end() == position:
            raise InvalidValueError("unit", unit, f"cannot read it at character {position}")
        if match["name"]:
            tokens.append(("name", match["name"], int(match["exp"] or 1)))
        else:
            tokens.append((match["op"] or "1", "", 0))
        position = match.end()
    exponents, rest = _quotient(unit, tokens)
    if rest:
        raise InvalidValueError("unit", unit, "unexpected text after the unit")
    return {k: v for k, v in exponents.items() if v != 0}


def _factor(unit: str, tokens: list) -> tuple[dict[str, int], list]:
    if not tokens:
        raise InvalidValueError("unit", unit, "ends where a unit was expected")
    kind, name, exponent = tokens[0]
    if kind == "(":
        inner, rest = _quotient(unit, tokens[1:])
        if not rest or rest[0][0] != ")":
            raise InvalidValueError("unit", unit, "a parenthesis is not closed")
        return inner, rest[1:]
    if kind == "1":
        return {}, tokens[1:]
    if kind != "name":
        raise InvalidValueError("unit", unit, f"'{kind}' where a unit was expected")
    if name in BASE_UNITS:
        return {name: exponent}, tokens[1:]
    if name in _DERIVED:
        return {k: v * exponent for k, v in _DERIVED[name].items()}, tokens[1:]
    raise InvalidValueError("unit", unit, f"'{name}' is not an SI unit this generator knows")


def _product(unit: str, tokens: list) -> tuple[dict[str, int], list]:
    total, tokens = _factor(unit, tokens)
    while tokens and tokens[0][0] == ".":
        more, tokens = _factor(unit, tokens[1:])
        for k, v in more.items():
            total[k] = total.get(k, 0) + v
    return total, tokens


def _quotient(unit: str, tokens: list) -> tuple[dict[str, int], list]:
    numerator, tokens = _product(unit, tokens)
    if tokens and tokens[0][0] == "/":
        denominator, tokens = _factor(unit, tokens[1:])
        for k, v in denominator.items():
            numerator[k] = numerator.get(k, 0) - v
    return numerator, tokens


# -- checks -------------------------------------------------------------------------

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while _Alignas _Alignof _Atomic _Bool _Complex "
    "_Generic _Imaginary _Noreturn _Static_assert _Thread_local".split()
)
_C_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _check_name(block: FunctionBlock, what: str, name: str) -> None:
    if not _C_NAME.match(name) or name in _C_KEYWORDS:
        raise InvalidValueError(
            f"{block.identifier}.{what}", name, "must be a C identifier and not a C keyword"
        )


def _variable_names(block: FunctionBlock) -> list[str]:
    """Parameters, inputs, outputs: the FMU's variables in value-reference order."""
    _check_name(block, "identifier", block.identifier)
    names = [*block.parameter_names, *block.inputs, *block.outputs]
    for name in names:
        _check_name(block, "variable", name)
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InvalidValueError(
            f"{block.identifier}.variables", duplicates, "each name may be one variable only"
        )
    for table in block.tables:
        _check_name(block, "table", table.name)
        if not table.resource or Path(table.resource).name != table.resource:
            raise InvalidValueError(
                f"{block.identifier}.tables.{table.name}.resource",
                table.resource,
                "must be a file name inside resources/",
            )
    return names


def _start_inputs(block: FunctionBlock, input_starts: Mapping[str, float]) -> list[float]:
    """The inputs' start values; the block must evaluate validly there (so that the FMU
    leaves initialisation at its start values)."""
    import numpy as np

    unknown = sorted(set(input_starts) - set(block.inputs))
    if unknown:
        raise InvalidValueError(f"{block.identifier}.input_starts", unknown, "not inputs")
    u = np.array([float(input_starts.get(name, 0.0)) for name in block.inputs])
    if not np.all(np.isfinite(u)):
        raise InvalidValueError(f"{block.identifier}.input_starts", u.tolist(), "not finite")
    for parameter in block.parameters:
        problem = parameter.problem(parameter.default)
        if problem is not None:
            raise InvalidValueError(f"{block.identifier}.parameters", parameter.name, problem)
    failed = block.failure(u, block.evaluate(u))
    if failed is not None:
        raise InvalidValueError(
            f"{block.identifier}.input_starts",
            dict(zip(block.inputs, u.tolist(), strict=True)),
            f"the block fails there: {failed[1]}",
        )
    return u.tolist()


# -- C ------------------------------------------------------------------------------


def _c_string(text: str) -> str:
    """A C string literal of ``text`` (UTF-8, bytes outside printable ASCII as octal)."""
    out = []
    for byte in text.encode("utf-8"):
        char = chr(byte)
        if char in '"\\':
            out.append("\\" + char)
        elif 0x20 <= byte < 0x7F and char != "?":  # '?': no trigraphs
            out.append(char)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _c_double(value: float) -> str:
    if math.isinf(value):
        return "KC_UNBOUNDED" if value > 0 else "-KC_UNBOUNDED"
    return repr(float(value))


def _casadi_source(block: FunctionBlock) -> tuple[str, str, ca.Function]:
    """(C, header, the renamed function) of ``block.function``, symbols prefixed."""
    import casadi as ca

    f = block.function
    arguments = f.mx_in()
    renamed = ca.Function(f"{block.identifier}_{f.name()}", arguments, f.call(arguments))
    generator = ca.CodeGenerator(
        f"{block.identifier}_casadi.c", {**_CASADI_OPTIONS, "prefix": f"{block.identifier}_"}
    )
    generator.add(renamed)
    with tempfile.TemporaryDirectory() as tmp:
        generator.generate(tmp + "/")
        source = Path(tmp, f"{block.identifier}_casadi.c").read_text()
        header = Path(tmp, f"{block.identifier}_casadi.h").read_text()
    banner = (
        f"/* {block.identifier}_casadi.c -- generated by orchestrator.cosim.block_fmu from the\n"
        f" * casadi Function of the block {block.identifier}: a build output, not edited. */\n"
        "#if defined(__GNUC__)\n"
        '#pragma GCC diagnostic ignored "-Wunused-parameter" /* casadi\'s own code */\n'
        "#endif\n"
    )
    return banner + source, header, renamed


def _failure_rows(block: FunctionBlock) -> list[str]:
    rows = []
    for failure in block.failures:
        unit = block.signal_units.get(failure.signal, "")
        if failure.signal in block.inputs:
            kind, index = "KC_SIGNAL_INPUT", block.inputs.index(failure.signal)
        else:
            kind, index = "KC_SIGNAL_OUTPUT", block.outputs.index(failure.signal)
        # FunctionBlock.failure_message: f"{signal} = {value} {unit} {message}" with
        # double spaces made single; the value holds no space, so prefix and suffix
        # can be collapsed on their own
        prefix = f"{failure.signal} = ".replace("  ", " ")
        suffix = f" {unit} {failure.message}".replace("  ", " ")
        rows.append(
            f"    {{{float(failure.code)!r}, {kind}, {index}, {_c_string(prefix)}, "
            f"{_c_string(suffix)}}},"
        )
    return rows


# size: one template of the generated adapter, read top to bottom like the file it writes
def _block_source(
    block: FunctionBlock, function: ca.Function, u0: Sequence[float], guid: str
) -> str:
    ident = block.identifier
    n_p, n_u, n_y = len(block.parameters), len(block.inputs), len(block.outputs)
    names = [*block.parameter_names, *block.inputs, *block.outputs]
    enum = ",\n".join(f"    VR_{name} = {i}" for i, name in enumerate(names))
    fields = "\n".join(
        [f"    double {p.name}; /* parameter [{p.unit}] */" for p in block.parameters]
        + [f"    double {n}; /* input [{block.signal_units.get(n, '')}] */" for n in block.inputs]
        + [f"    double {n}; /* output [{block.signal_units.get(n, '')}] */" for n in block.outputs]
    )
    rows = [
        f"    KC_REAL_PARAMETER({p.name}, {_c_double(p.default)}, {_c_double(p.minimum)}, "
        f"{_c_double(p.maximum)}, {1 if p.minimum_open else 0}),"
        for p in block.parameters
    ]
    rows += [
        f"    KC_REAL_INPUT({name}, {_c_double(value)}, -KC_UNBOUNDED, KC_UNBOUNDED, 0),"
        for name, value in zip(block.inputs, u0, strict=True)
    ]
    rows += [f"    KC_REAL_OUTPUT({name})," for name in block.outputs]
    loaders = "\n".join(f"KC_TABLE_LOADER({ident}_load_{t.name});" for t in block.tables)
    tables = "\n".join(
        f"    {{{_c_string(t.name)}, {_c_string(t.resource)}, {t.values.size}, "
        f"{ident}_load_{t.name}}},"
        for t in block.tables
    )
    failures = "\n".join(_failure_rows(block))
    status = -1 if block.status is None else block.outputs.index(block.status)
    status_name = _c_string(block.status or "")
    return f"""/* {ident}_block.c -- generated by orchestrator.cosim.block_fmu from the
 * FunctionBlock {ident}: its variables for models/common (kc_model.h) and its law
 * for models/common/block (kc_block.h).  A build output, not edited. */
#include <stddef.h>

#include "kc_block.h"
#include "{ident}_casadi.h"

typedef enum {{
{enum},
    N_VARIABLES = {len(names)}
}} ValueReference;

typedef struct {{
{fields}
}} BlockData;

#define KC_DATA BlockData

static const KcVariable variables[N_VARIABLES] = {{
{chr(10).join(rows)}
}};

{loaders}
static const KcBlockTable tables[{max(len(block.tables), 1)}] = {{
{tables or "    {NULL, NULL, 0, NULL},"}
}};

static const KcBlockFailure failures[{max(len(block.failures), 1)}] = {{
{failures or "    {0.0, KC_SIGNAL_OUTPUT, 0, NULL, NULL},"}
}};

static const KcBlock block = {{
    .function_name = {_c_string(function.name())},
    .function = {function.name()},
    .sz_arg = {function.sz_arg()},
    .sz_res = {function.sz_res()},
    .sz_iw = {function.sz_iw()},
    .sz_w = {function.sz_w()},
    .variables = variables,
    .n_parameters = {n_p},
    .n_inputs = {n_u},
    .n_outputs = {n_y},
    .tables = tables,
    .n_tables = {len(block.tables)},
    .status = {status},
    .status_name = {status_name},
    .failures = failures,
    .n_failures = {len(block.failures)},
}};

static int prepare(void *data, void **resources, const char *resource_dir, KcError *err) {{
    (void)data;
    return kc_block_prepare(&block, resources, resource_dir, err);
}}

static int compute_outputs(void *data, void *resources, KcError *err) {{
    return kc_block_evaluate(&block, data, resources, err);
}}

const KcModelSpec kc_model_spec = {{
    .identifier = {_c_string(ident)},
    .guid = {_c_string(guid)},
    .variables = variables,
    .n_variables = N_VARIABLES,
    .data_size = sizeof(BlockData),
    .n_continuous = 0,
    .state_offset = 0,
    .step_offset = 0,
    .algebraic = 1,
    .derive_from_starts = kc_block_derive_from_starts,
    .prepare = prepare,
    .release = kc_block_release,
    .begin_step = NULL,
    .derivatives = NULL,
    .sample_update = NULL,
    .compute_outputs = compute_outputs,
}};
"""


# -- modelDescription -----------------------------------------------------------------


def _dependencies(sparsity: ca.Sparsity, n_rows: int) -> list[set[int]]:
    rows, cols = sparsity.get_triplet()
    out: list[set[int]] = [set() for _ in range(n_rows)]
    for row, col in zip(rows, cols, strict=True):
        out[row].add(col)
    return out


def _unknown(parent: ET.Element, index: int, dependencies: Sequence[int]) -> None:
    attributes = {"index": str(index), "dependencies": " ".join(map(str, dependencies))}
    if dependencies:
        attributes["dependenciesKind"] = " ".join("dependent" for _ in dependencies)
    ET.SubElement(parent, "Unknown", attributes)


def _model_structure(root: ET.Element, block: FunctionBlock) -> None:
    n_p, n_u = len(block.parameters), len(block.inputs)
    feedthrough = block.feedthrough()
    on_parameters = _dependencies(block.function.sparsity_jac(1, 0), len(block.outputs))
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for j, name in enumerate(block.outputs):
        index = n_p + n_u + j + 1
        on_inputs = sorted(n_p + block.inputs.index(i) + 1 for i in feedthrough[name])
        _unknown(outputs, index, on_inputs)
        _unknown(initial, index, sorted(on_inputs + [k + 1 for k in on_parameters[j]]))


def _units(root: ET.Element, block: FunctionBlock) -> None:
    used = dict.fromkeys(
        [p.unit for p in block.parameters]
        + [block.signal_units.get(n, "") for n in (*block.inputs, *block.outputs)]
    )
    definitions = ET.SubElement(root, "UnitDefinitions")
    for unit in used:
        if not unit:
            continue
        element = ET.SubElement(definitions, "Unit", {"name": unit})
        exponents = base_units(unit)
        if exponents:
            ET.SubElement(
                element, "BaseUnit", {k: str(exponents[k]) for k in BASE_UNITS if k in exponents}
            )


def _variable(
    parent: ET.Element,
    index: int,
    name: str,
    attributes: dict[str, str],
    description: str,
    real: dict[str, str],
) -> ET.Element:
    parent.append(ET.Comment(f" {index} "))
    attributes = {"name": name, "valueReference": str(index - 1), **attributes}
    if description:
        attributes["description"] = description
    variable = ET.SubElement(parent, "ScalarVariable", attributes)
    ET.SubElement(variable, "Real", {k: v for k, v in real.items() if v})
    return variable


def _model_variables(root: ET.Element, block: FunctionBlock, u0: Sequence[float]) -> None:
    variables = ET.SubElement(root, "ModelVariables")
    index = 1
    for p in block.parameters:
        real = {"unit": p.unit, "start": repr(float(p.default))}
        if math.isfinite(p.minimum):
            real["min"] = repr(float(p.minimum))
        if math.isfinite(p.maximum):
            real["max"] = repr(float(p.maximum))
        fixed = {"causality": "parameter", "variability": "fixed", "initial": "exact"}
        variable = _variable(variables, index, p.name, fixed, p.description, real)
        if p.minimum_open:
            annotations = ET.SubElement(variable, "Annotations")
            tool = ET.SubElement(annotations, "Tool", {"name": TOOL_NAME})
            ET.SubElement(tool, "Range", {"minExclusive": "true"})
        index += 1
    for name, value in zip(block.inputs, u0, strict=True):
        unit = block.signal_units.get(name, "")
        attributes = {"causality": "input", "variability": "continuous"}
        description = block.signal_descriptions.get(name, "")
        _variable(
            variables,
            index,
            name,
            attributes,
            description,
            {"unit": unit, "start": repr(float(value))},
        )
        index += 1
    for name in block.outputs:
        unit = block.signal_units.get(name, "")
        attributes = {"causality": "output", "variability": "continuous", "initial": "calculated"}
        description = block.signal_descriptions.get(name, "")
        _variable(variables, index, name, attributes, description, {"unit": unit})
        index += 1


def _model_description(
    block: FunctionBlock, u0: Sequence[float], source_files: Sequence[str], guid: str
) -> str:
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": block.identifier,
            "guid": guid,
            "description": block.description,
            "generationTool": "kitecosim (orchestrator.cosim.block_fmu)",
            "variableNamingConvention": "flat",
            "numberOfEventIndicators": "0",
        },
    )
    cosimulation = ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": block.identifier,
            "canHandleVariableCommunicationStepSize": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "canNotUseMemoryManagementFunctions": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "providesDirectionalDerivative": "false",
        },
    )
    files = ET.SubElement(cosimulation, "SourceFiles")
    for name in source_files:
        ET.SubElement(files, "File", {"name": name})
    _units(root, block)
    categories = ET.SubElement(root, "LogCategories")
    for category in ("logStatusError", "logStatusWarning", "logStatusDiscard", "logEvents"):
        ET.SubElement(categories, "Category", {"name": category})
    _model_variables(root, block, u0)
    _model_structure(root, block)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


# -- the folder -----------------------------------------------------------------------


def _write_if_changed(path: Path, data: bytes) -> None:
    """Write ``data`` unless the file holds it already (its time stamp then stays)."""
    if path.is_file() and path.read_bytes() == data:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def _glue_sources() -> list[Path]:
    return sorted(GLUE_DIR.glob("*.[ch]")) + sorted(BLOCK_GLUE_DIR.glob("*.[ch]"))


def write_block_fmu(
    block: FunctionBlock,
    folder: Path,
    *,
    input_starts: Mapping[str, float] | None = None,
    resources: Mapping[str, Path] | None = None,
    sources: Sequence[Path] = (),
) -> FmuSources:
    """Write the generated sources of ``block``'s FMU into ``folder``.

    Files are rewritten only when their content changes (so that a build is stale
    only then); other files in ``folder`` are removed.

    Parameters
    ----------
    block : FunctionBlock
        The block.
    folder : Path
        Output folder (under ``build/``).
    input_starts : mapping, optional
        Start value of each input (SI; default 0), a point where the block evaluates
        validly at its default parameters.
    resources : mapping, optional
        File name inside ``resources/`` -> the file to copy there; every table's
        resource must be given.
    sources : sequence of Path
        Hand-written ``.c``/``.h`` files the FMU needs besides the glue (its table
        loaders).

    Returns
    -------
    FmuSources
        The folder and every further source (the block glue and ``sources``).

    Raises
    ------
    InvalidValueError
        A name that is no C identifier, a duplicate name, a missing resource or source,
        or start values where the block fails.
    """
    _variable_names(block)
    u0 = _start_inputs(block, input_starts or {})
    resources = dict(resources or {})
    missing = [t.resource for t in block.tables if t.resource not in resources]
    if missing:
        raise InvalidValueError(f"{block.identifier}.resources", missing, "no file given")
    if any(Path(name).name != name for name in resources):
        raise InvalidValueError(f"{block.identifier}.resources", list(resources), "not names")
    extra = [*(p for p in _glue_sources() if p.parent == BLOCK_GLUE_DIR), *map(Path, sources)]
    for path in [*resources.values(), *extra]:
        if not Path(path).is_file():
            raise InvalidValueError(f"{block.identifier}.sources", str(path), "no such file")
    if any(path.suffix not in {".c", ".h"} for path in extra):
        raise InvalidValueError(f"{block.identifier}.sources", list(map(str, extra)), "not C")
    casadi_c, casadi_h, function = _casadi_source(block)
    generated = {
        f"{block.identifier}_casadi.c": casadi_c,
        f"{block.identifier}_casadi.h": casadi_h,
    }
    c_files = [p.name for p in _glue_sources() if p.suffix == ".c"]
    c_files += [f"{block.identifier}_block.c", f"{block.identifier}_casadi.c"]
    c_files += [p.name for p in extra if p.suffix == ".c" and p.name not in c_files]
    all_names = [p.name for p in _glue_sources()] + [p.name for p in map(Path, sources)]
    all_names += [*generated, f"{block.identifier}_block.c"]
    if len(set(all_names)) != len(all_names):
        raise InvalidValueError(f"{block.identifier}.sources", all_names, "duplicate file names")
    resource_bytes = {name: Path(path).read_bytes() for name, path in sorted(resources.items())}

    def content(guid: str) -> dict[str, bytes]:
        texts = {
            **generated,
            f"{block.identifier}_block.c": _block_source(block, function, u0, guid),
            "modelDescription.xml": _model_description(block, u0, c_files, guid),
        }
        files = {name: text.encode() for name, text in texts.items()}
        files.update({f"resources/{n}": data for n, data in resource_bytes.items()})
        return files

    digest = hashlib.sha256()
    for name, data in sorted(content(_GUID_PLACEHOLDER).items()):
        digest.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"kitecosim:{digest.hexdigest()}")) + "}"
    files = content(guid)
    folder.mkdir(parents=True, exist_ok=True)
    # processes that generate at once (test sessions, workers) write one after the other
    with open(folder.parent / f".{folder.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        for name, data in files.items():
            _write_if_changed(folder / name, data)
        for path in sorted(folder.rglob("*"), reverse=True):  # what an older block left
            relative = path.relative_to(folder).as_posix()
            if path.is_file() and relative not in files:
                path.unlink()
            elif path.is_dir() and not any(path.iterdir()):
                path.rmdir()
    return FmuSources(block.identifier, folder, tuple(extra))

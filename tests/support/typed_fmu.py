"""Build ``typed_fmu.c`` into FMI 2.0 co-simulation FMUs with variables of every FMI 2 type.

The variable table :data:`VARIABLES` is the one description of the FMU: :func:`build`
writes from it both the modelDescription and the C header ``typed_fmu_vars.h`` (value
references ``VR_*``, start values ``START_*``, the ``Level`` enumeration, variable names),
compiles ``typed_fmu.c`` with the system's C compiler against fmpy's FMI 2 headers and
packs ``<name>.fmu``. Inputs, a parameter and outputs of each type: Real, Integer,
Boolean, String and Enumeration (``Level``: off = 1, low = 2, high = 3); a calculated
parameter ``gain2`` and a constant ``answer`` that no master may set; ``counter``,
``t_from``, ``h_seen`` and ``t_seen`` that show the steps the FMU was given. What each
output is, exactly, is in ``typed_fmu.c``'s header comment.

Variants (``build`` flags):

- ``init_mode_only=True``: ``fmi2SetupExperiment`` forgets every value set before it:
  each parameter and input goes back to its start value (as an OSP crane model does). A
  master that sets parameters right after ``fmi2Instantiate`` silently runs with the
  defaults; one that sets them after ``fmi2SetupExperiment`` (as fmpy and libcosim do) or
  in initialisation mode gets them.
- ``variable_step=False``: declares ``canHandleVariableCommunicationStepSize="false"`` and
  refuses (``fmi2Error``, with a log line) a doStep whose step differs from its first one
  by more than 1e-12 relative. A step from integer-nanosecond times, ``h_k = t_{k+1} -
  t_k``, differs from ``step`` by a few ulps (about 1e-16 relative) and is accepted; a
  halved step is refused.

:func:`write_fmi1_fmu` writes an FMI 1.0 co-simulation FMU's modelDescription in a zip
without a binary: enough for a master to see the version and refuse it.

Built at test time, never committed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy

SOURCE = Path(__file__).resolve().parent / "typed_fmu.c"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
GUID = "{0c7e3a52-8d14-4b6f-a1e9-13000000type}"
HEADER = "typed_fmu_vars.h"
#: the Level enumeration, items (name, value); consecutive values (enum_out cycles them)
LEVEL = (("off", 1), ("low", 2), ("high", 3))
#: characters a String input or parameter may hold (the C buffers hold one more)
TEXT_MAX = 127
#: date and time of every member of the archive: a rebuild gives the same bytes
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class Var:
    """One variable of the typed FMU (FMI 2 attributes).

    ``depends``: for an output, the inputs it depends on at the same instant (direct
    feedthrough), written to ``ModelStructure/Outputs``.
    """

    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String or Enumeration
    causality: str
    variability: str
    start: float | int | bool | str | None = None
    initial: str | None = None
    depends: tuple[str, ...] = ()
    description: str = ""


def _output(name: str, vr: int, kind: str, description: str, *depends: str) -> Var:
    """An output computed at initialisation (``initial="calculated"``); Real ones vary
    continuously, the others are discrete."""
    variability = "continuous" if kind == "Real" else "discrete"
    return Var(name, vr, kind, "output", variability, None, "calculated", depends, description)


def _parameter(name: str, vr: int, kind: str, start: float | str, description: str = "") -> Var:
    """A fixed parameter with an exact start value."""
    return Var(name, vr, kind, "parameter", "fixed", start, "exact", (), description)


VARIABLES: tuple[Var, ...] = (
    Var("real_in", 0, "Real", "input", "continuous", 1.5),
    _parameter("gain", 1, "Real", 2.0),
    Var("gain2", 2, "Real", "calculatedParameter", "fixed", None, "calculated", (), "2 * gain"),
    _output("real_out", 3, "Real", "real_in * gain + t_seen", "real_in"),
    _output("t_seen", 4, "Real", "t + h of the last doStep (the start time before one)"),
    _output("t_from", 5, "Real", "t of the last doStep (the start time before one)"),
    _output("h_seen", 6, "Real", "h of the last doStep (0 before one)"),
    Var("int_in", 10, "Integer", "input", "discrete", 5),
    _parameter("int_offset", 11, "Integer", 100),
    _output("int_out", 12, "Integer", "int_in + int_offset + counter", "int_in"),
    _output("counter", 13, "Integer", "doSteps done"),
    _parameter("reject_step", 14, "Integer", -1, "doStep is refused once counter >= it >= 0"),
    Var("answer", 15, "Integer", "local", "constant", 42, "exact"),
    Var("bool_in", 20, "Boolean", "input", "discrete", False),
    _parameter("invert", 21, "Boolean", True),
    _output("bool_out", 22, "Boolean", "bool_in xor invert xor (counter is odd)", "bool_in"),
    Var("enum_in", 30, "Enumeration", "input", "discrete", 1),
    _parameter("enum_param", 31, "Enumeration", 2),
    _output(
        "enum_out", 32, "Enumeration", "1 + (enum_param + enum_in + counter - 2) mod 3", "enum_in"
    ),
    Var("str_in", 40, "String", "input", "discrete", "in"),
    _parameter("label", 41, "String", "label"),
    _output("str_out", 42, "String", "label:str_in:counter", "str_in"),
)
BY_NAME = {v.name: v for v in VARIABLES}
OUTPUTS = tuple(v.name for v in VARIABLES if v.causality == "output")
INPUTS = tuple(v.name for v in VARIABLES if v.causality == "input")
PARAMETERS = tuple(v.name for v in VARIABLES if v.causality == "parameter")


def _c_literal(var: Var) -> str:
    """The start value of ``var`` as a C literal."""
    if var.type == "Boolean":
        return "1" if var.start else "0"
    if var.type == "String":
        return json.dumps(var.start)  # ASCII, quotes and backslashes escaped as C wants
    if var.type == "Real":
        return repr(float(var.start))
    return str(int(var.start))


def header_text() -> str:
    """``typed_fmu_vars.h``: the facts of :data:`VARIABLES` that the C code needs."""
    lines = [
        "/* generated by tests/support/typed_fmu.py from its VARIABLES table */",
        "#ifndef TYPED_FMU_VARS_H",
        "#define TYPED_FMU_VARS_H",
        f'#define TYPED_GUID "{GUID}"',
        f"#define TEXT_MAX {TEXT_MAX + 1}",
        f"#define LEVEL_FIRST {LEVEL[0][1]}",
        f"#define LEVEL_COUNT {len(LEVEL)}",
    ]
    for var in VARIABLES:
        lines.append(f"#define VR_{var.name.upper()} {var.vr}u")
        if var.start is not None:
            lines.append(f"#define START_{var.name.upper()} {_c_literal(var)}")
    lines += ["static const char *typed_name(unsigned vr) {", "    switch (vr) {"]
    lines += [f'    case {v.vr}u: return "{v.name}";' for v in VARIABLES]
    lines += ["    default: return 0;", "    }", "}", "#endif", ""]
    return "\n".join(lines)


def _xml_start(var: Var) -> str:
    if var.start is None:
        return ""
    if var.type == "Boolean":
        return f" start={quoteattr('true' if var.start else 'false')}"
    if var.type == "Real":
        return f" start={quoteattr(repr(float(var.start)))}"
    return f" start={quoteattr(str(var.start))}"


def model_description(name: str, variable_step: bool = True) -> str:
    """The modelDescription.xml of an FMU ``name`` (model identifier) of the table."""
    q = quoteattr
    index = {v.name: i for i, v in enumerate(VARIABLES, start=1)}
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName={q(name)} guid={q(GUID)}',
        '  generationTool="kitecosim tests" variableNamingConvention="flat"'
        ' numberOfEventIndicators="0">',
        f"  <CoSimulation modelIdentifier={q(name)}"
        f' canHandleVariableCommunicationStepSize="{str(variable_step).lower()}"',
        '    canGetAndSetFMUstate="true" canSerializeFMUstate="false"'
        ' canInterpolateInputs="false"/>',
        "  <TypeDefinitions>",
        '    <SimpleType name="Level"><Enumeration>',
        *(f"      <Item name={q(n)} value={q(str(v))}/>" for n, v in LEVEL),
        "    </Enumeration></SimpleType>",
        "  </TypeDefinitions>",
        '  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.125"/>',
        "  <ModelVariables>",
    ]
    for var in VARIABLES:
        attributes = f"name={q(var.name)} valueReference={q(str(var.vr))}"
        attributes += f" causality={q(var.causality)} variability={q(var.variability)}"
        if var.initial is not None:
            attributes += f" initial={q(var.initial)}"
        if var.description:
            attributes += f" description={q(var.description)}"
        declared = ' declaredType="Level"' if var.type == "Enumeration" else ""
        lines.append(
            f"    <ScalarVariable {attributes}><{var.type}{declared}{_xml_start(var)}/>"
            "</ScalarVariable>"
        )
    lines += ["  </ModelVariables>", "  <ModelStructure>", "    <Outputs>"]
    for var in VARIABLES:
        if var.causality == "output":
            depends = " ".join(str(index[d]) for d in var.depends)
            lines.append(f'      <Unknown index="{index[var.name]}" dependencies="{depends}"/>')
    lines += ["    </Outputs>", "    <InitialUnknowns>"]
    for var in VARIABLES:
        if var.initial == "calculated":  # every output and gain2: no dependencies attribute,
            lines.append(f'      <Unknown index="{index[var.name]}"/>')  # depends on all
    lines += ["    </InitialUnknowns>", "  </ModelStructure>", "</fmiModelDescription>", ""]
    return "\n".join(lines)


def write_zip(fmu: Path, members: dict[str, bytes]) -> Path:
    """The archive ``fmu`` of ``members`` (name -> bytes), with fixed dates; returns ``fmu``."""
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for member, data in members.items():
            archive.writestr(zipfile.ZipInfo(member, _ZIP_TIME), data, zipfile.ZIP_DEFLATED)
    return fmu


def build(
    dest: Path,
    name: str = "TypedUnit",
    init_mode_only: bool = False,
    variable_step: bool = True,
) -> Path:
    """Compile and pack ``dest/<name>.fmu``; returns its path.

    Parameters
    ----------
    dest : Path
        Folder for the FMU, its library and generated header.
    name : str
        Model identifier (and file name).
    init_mode_only : bool
        ``fmi2SetupExperiment`` forgets the values set before it (``-DKC_INIT_MODE_ONLY``).
    variable_step : bool
        False: ``canHandleVariableCommunicationStepSize="false"`` and a step differing from
        the first is refused (``-DKC_FIXED_STEP``).
    """
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler")
    dest = Path(dest)
    include = dest / f"{name}_include"
    include.mkdir(parents=True, exist_ok=True)
    (include / HEADER).write_text(header_text())
    library = dest / f"{name}.so"
    command = [compiler, "-std=c11", "-O2", "-fPIC", "-shared", "-fvisibility=hidden"]
    command += ["-ffp-contract=off", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
    command += [f"-I{FMI_HEADERS}", f"-I{include}"]
    if init_mode_only:
        command.append("-DKC_INIT_MODE_ONLY")
    if not variable_step:
        command.append("-DKC_FIXED_STEP")
    command += [str(SOURCE), "-o", str(library), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr}")
    return write_zip(
        dest / f"{name}.fmu",
        {
            "modelDescription.xml": model_description(name, variable_step).encode(),
            f"binaries/linux64/{name}.so": library.read_bytes(),
        },
    )


_FMI1_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="1.0" modelName="{name}" modelIdentifier="{name}"
  guid="{{5d2f0b7a-64c1-4c8e-9a3b-13000000fmi1}}" generationTool="kitecosim tests"
  numberOfContinuousStates="0" numberOfEventIndicators="0">
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous">
      <Real start="0"/>
    </ScalarVariable>
  </ModelVariables>
  <Implementation>
    <CoSimulation_StandAlone>
      <Capabilities canHandleVariableCommunicationStepSize="true"/>
    </CoSimulation_StandAlone>
  </Implementation>
</fmiModelDescription>
"""


def write_fmi1_fmu(dest: Path, name: str = "LegacyUnit") -> Path:
    """``dest/<name>.fmu``: an FMI 1.0 co-simulation modelDescription (one Real output
    ``y``) and no binary; returns its path."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    xml = _FMI1_XML.format(name=name).encode()
    return write_zip(dest / f"{name}.fmu", {"modelDescription.xml": xml})

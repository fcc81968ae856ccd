"""Pack one FMU archive reproducibly (fixed timestamps and order), called by CMake.

Layout: modelDescription.xml, binaries/linux64/<id>.so, resources/..., sources/
(every .c and .h of models/common -- the glue's kc_*.c and kc_glue.h, kc_model.h --
of the unit's folder and the ``--extra-source`` files (a block FMU's glue and table
loaders), flat, so that ``fmpy compile`` can rebuild the binary from the archive
alone; <SourceFiles> of the modelDescription lists the .c files).

``--fmi3`` packs the unit's FMI 3.0 build instead: its modelDescription.xml is
generated from the unit's FMI 2.0 one (:func:`fmi3_model_description`: the variables,
units, starts, ranges and dependencies are written once, in the FMI 2.0 file), and
sources/ holds the files CMake compiled (``--source``, the version-neutral core, the
FMI 3.0 layer models/common/fmi3/kc3_api.c and the unit's files) with the
sources/buildDescription.xml that FMI 3.0 reads them from.
"""

from __future__ import annotations

import argparse
import platform
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from pathlib import Path

FIXED_DATE = (2020, 1, 1, 0, 0, 0)
#: the binaries/ folder of this machine: FMI 2.0's platform name, FMI 3.0's platform tuple
BINARIES_2 = "binaries/linux64"
BINARIES_3 = f"binaries/{platform.machine()}-linux"


def _add(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=FIXED_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, data)


def _unique_sources(files: Sequence[Path], where: str) -> list[Path]:
    """``files`` sorted by name; exits naming any name that occurs twice."""
    sources = sorted(files, key=lambda p: p.name)
    names = [p.name for p in sources]
    if len(set(names)) != len(names):
        duplicates = sorted({n for n in names if names.count(n) > 1})
        sys.exit(f"package_fmu: duplicate source file names {duplicates} in {where}")
    return sources


def _write_archive(
    identifier: str,
    binary: Path,
    model_dir: Path,
    out: Path,
    model_description: bytes,
    sources: Sequence[Path],
    generated: dict[str, bytes],
    binaries: str = BINARIES_2,
) -> None:
    """The archive: ``model_description``, the binary (in ``binaries``), the unit's
    resources/, the ``sources`` under sources/ and the ``generated`` files (archive
    name -> bytes)."""
    resources = sorted(p for p in (model_dir / "resources").rglob("*") if p.is_file())
    library = binary.read_bytes()
    if not library:
        sys.exit(f"package_fmu: {binary} is empty (still being linked by another build?)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w") as archive:
        _add(archive, "modelDescription.xml", model_description)
        _add(archive, f"{binaries}/{identifier}.so", library, executable=True)
        dir_info = zipfile.ZipInfo("resources/", date_time=FIXED_DATE)
        dir_info.external_attr = (0o40755 << 16) | 0x10
        archive.writestr(dir_info, b"")
        for path in resources:
            rel = path.relative_to(model_dir / "resources").as_posix()
            _add(archive, f"resources/{rel}", path.read_bytes())
        for path in sources:
            _add(archive, f"sources/{path.name}", path.read_bytes())
        for name in sorted(generated):
            _add(archive, name, generated[name])
    tmp.replace(out)


def package(
    identifier: str,
    binary: Path,
    model_dir: Path,
    common_dir: Path,
    out: Path,
    extra_sources: Sequence[Path] = (),
) -> None:
    """Write ``out`` from the built binary, the unit's folder and further sources."""
    sources = _unique_sources(
        [p for p in common_dir.iterdir() if p.suffix in {".c", ".h"}]
        + [p for p in model_dir.iterdir() if p.suffix in {".c", ".h"}]
        + list(extra_sources),
        f"{model_dir}, {common_dir} and the extra sources",
    )
    description = (model_dir / "modelDescription.xml").read_bytes()
    _write_archive(identifier, binary, model_dir, out, description, sources, {})


# ---- FMI 3.0 ------------------------------------------------------------------

#: FMI 2.0 <CoSimulation> attribute -> its FMI 3.0 name (None: no FMI 3.0 counterpart:
#: memory management callbacks and input derivatives are gone from FMI 3.0)
_CO_SIMULATION = {
    "modelIdentifier": "modelIdentifier",
    "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
    "providesDirectionalDerivative": "providesDirectionalDerivatives",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
    "canNotUseMemoryManagementFunctions": None,
    "canInterpolateInputs": None,
    "canRunAsynchronuously": None,
}
#: what the FMI 3.0 layer (models/common/fmi3/kc3_api.c) declares beside them
_CO_SIMULATION_3 = {
    "providesIntermediateUpdate": "false",
    "mightReturnEarlyFromDoStep": "false",
    "hasEventMode": "false",
    "providesEvaluateDiscreteStates": "false",
}
_ROOT = (
    "modelName",
    "description",
    "author",
    "version",
    "copyright",
    "license",
    "generationTool",
    "generationDateAndTime",
    "variableNamingConvention",
)
#: FMI 2.0 type element -> FMI 3.0 variable element and type definition element
_TYPES = {
    "Real": ("Float64", "Float64Type"),
    "Integer": ("Int32", "Int32Type"),
    "Boolean": ("Boolean", "BooleanType"),
    "String": ("String", "StringType"),
    "Enumeration": ("Enumeration", "EnumerationType"),
}
_VARIABLE = ("name", "valueReference", "description", "causality", "variability", "initial")
_UNKNOWNS = {
    "Outputs": "Output",
    "Derivatives": "ContinuousStateDerivative",
    "InitialUnknowns": "InitialUnknown",
}


def _fail(source: Path, message: str) -> None:
    sys.exit(f"package_fmu --fmi3: {source}: {message}")


def _annotations(element: ET.Element) -> ET.Element:
    """FMI 2.0 <Annotations>/<VendorAnnotations> of <Tool name> as FMI 3.0
    <Annotations> of <Annotation type>, their content as it is."""
    annotations = ET.Element("Annotations")
    for tool in element:
        annotation = ET.SubElement(annotations, "Annotation", type=tool.get("name", ""))
        annotation.text = tool.text
        annotation.extend(list(tool))
    return annotations


def _variable(source: Path, scalar: ET.Element) -> ET.Element:
    """One FMI 2.0 <ScalarVariable> as its FMI 3.0 variable element."""
    name = scalar.get("name")
    kinds = [child for child in scalar if child.tag in _TYPES]
    if len(kinds) != 1:
        _fail(source, f"variable {name} has no single type element")
    (kind,) = kinds
    attributes = {key: scalar.get(key) for key in _VARIABLE if scalar.get(key) is not None}
    unknown = set(scalar.attrib) - set(_VARIABLE)
    if unknown:
        _fail(source, f"variable {name}: attributes {sorted(unknown)} have no FMI 3.0 mapping")
    typed = dict(kind.attrib)
    start = typed.pop("start", None) if kind.tag == "String" else None
    if "derivative" in typed:  # an index of ModelVariables in FMI 2.0, a value reference in 3.0
        _fail(source, f"variable {name}: derivative attributes are not converted")
    variable = ET.Element(_TYPES[kind.tag][0], {**attributes, **typed})
    for child in scalar:
        if child.tag == "Annotations":
            variable.append(_annotations(child))
        elif child is not kind:
            _fail(source, f"variable {name}: element <{child.tag}> has no FMI 3.0 mapping")
    if start is not None:
        ET.SubElement(variable, "Start", value=start)
    return variable


def _type_definition(source: Path, simple: ET.Element) -> ET.Element:
    """One FMI 2.0 <SimpleType> as its FMI 3.0 <...Type>."""
    kinds = [child for child in simple if child.tag in _TYPES]
    if len(kinds) != 1:
        _fail(source, f"type {simple.get('name')} has no single type element")
    (kind,) = kinds
    definition = ET.Element(_TYPES[kind.tag][1], {**simple.attrib, **kind.attrib})
    definition.extend(list(kind))  # an enumeration's <Item name value description>
    return definition


def fmi3_model_description(source: Path, independent_description: str = "simulation time") -> bytes:
    """The FMI 3.0 modelDescription.xml of a unit, from its FMI 2.0 one.

    The FMI 2.0 guid becomes the instantiationToken, Real/Integer/Boolean/String/
    Enumeration variables become Float64/Int32/Boolean/String/Enumeration (a String's
    start its <Start value>), <Tool> annotations <Annotation type>, and the
    ModelStructure's 1-based indices value references.  FMI 3.0 requires one
    independent variable: ``time`` (Float64) gets the value reference n, the first the
    variables 0..n-1 leave free, which the FMI 3.0 layer answers with the time.

    Parameters
    ----------
    source : Path
        The FMI 2.0 modelDescription.xml.
    independent_description : str
        The description of the time variable.

    Returns
    -------
    bytes
        The FMI 3.0 modelDescription.xml, UTF-8.
    """
    root = ET.parse(source).getroot()
    if root.get("fmiVersion") != "2.0":
        _fail(source, f"fmiVersion is {root.get('fmiVersion')!r}, expected '2.0'")
    out = ET.Element("fmiModelDescription", fmiVersion="3.0")
    for key in _ROOT:
        if key == "description":
            out.set("instantiationToken", root.get("guid", ""))
        if root.get(key) is not None:
            out.set(key, root.get(key, ""))
    co_simulation = root.find("CoSimulation")
    if co_simulation is None or root.find("ModelExchange") is not None:
        _fail(source, "not a co-simulation-only FMU")
    cs = ET.SubElement(out, "CoSimulation")
    for key, value in co_simulation.attrib.items():
        if key not in _CO_SIMULATION:
            _fail(source, f"<CoSimulation {key}> has no FMI 3.0 mapping")
        if _CO_SIMULATION[key] is not None:
            cs.set(_CO_SIMULATION[key], value)
    for key, value in _CO_SIMULATION_3.items():
        cs.set(key, value)
    scalars = root.findall("ModelVariables/ScalarVariable")
    references = [int(v.get("valueReference", "-1")) for v in scalars]
    if references != list(range(len(scalars))):
        _fail(source, "value references are not 0..n-1 in ModelVariables order")
    if "time" in {v.get("name") for v in scalars}:
        _fail(source, "a variable is named time, the name of the independent variable")
    units = root.find("UnitDefinitions")
    for tag in ("UnitDefinitions", "TypeDefinitions", "LogCategories", "DefaultExperiment"):
        element = root.find(tag)
        if element is None:
            continue
        if tag == "TypeDefinitions":
            converted = ET.SubElement(out, tag)
            converted.extend(_type_definition(source, simple) for simple in element)
        else:
            out.append(element)
    variables = ET.SubElement(out, "ModelVariables")
    time = ET.SubElement(
        variables,
        "Float64",
        name="time",
        valueReference=str(len(scalars)),
        causality="independent",
        variability="continuous",
        description=independent_description,
    )
    if units is not None and any(u.get("name") == "s" for u in units):
        time.set("unit", "s")
    variables.extend(_variable(source, scalar) for scalar in scalars)
    structure = ET.SubElement(out, "ModelStructure")
    model_structure = root.find("ModelStructure")
    for group in [] if model_structure is None else list(model_structure):
        if group.tag not in _UNKNOWNS:
            _fail(source, f"<ModelStructure><{group.tag}> has no FMI 3.0 mapping")
        for unknown in group:
            attributes = {"valueReference": str(int(unknown.get("index", "0")) - 1)}
            dependencies = unknown.get("dependencies")
            if dependencies is not None:
                attributes["dependencies"] = " ".join(str(int(i) - 1) for i in dependencies.split())
            if unknown.get("dependenciesKind") is not None:
                attributes["dependenciesKind"] = unknown.get("dependenciesKind", "")
            ET.SubElement(structure, _UNKNOWNS[group.tag], attributes)
    for tag in ("VendorAnnotations",):
        element = root.find(tag)
        if element is not None:
            out.append(_annotations(element))
    ET.indent(out)
    return ET.tostring(out, encoding="UTF-8", xml_declaration=True) + b"\n"


def fmi3_build_description(identifier: str, sources: Sequence[Path]) -> bytes:
    """sources/buildDescription.xml (FMI 3.0): the .c files of ``sources``, in C11."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    files = ET.SubElement(configuration, "SourceFileSet", language="C11")
    for path in sources:
        if path.suffix == ".c":
            ET.SubElement(files, "SourceFile", name=path.name)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def package_fmi3(
    identifier: str, binary: Path, model_dir: Path, out: Path, sources: Sequence[Path]
) -> None:
    """Write the FMI 3.0 ``out`` from the built binary, the unit's folder (its FMI 2.0
    modelDescription.xml, resources/) and the ``sources`` compiled into the binary
    (with their headers)."""
    files = _unique_sources(list(sources), f"the sources of {identifier}")
    description = fmi3_model_description(model_dir / "modelDescription.xml")
    generated = {"sources/buildDescription.xml": fmi3_build_description(identifier, files)}
    _write_archive(identifier, binary, model_dir, out, description, files, generated, BINARIES_3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--identifier", required=True)
    parser.add_argument("--binary", type=Path, required=True)
    parser.add_argument("--model-dir", type=Path, required=True)
    parser.add_argument("--common-dir", type=Path, help="FMI 2.0: the glue's folder")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument(
        "--extra-source", type=Path, action="append", default=[], help="a further .c/.h file"
    )
    parser.add_argument("--fmi3", action="store_true", help="pack the FMI 3.0 build")
    parser.add_argument(
        "--source", type=Path, action="append", default=[], help="FMI 3.0: a compiled .c/.h"
    )
    args = parser.parse_args()
    if args.fmi3:
        package_fmi3(args.identifier, args.binary, args.model_dir, args.out, args.source)
    elif args.common_dir is None:
        parser.error("--common-dir is required without --fmi3")
    else:
        package(
            args.identifier,
            args.binary,
            args.model_dir,
            args.common_dir,
            args.out,
            args.extra_source,
        )


if __name__ == "__main__":
    main()

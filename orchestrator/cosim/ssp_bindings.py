"""SSP 1.0 ParameterBindings as the reader (:mod:`orchestrator.cosim.ssp`) reads them: the
values of a component's or a system's ``ssd:ParameterBinding`` elements, inline
(``ssd:ParameterValues``) or from a file (an ``.ssv`` beside the ``.ssd``, or inside the
component's FMU with ``sourceBase="component"``), each name with the binding's ``prefix``
and through its ``ssd:ParameterMapping`` (inline or an ``.ssm``: renamed, its value
transformed). Which variable a name binds, and which binding wins, is the reader's.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass
from pathlib import Path

from orchestrator.cosim.ssp_transforms import (
    LinearTransformation,
    MappingTransformation,
    Step,
    read_transformation,
)
from orchestrator.cosim.ssp_xml import (
    NAMESPACES,
    SSM_NS,
    SSV_NS,
    finite_number,
    parse_xml,
    resolve_source,
)
from orchestrator.cosim.units import XML_BOOLEANS
from orchestrator.errors import ScenarioError

#: the MIME types of a binding's parameter set and of its mapping (SSP 1.0)
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
PARAMETER_MAPPING_TYPE = "application/x-ssp-parameter-mapping"


@dataclass
class BoundValue:
    """One bound value, as read: the name it is bound to, where it comes from, its unit."""

    name: str
    value: object
    origin: str
    unit: str | None = None


class BindingReader:
    """Reads the bindings of the elements of one system; ``files`` collects every file
    read (the ``.ssv`` and ``.ssm`` files, an FMU read for a set inside it)."""

    def __init__(self, files: list[Path]) -> None:
        self.files = files

    def bindings(
        self, path: Path, element: ET.Element, where: str, fmu: Path | None
    ) -> list[BoundValue]:
        """The values of an element's ParameterBindings in order, names with their
        ``prefix`` and after their ``ParameterMapping`` (``fmu``: the component's FMU,
        the base of ``sourceBase="component"``)."""
        found: list[BoundValue] = []
        bindings = element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NAMESPACES)
        for i, binding in enumerate(bindings):
            label = f"{where}/ParameterBinding[{i}]"
            kind = binding.get("type", PARAMETER_SET_TYPE)
            if kind != PARAMETER_SET_TYPE:
                raise ScenarioError(
                    str(path), label, f"type {kind!r}: only {PARAMETER_SET_TYPE} is supported"
                )
            inline = binding.find("ssd:ParameterValues", NAMESPACES)
            source = binding.get("source")
            if inline is not None and source:
                raise ScenarioError(str(path), label, "has both 'source' and ParameterValues")
            if inline is not None:
                values_file, parameter_set = path, inline.find("ssv:ParameterSet", NAMESPACES)
                if parameter_set is None:
                    raise ScenarioError(str(path), label, "no ssv:ParameterSet")
            elif source:
                values_file, parameter_set = self.load(
                    path, binding, label, fmu, f"{{{SSV_NS}}}ParameterSet"
                )
            else:
                raise ScenarioError(str(path), label, "needs 'source' or ParameterValues")
            prefix = binding.get("prefix", "")
            mapping = self.mapping(path, binding, label, fmu)
            origin = f"{path.name} {label}" + (
                f" ({values_file.name})" if values_file != path else ""
            )
            for name, value, unit in parameters(values_file, label, parameter_set):
                name = prefix + name
                for target, transformation in mapping.get(name, [(name, None)]):
                    if transformation is not None:
                        value_where = f"{label}/ParameterMapping {name} -> {target}"
                        mapped = transform_value(path, value_where, transformation, value)
                    else:
                        mapped = value
                    found.append(BoundValue(target, mapped, origin, unit))
        return found

    def load(
        self, path: Path, element: ET.Element, where: str, fmu: Path | None, tag: str
    ) -> tuple[Path, ET.Element]:
        """The root of the file an element's ``source`` names (``sourceBase`` SSD: beside
        the .ssd; component: inside the component's FMU), which must be a ``tag``."""
        source = element.get("source", "")
        base = element.get("sourceBase", "SSD")
        if base not in ("SSD", "component"):
            raise ScenarioError(str(path), where, f"sourceBase {base!r}: not SSD or component")
        if base == "component":
            if fmu is None:
                raise ScenarioError(
                    str(path), where, "sourceBase 'component' needs an FMU component"
                )
            if "://" in source:
                raise ScenarioError(str(path), where, f"source {source!r} is not inside the FMU")
            self.files.append(fmu)
            label = Path(f"{fmu}!/{source}")
            try:
                with zipfile.ZipFile(fmu) as zipped:
                    root = ET.fromstring(zipped.read(source.lstrip("/")))
            except (OSError, KeyError, zipfile.BadZipFile) as exc:
                raise ScenarioError(str(path), where, f"cannot read {label}: {exc}") from exc
            except ET.ParseError as exc:
                raise ScenarioError(str(label), "", f"not valid XML: {exc}") from exc
            file = label
        else:
            file = resolve_source(path, source, where)
            if not file.is_file():
                raise ScenarioError(str(path), where, f"no such parameter file: {file}")
            self.files.append(file)
            root = parse_xml(file)
        if root.tag != tag:
            raise ScenarioError(
                str(file),
                where,
                f"not an SSP 1.0 {tag.rpartition('}')[2]} (the root is "
                f"{root.tag.rpartition('}')[2]})",
            )
        return file, root

    def mapping(
        self, path: Path, binding: ET.Element, where: str, fmu: Path | None
    ) -> dict[str, list[tuple[str, Step | None]]]:
        """A binding's ParameterMapping: source name -> [(target name, transformation)]."""
        element = binding.find("ssd:ParameterMapping", NAMESPACES)
        if element is None:
            return {}
        label = f"{where}/ParameterMapping"
        kind = element.get("type", PARAMETER_MAPPING_TYPE)
        if kind != PARAMETER_MAPPING_TYPE:
            raise ScenarioError(
                str(path), label, f"type {kind!r}: only {PARAMETER_MAPPING_TYPE} is supported"
            )
        if element.get("source"):
            file, mapping = self.load(path, element, label, fmu, f"{{{SSM_NS}}}ParameterMapping")
        else:
            file, mapping = path, element.find("ssm:ParameterMapping", NAMESPACES)  # type: ignore[assignment]
            if mapping is None:
                raise ScenarioError(str(path), label, "needs 'source' or an ssm:ParameterMapping")
        entries: dict[str, list[tuple[str, Step | None]]] = {}
        for i, entry in enumerate(mapping.findall("ssm:MappingEntry", NAMESPACES)):
            entry_where = f"{label}/MappingEntry[{i}]"
            source, target = entry.get("source"), entry.get("target")
            if not source or not target:
                raise ScenarioError(str(file), entry_where, "needs 'source' and 'target'")
            transformation = read_transformation(file, entry, entry_where)
            entries.setdefault(source, []).append((target, transformation))
        return entries


def transform_value(path: Path, where: str, step: Step, value: object) -> object:
    """A bound value through a mapping entry's transformation."""
    if isinstance(step, LinearTransformation):
        if not isinstance(value, float):
            raise ScenarioError(
                str(path), where, f"a LinearTransformation of {value!r}: not a Real"
            )
        return step.apply(value)
    assert isinstance(step, MappingTransformation)
    expected = {"Boolean": bool, "Integer": int, "Enumeration": str}[step.kind]
    if type(value) is not expected:
        raise ScenarioError(
            str(path), where, f"a {step.kind}MappingTransformation of {value!r}: not a {step.kind}"
        )
    return step.apply(value)


def parameters(
    path: Path, where: str, parameter_set: ET.Element
) -> list[tuple[str, object, str | None]]:
    """(name, value, unit) of every ``ssv:Parameter`` of a parameter set, in order."""
    found = []
    for parameter in parameter_set.findall("ssv:Parameters/ssv:Parameter", NAMESPACES):
        name = parameter.get("name")
        if not name:
            raise ScenarioError(str(path), where, "a Parameter needs 'name'")
        found.append((name, *parameter_value(path, f"{where} {name}", parameter)))
    return found


def parameter_value(path: Path, where: str, parameter: ET.Element) -> tuple[object, str | None]:
    """(value, unit) of one ``ssv:Parameter``: a Real (with its unit, if it says), Integer,
    Boolean, String, Enumeration (its item's name) or Binary (bytes)."""
    for typed in parameter:
        kind = typed.tag.rpartition("}")[2]
        if typed.tag.partition("}")[0] != "{" + SSV_NS:
            continue  # annotations and other namespaces
        text = typed.get("value")
        if text is None:
            raise ScenarioError(str(path), where, f"ssv:{kind} needs 'value'")
        if kind == "Real":
            return finite_number(path, f"{where} value", text), typed.get("unit")
        if kind == "Integer":
            try:
                return int(text), None
            except ValueError:
                raise ScenarioError(str(path), where, f"not an integer: {text!r}") from None
        if kind == "Boolean":
            if text.strip() not in XML_BOOLEANS:
                raise ScenarioError(str(path), where, f"not a boolean: {text!r}")
            return XML_BOOLEANS[text.strip()], None
        if kind in ("String", "Enumeration"):
            return text, None
        if kind == "Binary":  # bytes: bound to a Binary variable only
            try:
                return bytes.fromhex(text), None
            except ValueError:
                raise ScenarioError(str(path), where, f"not hexadecimal: {text!r}") from None
        raise ScenarioError(str(path), where, f"ssv:{kind} values are not supported")
    raise ScenarioError(str(path), where, "no value (ssv:Real, Integer, Boolean, String, ...)")


__all__ = [
    "PARAMETER_MAPPING_TYPE",
    "PARAMETER_SET_TYPE",
    "BindingReader",
    "BoundValue",
    "parameter_value",
    "parameters",
    "transform_value",
]

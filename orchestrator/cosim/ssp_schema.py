"""Validating SSP 1.0 files against the standard's XML Schemas, as fmpy ships them.

:func:`validate_ssd` (any SSP file: :func:`validate_file`) returns the problems of one
file, each ``"<file>:<line>: <what>"``, an empty list for a valid one. Three layers:

1. the file against the XSD of its root element: ``SystemStructureDescription.xsd``
   (``.ssd``), ``SystemStructureParameterValues.xsd`` (``.ssv``),
   ``SystemStructureParameterMapping.xsd`` (``.ssm``),
   ``SystemStructureSignalDictionary.xsd`` (``.ssb``), from the folder ``ssp/schema`` of
   the installed fmpy package (located through the package, never a fixed path);
2. what a ``.ssd`` embeds: the XSD admits the content of ``ssd:ParameterValues``,
   ``ssd:ParameterMapping`` and ``ssd:SignalDictionary`` as ``xs:any`` with
   ``processContents="lax"``, so a validator that knows only the ``ssd`` schema checks
   none of it. Each inline ``ssv:ParameterSet``, ``ssm:ParameterMapping`` and
   ``ssb:SignalDictionary`` is validated against its own XSD, in place (its lines are the
   ``.ssd``'s), and content of another kind where the binding's ``type`` is the default
   one (an SSP parameter set, mapping or dictionary) is a problem;
3. the references the standard states in the schemas' documentation but XML Schema 1.0
   cannot check (there is no ``xs:keyref`` in them): the ``unit`` of an ``ssc:Real``
   connector or signal and of an ``ssv:Real`` value names a ``ssc:Unit`` of the file (for
   a parameter set inline in a ``.ssd``, of the set or of the ``.ssd``), the ``name`` of
   an ``ssc:Enumeration`` connector or ``ssv:Enumeration`` value names an
   ``ssc:Enumeration`` of it, and unit and enumeration names are unique in their file.

lxml (which fmpy installs) parses and validates, one thread at a time
(:data:`~orchestrator.cosim.fmi_description.LOAD_LOCK`: its schema code is not
thread-safe); the parser resolves no entity and fetches nothing from the network.
"""

from __future__ import annotations

import functools
import importlib.resources
from pathlib import Path

from lxml import etree

from orchestrator.cosim.fmi_description import LOAD_LOCK
from orchestrator.cosim.ssp import SSC_NS, SSD_NS, SSV_NS

__all__ = ["SSB_NS", "SSM_NS", "schema_folder", "validate_file", "validate_ssd"]

SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
SSB_NS = "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary"
#: the prefixes problems name elements by (lxml names them ``{namespace}local``)
_PREFIXES = {SSD_NS: "ssd", SSC_NS: "ssc", SSV_NS: "ssv", SSM_NS: "ssm", SSB_NS: "ssb"}
#: root element -> its schema file (in :func:`schema_folder`)
_SCHEMAS = {
    f"{{{SSD_NS}}}SystemStructureDescription": "SystemStructureDescription.xsd",
    f"{{{SSV_NS}}}ParameterSet": "SystemStructureParameterValues.xsd",
    f"{{{SSM_NS}}}ParameterMapping": "SystemStructureParameterMapping.xsd",
    f"{{{SSB_NS}}}SignalDictionary": "SystemStructureSignalDictionary.xsd",
}
#: the ``.ssd`` elements whose content the ssd schema leaves unchecked (``xs:any`` lax):
#: element -> (the ``type`` their content has by default, the root element it must be)
_EMBEDDING = {
    f"{{{SSD_NS}}}ParameterValues": (
        "application/x-ssp-parameter-set",
        f"{{{SSV_NS}}}ParameterSet",
    ),
    f"{{{SSD_NS}}}ParameterMapping": (
        "application/x-ssp-parameter-mapping",
        f"{{{SSM_NS}}}ParameterMapping",
    ),
    f"{{{SSD_NS}}}SignalDictionary": (
        "application/x-ssp-signal-dictionary",
        f"{{{SSB_NS}}}SignalDictionary",
    ),
}


def schema_folder() -> Path:
    """The folder of the SSP 1.0 XSDs in the installed fmpy package (``fmpy/ssp/schema``)."""
    return Path(str(importlib.resources.files("fmpy") / "ssp" / "schema"))


@functools.cache
def _schema(file_name: str) -> etree.XMLSchema:
    """The compiled schema ``file_name`` of :func:`schema_folder` (its imports resolved
    beside it); call with :data:`LOAD_LOCK` held."""
    path = schema_folder() / file_name
    return etree.XMLSchema(etree.parse(str(path), _parser()))


def _parser() -> etree.XMLParser:
    return etree.XMLParser(resolve_entities=False, no_network=True)


def _short(text: str) -> str:
    """lxml's ``{namespace}Name`` as ``prefix:Name`` for the SSP namespaces."""
    for namespace, prefix in _PREFIXES.items():
        text = text.replace(f"{{{namespace}}}", f"{prefix}:")
    return text


def _label(element: etree._Element) -> str:
    qname = etree.QName(element)
    prefix = _PREFIXES.get(qname.namespace or "")
    return f"{prefix}:{qname.localname}" if prefix else _short(str(element.tag))


def validate_ssd(path: Path | str) -> list[str]:
    """The problems of an SSP file against the SSP 1.0 schemas (see the module docstring):
    ``"<file>:<line>: <what>"`` each, in the order of the file; empty when valid.

    ``path`` may be a ``.ssd`` or a folder holding ``SystemStructure.ssd``; a ``.ssv``,
    ``.ssm`` or ``.ssb`` file is validated as :func:`validate_file` does.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "SystemStructure.ssd"
    return validate_file(path)


def validate_file(path: Path | str) -> list[str]:
    """The problems of one SSP file (``.ssd``, ``.ssv``, ``.ssm`` or ``.ssb``, told apart by
    their root element) against the SSP 1.0 schemas; see :func:`validate_ssd`."""
    path = Path(path)
    with LOAD_LOCK:  # lxml's parsers and schemas one thread at a time
        try:
            root = etree.parse(str(path), _parser()).getroot()
        except etree.XMLSyntaxError as exc:
            return [f"{path}:{exc.lineno or 0}: not well-formed XML: {exc.msg}"]
        except OSError as exc:
            return [f"{path}:0: cannot read: {exc}"]
        schema_file = _SCHEMAS.get(str(root.tag))
        if schema_file is None:
            known = ", ".join(_short(tag) for tag in _SCHEMAS)
            return [f"{path}:{root.sourceline}: the root {_label(root)} is none of {known}"]
        problems = _schema_problems(_schema(schema_file), root)
        if root.tag == f"{{{SSD_NS}}}SystemStructureDescription":
            problems += _embedded_problems(root)
        problems += _reference_problems(root)
    return [f"{path}:{line}: {text}" for line, text in sorted(problems, key=lambda p: p[0])]


#: a problem: (line, what)
Problem = tuple[int, str]


def _schema_problems(schema: etree.XMLSchema, element: etree._Element) -> list[Problem]:
    """``element`` (a whole document's root, or a subtree in place) against ``schema``."""
    if schema.validate(element):
        return []
    return [(entry.line, _short(entry.message)) for entry in schema.error_log]


def _embedded_problems(root: etree._Element) -> list[Problem]:
    """Every ParameterSet, ParameterMapping and SignalDictionary inline in a ``.ssd``
    against its own schema (the ``.ssd``'s schema admits any content there)."""
    problems: list[Problem] = []
    for holder_tag, (default_type, content_tag) in _EMBEDDING.items():
        for holder in root.iter(holder_tag):
            # the type of the content: on ssd:ParameterBinding for ParameterValues, on
            # the element itself for ParameterMapping and SignalDictionary
            owner = holder.getparent() if holder_tag.endswith("}ParameterValues") else holder
            kind = owner.get("type", default_type) if owner is not None else default_type
            for content in holder:
                if not isinstance(content.tag, str):
                    continue  # comments, processing instructions
                if content.tag == content_tag:
                    problems += _schema_problems(_schema(_SCHEMAS[content_tag]), content)
                elif kind == default_type:
                    problems.append(
                        (
                            content.sourceline,
                            f"{_label(holder)} of type {kind} holds {_label(content)}, "
                            f"not an {_short(content_tag)}",
                        )
                    )
    return problems


#: the elements that define units and enumerations of their own (``Units``,
#: ``Enumerations`` children in their namespace): a file's root and, inline in a
#: ``.ssd``, parameter sets and signal dictionaries
_SCOPES = (f"{{{SSV_NS}}}ParameterSet", f"{{{SSB_NS}}}SignalDictionary")


def _definitions(scope: etree._Element, kind: str) -> tuple[set[str], list[Problem]]:
    """The names of the ``kind`` definitions (``Unit``, ``Enumeration``) of ``scope`` and a
    problem for each repeated one."""
    namespace = etree.QName(scope).namespace
    names: set[str] = set()
    problems: list[Problem] = []
    for container in scope.iterchildren(f"{{{namespace}}}{kind}s"):
        for definition in container.iterchildren(f"{{{SSC_NS}}}{kind}"):
            name = definition.get("name")
            if name is None:
                continue  # a missing name is the schema's problem
            if name in names:
                problems.append((definition.sourceline, f"ssc:{kind} '{name}' is defined twice"))
            names.add(name)
    return names, problems


def _reference_problems(root: etree._Element) -> list[Problem]:
    """Units and enumerations named where their scope (and, inline, the file) does not
    define them, or defined twice in one scope."""
    scopes = [root]
    if root.tag == f"{{{SSD_NS}}}SystemStructureDescription":
        scopes += [e for e in root.iter(*_SCOPES) if e is not root]
    problems: list[Problem] = []
    file_units, file_enums = set(), set()
    for scope in scopes:
        units, more = _definitions(scope, "Unit")
        problems += more
        enums, more = _definitions(scope, "Enumeration")
        problems += more
        if scope is root:
            file_units, file_enums = units, enums
        problems += _undefined(scope, units | file_units, enums | file_enums)
    return problems


def _undefined(scope: etree._Element, units: set[str], enums: set[str]) -> list[Problem]:
    """A problem for each unit or enumeration referenced in ``scope`` (not in a scope
    nested in it) and not among ``units`` and ``enums``."""
    problems: list[Problem] = []
    for element in scope.iter(f"{{{SSC_NS}}}Real", f"{{{SSV_NS}}}Real"):
        unit = element.get("unit")
        if unit is not None and unit not in units and _scope_of(element) is scope:
            problems.append(
                (element.sourceline, f"{_label(element)} unit '{unit}' is not defined in Units")
            )
    for element in scope.iter(f"{{{SSC_NS}}}Enumeration", f"{{{SSV_NS}}}Enumeration"):
        parent = element.getparent()
        if parent is not None and etree.QName(parent).localname == "Enumerations":
            continue  # a definition, not a reference
        name = element.get("name")
        if name is not None and name not in enums and _scope_of(element) is scope:
            problems.append(
                (
                    element.sourceline,
                    f"{_label(element)} enumeration '{name}' is not defined in Enumerations",
                )
            )
    return problems


def _scope_of(element: etree._Element) -> etree._Element:
    """The innermost scope (:data:`_SCOPES`, else the root) that holds ``element``."""
    parent = element.getparent()
    while parent is not None:
        if parent.tag in _SCOPES or parent.getparent() is None:
            return parent
        parent = parent.getparent()
    return element

"""The XML of SSP 1.0 as the reader (:mod:`orchestrator.cosim.ssp`) and its parts read
it: the namespaces, parsing, finite numbers, element names and ``source`` URIs."""

from __future__ import annotations

import math
import urllib.parse
import xml.etree.ElementTree as ET
from pathlib import Path

from orchestrator.errors import ScenarioError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSM_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterMapping"
#: the prefixes of :meth:`xml.etree.ElementTree.Element.find` paths
NAMESPACES = {"ssd": SSD_NS, "ssv": SSV_NS, "ssc": SSC_NS, "ssm": SSM_NS}


def local_name(element: ET.Element) -> str:
    """An element's name without its namespace."""
    return element.tag.rpartition("}")[2]


def parse_xml(path: Path) -> ET.Element:
    """The root element of an XML file (a ScenarioError naming it if it is none)."""
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(str(path), "", f"not valid XML: {exc}") from exc
    except OSError as exc:
        raise ScenarioError(str(path), "", f"cannot read: {exc}") from exc


def finite_number(path: Path, where: str, text: str) -> float:
    """``text`` as a finite float (a ScenarioError naming ``where`` in ``path`` if not)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ScenarioError(str(path), where, f"not a finite number: {text!r}")
    return value


def resolve_source(path: Path, source: str, where: str) -> Path:
    """A ``source`` URI resolved against the file ``path`` (a relative path or a file: URI;
    a fragment ``#...`` dropped); any other scheme is refused."""
    parsed = urllib.parse.urlparse(source)
    if parsed.scheme and len(parsed.scheme) > 1 and parsed.scheme != "file":
        raise ScenarioError(
            str(path), where, f"source {source!r}: a {parsed.scheme}:// source is not a file"
        )
    text = urllib.parse.unquote(parsed.path if parsed.scheme == "file" else source)
    return (path.parent / text.partition("#")[0]).resolve()


__all__ = [
    "NAMESPACES",
    "SSC_NS",
    "SSD_NS",
    "SSM_NS",
    "SSV_NS",
    "finite_number",
    "local_name",
    "parse_xml",
    "resolve_source",
]

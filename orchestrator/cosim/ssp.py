"""System structure: components (FMUs) and connections, read from SSP 1.0 ``.ssd``.

The plant's ``systems/kite_plant/SystemStructure.ssd`` is the same file that
libcosim loads. Only the parts kitecosim needs are read: components with their
``source`` and connections between connectors; parameter values come from the
scenario.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.errors import ScenarioError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"


@dataclass(frozen=True)
class Connection:
    """``source_unit.source_var -> target_unit.target_var``."""

    source_unit: str
    source_var: str
    target_unit: str
    target_var: str

    def __str__(self) -> str:
        return f"{self.source_unit}.{self.source_var} -> {self.target_unit}.{self.target_var}"


@dataclass
class SystemDescription:
    """Components (instance name -> FMU path) and connections of a system."""

    name: str
    components: dict[str, Path] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    source: Path | None = None


def read_ssd(path: Path) -> SystemDescription:
    """Read an SSP 1.0 SystemStructure.ssd (a file, or a folder holding one).

    Raises
    ------
    ScenarioError
        Naming the file and the element for every problem found.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "SystemStructure.ssd"
    if not path.exists():
        raise ScenarioError(str(path), "", "no such system file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ScenarioError(str(path), "", f"not valid XML: {exc}") from exc
    ns = {"ssd": SSD_NS}
    system = root.find("ssd:System", ns)
    if root.tag != f"{{{SSD_NS}}}SystemStructureDescription" or system is None:
        raise ScenarioError(
            str(path), "", "not an SSP 1.0 SystemStructureDescription with a System"
        )
    desc = SystemDescription(name=system.get("name", path.stem), source=path)
    for comp in system.findall("ssd:Elements/ssd:Component", ns):
        name, source = comp.get("name"), comp.get("source")
        if not name or not source:
            raise ScenarioError(str(path), "Component", "needs 'name' and 'source'")
        if name in desc.components:
            raise ScenarioError(str(path), f"Component {name}", "duplicate component name")
        desc.components[name] = (path.parent / source).resolve()
    for conn in system.findall("ssd:Connections/ssd:Connection", ns):
        keys = ("startElement", "startConnector", "endElement", "endConnector")
        values = [conn.get(k) for k in keys]
        if not all(values):
            raise ScenarioError(str(path), "Connection", f"needs {', '.join(keys)}")
        c = Connection(*values)  # type: ignore[arg-type]
        for unit in (c.source_unit, c.target_unit):
            if unit not in desc.components:
                raise ScenarioError(str(path), f"Connection {c}", f"unknown component '{unit}'")
        desc.connections.append(c)
    return desc

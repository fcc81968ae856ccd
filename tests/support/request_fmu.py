"""Build ``request_fmu.c`` into small FMI 2.0 co-simulation FMUs that make requests.

:func:`build` compiles the C source with the system's C compiler against fmpy's FMI 2
headers and packs an ``.fmu`` with its modelDescription (``counter`` and ``x`` outputs,
``terminate_at``, ``nan_at`` and ``inf_out`` parameters, see the C file). Variants:
``can_save_state=False`` declares ``canGetAndSetFMUstate="false"`` and compiles the FMU
so that ``fmi2GetFMUstate`` fails (an FMU without the capability); ``inquiry=False``
makes ``fmi2GetBooleanStatus`` fail. ``reject_at`` refuses steps without terminating.
Built at test time, never committed.
"""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

SOURCE = Path(__file__).resolve().parent / "request_fmu.c"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
GUID = "{6a1b7f0e-13aa-4f1e-9c2d-00000000kc13}"

_XML = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{guid}"
  generationTool="kitecosim tests" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{name}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="{state}" canSerializeFMUstate="false"
    canInterpolateInputs="false"/>
  <UnitDefinitions><Unit name="s"><BaseUnit s="1"/></Unit></UnitDefinitions>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="counter" valueReference="0" causality="output" variability="discrete"
      initial="exact"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="1" causality="output" variability="continuous"
      initial="exact"><Real start="0" unit="s"/></ScalarVariable>
    <ScalarVariable name="terminate_at" valueReference="2" causality="parameter"
      variability="fixed"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="nan_at" valueReference="3" causality="parameter"
      variability="fixed"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="inf_out" valueReference="4" causality="parameter"
      variability="fixed"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="reject_at" valueReference="5" causality="parameter"
      variability="fixed"><Real start="1e300" unit="s"/></ScalarVariable>
    <ScalarVariable name="fatal_at" valueReference="6" causality="parameter"
      variability="fixed"><Real start="1e300" unit="s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1" dependencies=""/>
      <Unknown index="2" dependencies=""/>
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def build(
    dest: Path, name: str = "RequestUnit", can_save_state: bool = True, inquiry: bool = True
) -> Path:
    """Compile and pack ``dest/<name>.fmu``; returns its path. ``inquiry=False``: its
    ``fmi2GetBooleanStatus`` fails (``-DKC_NO_STATUS_INQUIRY``)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler")
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    library = dest / f"{name}.so"
    command = [compiler, "-std=c11", "-O2", "-fPIC", "-shared", "-Wall", "-Wextra"]
    command += [f"-I{FMI_HEADERS}", str(SOURCE), "-o", str(library), "-lm"]
    if not can_save_state:
        command.insert(1, "-DKC_NO_STATE")
    if not inquiry:
        command.insert(1, "-DKC_NO_STATUS_INQUIRY")
    subprocess.run(command, check=True, capture_output=True, text=True)
    fmu = dest / f"{name}.fmu"
    xml = _XML.format(name=name, guid=GUID, state="true" if can_save_state else "false")
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("modelDescription.xml", xml)
        archive.write(library, f"binaries/linux64/{name}.so")
    return fmu

"""The FMI 3.0 counterpart of :class:`support.fmu_harness.LoadedFmu`: load one FMI 3.0
co-simulation FMU with fmpy's FMU3Slave, capture its log, get and set variables by
name."""

from __future__ import annotations

import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

from support.fmu_harness import LoadedFmu


class LoadedFmu3(LoadedFmu):
    """Context manager around one instantiated FMU3Slave, with the interface of
    :class:`~support.fmu_harness.LoadedFmu` (whose ``errors``, ``vr`` and freeing it
    keeps).

    ``messages`` collects every logged line as ``(status, text)``; ``last`` holds the
    out-arguments of the last :meth:`step` (eventHandlingNeeded, terminateSimulation,
    earlyReturn, lastSuccessfulTime).
    """

    def __init__(  # not LoadedFmu's: an FMU3Slave, no FMI 2.0 callbacks
        self, path: Path, instance_name: str = "unit", event_mode_used: bool = False
    ) -> None:
        self.path = Path(path)
        self.unzip_dir = extract(str(self.path))
        self.model_description = read_model_description(self.unzip_dir)
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        # the FMI 3.0 callback takes the message as it is: no logger proxy, no sink
        # key (no sink is registered under -1, so LoadedFmu's freeing releases none)
        self._log_key = -1

        def _log(env: object, status: int, category: bytes, message: bytes) -> None:
            self.messages.append((status, message.decode()))

        self.slave = FMU3Slave(
            guid=self.model_description.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.model_description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.time = 0.0
        self.last: tuple[bool, bool, bool, float] | None = None
        try:
            self.slave.instantiate(eventModeUsed=event_mode_used, logMessage=_log)
        except Exception:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)
            raise

    def set(self, **values: float | int | bool | str) -> None:
        for name, value in values.items():
            var = self.variables[name]
            vr = [var.valueReference]
            if var.type == "Float64":
                self.slave.setFloat64(vr, [float(value)])
            elif var.type == "Int32":
                self.slave.setInt32(vr, [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean(vr, [bool(value)])
            else:
                self.slave.setString(vr, [str(value)])

    def get(self, *names: str) -> list:
        out: list = []
        for name in names:
            var = self.variables[name]
            vr = [var.valueReference]
            if var.type == "Float64":
                out.append(self.slave.getFloat64(vr)[0])
            elif var.type == "Int32":
                out.append(self.slave.getInt32(vr)[0])
            elif var.type == "Boolean":
                out.append(self.slave.getBoolean(vr)[0])
            else:
                out.append(self.slave.getString(vr)[0])  # fmpy decodes FMI 3 strings
        return out

    def initialize(self, start_time: float = 0.0, **values: float | int | bool | str) -> None:
        self.set(**values)
        self.slave.enterInitializationMode(startTime=start_time)
        self.slave.exitInitializationMode()
        self.time = start_time

    def step(self, h: float) -> None:
        self.last = self.slave.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

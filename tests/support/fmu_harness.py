"""A small fmpy-based harness for component tests: load one FMU, capture its log,
get and set variables by name."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from types import TracebackType

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from orchestrator.cosim.fmu import make_callbacks, release_callbacks


class LoadedFmu:
    """Context manager around one instantiated FMU2Slave.

    ``messages`` collects every logged line as ``(status, text)``.
    """

    def __init__(self, path: Path, instance_name: str = "unit", logging_on: bool = False) -> None:
        self.path = Path(path)
        self.unzip_dir = extract(str(self.path))
        self.model_description = read_model_description(self.unzip_dir)
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def _log(status: int, text: str) -> None:
            self.messages.append((status, text))

        self.slave = FMU2Slave(
            guid=self.model_description.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.model_description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        # one process-wide logger proxy: route by componentEnvironment (see fmu_unit)
        self._callbacks, self._log_key = make_callbacks(_log)
        self.slave.instantiate(loggingOn=logging_on, callbacks=self._callbacks)
        self.time = 0.0

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def set(self, **values: float | int | bool | str) -> None:
        for name, value in values.items():
            var = self.variables[name]
            if var.type == "Real":
                self.slave.setReal([var.valueReference], [float(value)])
            elif var.type == "Integer":
                self.slave.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean([var.valueReference], [bool(value)])
            else:
                self.slave.setString([var.valueReference], [str(value)])

    def get(self, *names: str) -> list[float]:
        out: list = []
        for name in names:
            var = self.variables[name]
            if var.type == "Real":
                out.append(self.slave.getReal([var.valueReference])[0])
            elif var.type == "Integer":
                out.append(self.slave.getInteger([var.valueReference])[0])
            elif var.type == "Boolean":
                out.append(self.slave.getBoolean([var.valueReference])[0])
            else:
                out.append(self.slave.getString([var.valueReference])[0].decode())
        return out

    def initialize(self, start_time: float = 0.0, **values: float | int | bool | str) -> None:
        self.slave.setupExperiment(startTime=start_time)
        self.set(**values)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()
        self.time = start_time

    def step(self, h: float) -> None:
        self.slave.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def errors(self) -> str:
        return "\n".join(text for status, text in self.messages if status >= 3)

    def __enter__(self) -> LoadedFmu:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.slave.freeInstance()
        finally:
            release_callbacks(self._log_key)
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


def expect_error(fmu: LoadedFmu, action: Callable[[], object], *fragments: str) -> None:
    """``action`` fails with fmi2Error and the error log names every fragment."""
    with pytest.raises(FMICallException):
        action()
    log = fmu.errors()
    for fragment in fragments:
        assert fragment in log, f"{fragment!r} not in log: {log!r}"

"""Run an SSP system in libcosim (libcosimpy) and write the recorded signals as JSON.

    python libcosim_run.py CONFIG.json

CONFIG holds ``ssd`` (path of the SystemStructure.ssd, loaded as it is),
``step_ns`` (fixed step [ns]), ``steps`` (number of steps), optionally ``initial``
(``{unit: {variable: value}}``, set as libcosim initial values: parameters and
unconnected inputs; a system with ParameterBindings needs none: libcosim applies
each component's first parameter set when it loads the file), ``signals``
(``["unit.variable", ...]`` Real variables to record) and ``out`` (path of the
JSON result: ``{"time_ns": [...], "values": {signal: [...]}}``, one entry per
communication point t_0 .. t_N).

Run in a subprocess: libcosim aborts the whole process on some FMU errors
(an uncaught C++ exception in a worker thread).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver


def main(config_path: str) -> int:
    """Run the configured system; returns the process exit code."""
    log_output_level(CosimLogLevel.WARNING)  # libcosim prints debug lines otherwise
    cfg = json.loads(Path(config_path).read_text())
    execution = CosimExecution.from_ssp_file(cfg["ssd"], step_size=int(cfg["step_ns"]))
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    variables = {
        name: {v.name.decode(): (v.reference, v.type) for v in execution.slave_variables(i)}
        for name, i in index.items()
    }
    for unit, values in cfg.get("initial", {}).items():
        for name, value in values.items():
            reference, kind = variables[unit][name]
            if kind == CosimVariableType.REAL.value:
                ok = execution.real_initial_value(index[unit], reference, float(value))
            elif kind == CosimVariableType.INTEGER.value:
                ok = execution.integer_initial_value(index[unit], reference, int(value))
            elif kind == CosimVariableType.BOOLEAN.value:
                ok = execution.boolean_initial_value(index[unit], reference, bool(value))
            else:
                ok = execution.string_initial_value(index[unit], reference, str(value))
            if not ok:
                print(f"cannot set {unit}.{name} = {value!r}", file=sys.stderr)
                return 1
    # the observer keeps the last buffer_size samples of each series (10 000 by default)
    observer = CosimObserver.create_time_series(buffer_size=int(cfg["steps"]) + 1)
    execution.add_observer(observer)
    refs = {}
    for signal in cfg["signals"]:
        unit, name = signal.split(".", 1)
        refs[signal] = (index[unit], variables[unit][name][0])
        observer.start_time_series(*refs[signal], CosimVariableType.REAL)
    steps = int(cfg["steps"])
    if not execution.simulate_until(steps * int(cfg["step_ns"])):
        print("simulate_until failed", file=sys.stderr)
        return 1
    out: dict[str, object] = {"values": {}}
    for signal, (slave, ref) in refs.items():
        # libcosimpy drops the entries whose step number is 0 from the end of a
        # request (it counts zeros to trim): ask for step 0 alone with room for two
        t0, _, v0 = observer.time_series_real_samples(slave, ref, 0, 2)
        t1, _, v1 = observer.time_series_real_samples(slave, ref, 1, steps)
        times = [*t0[:1], *t1]
        values = [*v0[:1], *v1]
        if len(values) != steps + 1:
            print(f"{signal}: {len(values)} samples, expected {steps + 1}", file=sys.stderr)
            return 1
        out["time_ns"] = times
        out["values"][signal] = values  # type: ignore[index]
    Path(cfg["out"]).write_text(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

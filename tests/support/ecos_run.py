"""Run an SSP system in Ecos (ecospy) and write the recorded signals as JSON.

    python ecos_run.py CONFIG.json

CONFIG holds ``ssp`` (the folder of the SystemStructure.ssd, loaded as it is),
``step`` (fixed step [s]), ``steps`` (number of steps), ``parameter_set`` (the name of
the SSP parameter set to apply, or null), ``signals`` (``["unit.variable", ...]``
Real variables to record) and ``out`` (path of the JSON result: ``{"time": [...],
"values": {signal: [...]}}``, one entry per communication point t_0 .. t_N).

Run in a subprocess, as libcosim is (``libcosim_run.py``): Ecos is native code that
may end the process on an FMU error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ecospy import EcosLib, EcosSimulation


def main(config_path: str) -> int:
    """Run the configured system; returns the process exit code."""
    EcosLib.set_log_level("warn")
    cfg = json.loads(Path(config_path).read_text())
    sim = EcosSimulation(ssp_path=str(cfg["ssp"]), step_size=float(cfg["step"]))
    try:
        if not sim.init(parameter_set=cfg.get("parameter_set")):
            print(f"init failed: {EcosLib.get_last_error()}", file=sys.stderr)
            return 1
        # Ecos names a variable "component::variable"
        names = {s: "::".join(s.split(".", 1)) for s in cfg["signals"]}
        times = [sim.get_time()]
        values = {s: [sim.get_real(n)] for s, n in names.items()}
        for k in range(int(cfg["steps"])):
            t = sim.step(1)
            expected = (k + 1) * float(cfg["step"])
            if abs(t - expected) > 1e-6 * float(cfg["step"]) * (k + 1):
                print(f"step {k + 1}: time {t!r}, expected {expected!r}", file=sys.stderr)
                return 1
            times.append(t)
            for s, n in names.items():
                values[s].append(sim.get_real(n))
        sim.terminate()
    finally:
        sim.free()
    Path(cfg["out"]).write_text(json.dumps({"time": times, "values": values}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))

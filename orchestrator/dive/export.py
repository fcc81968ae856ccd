"""The closed-loop dive as an SSP system of FMUs that any FMI tool can run.

The dive scenario (:func:`~orchestrator.dive.scenarios.dive_scenario_dict`) couples the
three plant FMUs with three Python blocks; each block is a
:class:`~orchestrator.cosim.function_block.FunctionBlock` and has an FMU
(``fmus/DiveReference.fmu``, ``DiveController.fmu``, ``DiveMonitor.fmu``, built by
``kitecosim build``). :func:`dive_system` makes the scenario a system of those six
FMUs (:func:`orchestrator.cosim.ssp_writer.fmu_system`), connected as the scenario
connects them, with the values the run sets bound to each component.

* ``systems/dive/SystemStructure.ssd`` is that system without bound values (its
  parameters come from a scenario, as ``systems/kite_plant``'s do): written by
  ``python -m orchestrator.dive.export``; a test checks that the committed file is
  what this module writes.
* :func:`export_dive` (``kitecosim dive … --export DIR``) writes a folder that runs
  anywhere::

      DIR/SystemStructure.ssd   the six components by relative path, every value that
                                differs from an FMU's default bound in it (the row's Ω,
                                the start state, the wind's seed as the master derived
                                it, μ …), a DefaultExperiment that covers the dive
      DIR/fmus/*.fmu            the six FMUs
      DIR/scenario.toml         our master's run of exactly that system: no unit,
                                connection or value of its own, only the step, the
                                stop conditions on ``monitor.dive_status`` (eq. 13,
                                which an external tool cannot evaluate) and the
                                recorded signals
      DIR/results.csv, summary.json   that run
      DIR/README.md             how to run the system in libcosim and Ecos

  ``bench/dive_external.py DIR`` runs it in both and compares θ(t) and r(t) with
  ``results.csv``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from orchestrator.constants import DEG
from orchestrator.cosim.function_block import FunctionBlock
from orchestrator.cosim.master import Master
from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import dump_scenario, load_scenario, parse_scenario
from orchestrator.cosim.ssp_writer import SystemSpec, fmu_system, ssd_text, write_system
from orchestrator.dive import block_fmus
from orchestrator.dive.control import Reference
from orchestrator.dive.scenarios import dive_scenario_dict
from orchestrator.errors import DiveSetupError
from orchestrator.paths import REPO_ROOT

__all__ = [
    "DIVE_SYSTEM",
    "ExportedDive",
    "block_fmu",
    "committed_system_text",
    "dive_system",
    "export_dive",
    "export_stop_time",
    "system_deviation",
]

#: the committed system (no bound values)
DIVE_SYSTEM = REPO_ROOT / "systems" / "dive" / "SystemStructure.ssd"
SCENARIO_FILE = "scenario.toml"
README_FILE = "README.md"
#: the recorded signals the external runs are compared on
THETA, TETHER = "kite.theta", "winch.tether_length"
#: a reference that starts in equilibrium: the committed system's structure does not
#: depend on its values (none are bound)
_STRUCTURE_REFERENCE = Reference(gamma_theta=-1.0 * DEG, mu_theta=0.0, gamma_r=-2.0, mu_r=0.0)
_STRUCTURE_ALPHA_CRIT = -2.0 * DEG

_DESCRIPTION = """\
The closed-loop dive maneuver of Saraiva, De Lellis, Trofino (2014): the kite
plant (kite, winch, wind) and the dive's reference generator (eq. 10), tracking
controller and monitor (sigma of eq. 6; dive_status: the stop conditions of
eq. 13), each an FMI 2.0 co-simulation FMU, connected as kitecosim's dive
scenario connects them.
{values}
Read by kitecosim's master and, unchanged, by libcosim and Ecos."""
#: what the committed system's comment says of its values
_NO_VALUES = """\
No values are bound: a scenario gives them, as it does for systems/kite_plant;
the export of kitecosim dive (option export) writes the system of one dive with
its values bound."""


def block_fmu(block: FunctionBlock) -> Path:
    """The FMU of a dive block (:mod:`orchestrator.dive.block_fmus`, ``kitecosim build``).

    Raises
    ------
    DiveSetupError
        For a block that has no FMU.
    """
    paths = block_fmus.fmu_paths()
    if block.identifier not in block_fmus.BLOCKS:
        raise DiveSetupError(
            f"block {block.identifier} has no FMU (the dive blocks do: {block_fmus.BLOCKS})"
        )
    return paths[block.identifier]


def dive_system(
    doc: dict, path: Path | None = None, stop_time: float | None = None, values: str = ""
) -> SystemSpec:
    """The dive scenario document ``doc`` as a system of six FMUs.

    Parameters
    ----------
    doc : dict
        A dive scenario document (:func:`~orchestrator.dive.scenarios.dive_scenario_dict`).
    path : Path, optional
        The scenario file it was read from (its relative paths resolve against it).
    stop_time : float, optional
        The DefaultExperiment's stop time [s] (default: the scenario's).
    values : str
        What the file's comment says about its bound values.
    """
    spec = fmu_system(
        parse_scenario(doc, path),
        block_fmu,
        stop_time=stop_time,
        description=_DESCRIPTION.format(values=values),
    )
    spec.name = "dive"
    return spec


def committed_system_text() -> str:
    """The text of ``systems/dive/SystemStructure.ssd``: the dive's structure, its FMUs in
    ``fmus/`` of the repository, no bound values."""
    doc = dive_scenario_dict(_STRUCTURE_REFERENCE, _STRUCTURE_ALPHA_CRIT)
    spec = dive_system(doc, values=_NO_VALUES)
    for component in spec.components:
        component.parameters = {}
    return ssd_text(spec, DIVE_SYSTEM.parent)


@dataclass
class ExportedDive:
    """What :func:`export_dive` wrote and ran.

    Attributes
    ----------
    folder : Path
        The export folder.
    system : SystemSpec
        The exported system (components with their bound values).
    result : RunResult
        Our master's run of ``folder/SystemStructure.ssd`` (``results.csv``).
    """

    folder: Path
    system: SystemSpec
    result: RunResult


def export_stop_time(result: RunResult, step: float) -> float:
    """The DefaultExperiment's stop time of a dive that ended at ``result.end_time``:
    one communication step later, so that an external tool's run covers the dive."""
    return round((round(result.end_time / step) + 1) * step, 9)


def export_dive(
    doc: dict,
    out_dir: Path,
    stop_time: float,
    definition: dict | None = None,
    path: Path | None = None,
) -> ExportedDive:
    """Write the dive ``doc`` as a self-contained system folder and run it (see the
    module docstring).

    Parameters
    ----------
    doc : dict
        The dive scenario document that ran (Python blocks on ``systems/kite_plant``).
    out_dir : Path
        The folder to write (created).
    stop_time : float
        The DefaultExperiment's stop time [s]: at or after the dive's end
        (:func:`export_stop_time`).
    definition : dict, optional
        What defines the dive (row, μ, seed, Ω, as ``kitecosim dive`` states it), for the
        README and ``summary.json``.
    path : Path, optional
        The scenario file ``doc`` was read from (its relative paths resolve against it).
    """
    block_fmus.ensure_fmus()
    out_dir = Path(out_dir)
    values = "Bound: the values of one dive" + (
        f",\n{_describe(definition)}." if definition else "."
    )
    spec = dive_system(doc, path, stop_time=stop_time, values=values)
    write_system(spec, out_dir)
    run = {k: v for k, v in doc.get("run", {}).items() if k not in ("start_time", "stop_time")}
    ours = {
        "name": f"{doc.get('name', 'dive')}_system",
        "description": "the exported dive system as it is: every value is bound in it",
        "system": "SystemStructure.ssd",
        "run": run,  # the times are the system's DefaultExperiment
        "stop": doc.get("stop", []),
        "record": doc.get("record", {}),
    }
    scenario_file = out_dir / SCENARIO_FILE
    scenario_file.write_text(dump_scenario(ours), encoding="utf-8")
    with Master(load_scenario(scenario_file)) as master:
        result = master.run(progress=False)
    if definition is not None:
        result.metadata["dive"] = definition
    result.metadata["export"] = {
        "components": {c.name: c.fmu.name for c in spec.components},
        "bound": {c.name: c.parameters for c in spec.components},
        "stop_time_s": stop_time,
    }
    result.write(out_dir)
    step = float(run.get("step", 0.01))
    (out_dir / README_FILE).write_text(_readme(spec, result, step, definition), encoding="utf-8")
    return ExportedDive(out_dir, spec, result)


def system_deviation(a: RunResult, b: RunResult) -> tuple[float, float]:
    """max |Δθ| [deg] and max |Δr| [m] of two dives on the same points, until the shorter
    one ends (the Python blocks' run against the exported system's)."""
    n = min(len(a.data), len(b.data))
    if n == 0:
        return math.nan, math.nan
    d = {s: abs(a.data[s].to_numpy()[:n] - b.data[s].to_numpy()[:n]).max() for s in (THETA, TETHER)}
    return math.degrees(float(d[THETA])), float(d[TETHER])


def _describe(definition: dict) -> str:
    sigma = definition.get("sigma_ref_deg")
    return (
        f"(alpha_crit, sigma_ref) = ({definition.get('alpha_crit_deg'):g} deg, "
        f"{'?' if sigma is None else format(sigma, 'g')} deg), mu = "
        f"{definition.get('mu_pct', 0.0):g} %, seed {definition.get('seed', 0)}"
    )


def _readme(spec: SystemSpec, result: RunResult, step: float, definition: dict | None) -> str:
    """The folder's README: what it is, how to run it in libcosim and Ecos."""
    stop = float(spec.stop_time)  # type: ignore[arg-type]
    steps = int(round((stop - spec.start_time) / step))
    step_ns = int(round(step * 1e9))
    rows = "\n".join(
        f"| `{c.name}` | `fmus/{c.fmu.name}` | "
        + (", ".join(f"`{k}` = {_value(v)}" for k, v in c.parameters.items()) or "defaults")
        + " |"
        for c in spec.components
    )
    what = _describe(definition) if definition else "one dive"
    return f"""# The dive as an SSP system

The closed-loop dive maneuver, {what}, as an SSP 1.0
system of six FMI 2.0 co-simulation FMUs, written by `kitecosim dive ... --export`.
Nothing outside this folder is needed to run it.

| component | FMU | bound values (SI) |
|---|---|---|
{rows}

Step: {step:g} s. DefaultExperiment: {spec.start_time:g} s to {stop!r} s, one step past the
end of the dive in our run ({result.status} at t = {result.end_time:g} s: {result.reason}).
The stop conditions of eq. (13) are the monitor's output `dive_status` (0 flying,
1 collapsed, 2 slack, 3 ground, 4 completed); a tool that cannot stop on a signal runs to
the stop time, and what it computes after the first non-zero `dive_status` is past the
maneuver.

`results.csv` is kitecosim's own run of exactly this system: `scenario.toml` holds the
step, the stop conditions on `monitor.dive_status` and the recorded signals, every other
value comes from `SystemStructure.ssd`. Gauss-Seidel, the rigid-tether loop
(`kite.tension` <-> `winch.reel_acceleration`) solved at every communication point,
inputs extrapolated over the step. To repeat it: `kitecosim run scenario.toml --out OTHER`.

## libcosim (`pip install libcosimpy==0.0.6`)

In this folder (libcosim applies each component's parameter set when it loads the file;
the observer writes one CSV per component into `libcosim-results/`):

```sh
python - <<'EOF'
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver

log_output_level(CosimLogLevel.WARNING)
ex = CosimExecution.from_ssp_file("SystemStructure.ssd", step_size={step_ns})  # [ns]
ex.add_observer(CosimObserver.create_to_dir("libcosim-results"))
assert ex.simulate_until({steps * step_ns})  # [ns]: the DefaultExperiment's stop time
EOF
```

## Ecos (`pip install ecospy`; it needs Debian's `libtbb12`)

In this folder (Ecos applies a parameter set only when it is named: every component's is
`{spec.name}`; the CSV of every variable goes to `<folder name>.csv`):

```sh
ECOS=$(python -c "import ecospy, os; print(os.path.dirname(ecospy.__file__))")/binaries/ecos
$ECOS simulate --path "$PWD" --stepSize {step:g} --stopTime {stop!r} \\
    --parameterSet {spec.name} -l warn
```

## What to expect

Both tools step every FMU over the same interval and pass each output on after the step:
the rigid-tether loop is torn and every connection is delayed by one step, so the
controller acts on the state of the step before. For the main job's dive ((-2°, 6°),
μ = 11 %, seed 1) that moves θ by 2.3° and r by 2.7 m from `results.csv` at a 10 ms step,
and by 0.23° and 0.28 m at 1 ms (`kitecosim dive ... --set run.step=0.001 --export DIR`):
the cost is first order in the step. From a kitecosim checkout,
`python bench/dive_external.py DIR` runs this folder in both tools, each in a
subprocess, and prints the deviations of θ(t) and r(t) until the end of our run.
"""


def _value(value: object) -> str:
    if isinstance(value, float) and math.isfinite(value):
        return repr(value)
    return str(value)


def main() -> int:
    """Write ``systems/dive/SystemStructure.ssd`` (``python -m orchestrator.dive.export``)."""
    block_fmus.ensure_fmus()
    DIVE_SYSTEM.parent.mkdir(parents=True, exist_ok=True)
    DIVE_SYSTEM.write_text(committed_system_text(), encoding="utf-8")
    print(f"wrote {DIVE_SYSTEM}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

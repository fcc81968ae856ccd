"""Our FMI 3.0 units in the master equal our FMI 2.0 units bit for bit (issue 13).

The open-loop scenarios (``scenarios/open_loop_reel_in.toml``: calm; and the same in
turbulence) run once on the FMI 2.0 plant and once with every unit swapped for its FMI 3.0
build (``fmus/fmi3/``). The FMI 3.0 units run on the Python path (the kernels call FMI 2
functions) through ``Fmu3Unit``; the FMI 2.0 ones on the Gauss-Seidel kernel, or on the
Python path with step retries (states saved before every step), and on the Jacobi kernel.
FMI 3.0 has no input derivatives, so both runs hold their inputs over a step
(``input_extrapolation = false``); otherwise the calls are the same, so every recorded
value must be the same double.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import parse_scenario, read_scenario_document
from orchestrator.kite.fmus import fmu_paths as unit_fmu_paths
from orchestrator.paths import REPO_ROOT

SCENARIO = REPO_ROOT / "scenarios" / "open_loop_reel_in.toml"
UNITS = {"kite": "KitePlant", "winch": "WinchMotor", "wind": "DrydenWind"}


def run(fmus: dict[str, Path] | None, **settings: object) -> object:
    """The open-loop scenario for 3 s, inputs held, with the units' FMUs ``fmus``; its
    constant voltages are the FMUs' input start values (its Python input unit dropped), so
    that the FMI 2.0 plant alone can run on the kernels."""
    data, path = read_scenario_document(SCENARIO)
    turbulence = settings.pop("turbulence", 0.0)  # the Dryden filter's draws (seeded)
    data["run"].update({"stop_time": 3.0, "input_extrapolation": False, **settings})
    values = data.pop("python_units")["inputs"]["options"]["values"]
    del data["connections"]
    data.setdefault("units", {})
    data["units"]["kite"] = {"parameters": {"u_alpha": values["u_alpha"]}}
    data["units"]["winch"] = {"parameters": {"u_e": values["u_e"]}}
    data["units"]["wind"]["parameters"]["intensity_factor"] = turbulence
    for unit, fmu in (fmus or {}).items():
        data["units"].setdefault(unit, {})["fmu"] = str(fmu)
    with Master(parse_scenario(data, path)) as master:
        result = master.run(progress=False)
        kinds = {type(u).__name__ for u in master.units.values() if u.name in UNITS}
    return result, kinds


@pytest.mark.parametrize(
    ("settings", "kernel"),
    [
        ({"max_step_retries": 0}, "gs_kernel"),
        ({"max_step_retries": 2}, None),
        ({"algorithm": "jacobi", "max_step_retries": 0}, "jacobi_kernel"),
        ({"max_step_retries": 0, "turbulence": 0.3}, "gs_kernel"),
    ],
    ids=["gauss-seidel", "gs-retries", "jacobi", "turbulence"],
)
def test_the_fmi3_plant_equals_the_fmi2_plant_bit_for_bit(
    fmu_paths: dict[str, Path], settings: dict, kernel: str | None
) -> None:
    """Every recorded column, the status and the end time are identical."""
    fmi3 = unit_fmu_paths(fmu_paths["KitePlant"].parent, version=3)
    reference, kinds2 = run(None, **settings)
    swapped, kinds3 = run({unit: fmi3[model] for unit, model in UNITS.items()}, **settings)
    assert kinds2 == {"FmuUnit"} and kinds3 == {"Fmu3Unit"}
    if kernel is not None:
        assert reference.metadata[kernel] is True  # the FMI 2.0 run is on the kernel
    assert swapped.metadata["gs_kernel"] is False and swapped.metadata["jacobi_kernel"] is False
    if kernel == "gs_kernel":  # FMI 3.0 units have no native calls: the reason is given
        assert swapped.metadata["kernel_fallback"] == (
            "unit 'kite' (Fmu3Unit) is not a unit the kernel can call"
        ), swapped.metadata["kernel_fallback"]
    assert swapped.status == reference.status == "completed", swapped.reason
    assert list(swapped.data.columns) == list(reference.data.columns)
    assert len(reference.data) == 301
    for column in reference.data.columns:
        np.testing.assert_array_equal(
            swapped.data[column].to_numpy(), reference.data[column].to_numpy(), err_msg=column
        )
    assert swapped.end_values == reference.end_values

"""Connection transformations on the Gauss-Seidel kernel.

The affine steps (``ssc:LinearTransformation``, unit conversion from ``ssd:Units``) are
applied in C as inputs are set, with the Python path's operations in its order
(``x * factor + offset``; ``(f_s x + o_s - o_t) / f_t``): the SSP material's runs on
the kernel equal the Python path's to the last bit. A mapping transformation keeps the
Python path, and the run says why.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from support import typed_fmu
from support.gs_runs import assert_same_run, run_both
from support.master_paths import run_on_both_paths
from support.ssp_parity import material

import orchestrator.cosim.native as native
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import load_scenario
from orchestrator.cosim.scenario_toml import dump_scenario

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")
STEP = 0.125  # [s] the material's step
#: the Real outputs (the kernel records outputs only), those the transformations feed
RECORD = [f"{u}.real_out" for u in "abcd"] + ["a.t_seen", "a.h_seen"]


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return typed_fmu.build(tmp_path_factory.mktemp("typed_fmu"))


def scenario_on(
    system: Path, folder: Path, retries: int, record: list[str] = RECORD, **run: object
) -> object:
    """The default mode (or ``run``'s) on ``system``, its Real signals recorded (the
    kernel's record)."""
    data = {
        "name": "ssp",
        "system": str(system),
        "run": {"step": STEP, "max_step_retries": retries, **run},
        "record": {"signals": record},
    }
    path = folder / "scenario.toml"
    path.write_text(dump_scenario(data))
    return load_scenario(path)


@needs_compiler
@pytest.mark.parametrize("name", ["linear", "units"])
@pytest.mark.parametrize("retries", [0, 2])
def test_affine_transformations_on_the_kernel_are_the_python_run(
    typed: Path, tmp_path: Path, name: str, retries: int
) -> None:
    """``linear/`` (factor and offset, two roundings) and ``units/`` (deg -> rad, degC ->
    K, a suppressed conversion): the same run on both paths."""
    scenario = scenario_on(material(name, typed, tmp_path), tmp_path, retries)
    with Master(scenario) as master:
        assert master.state.input_steps  # the material has transformed connections
    fast, slow = run_both(scenario)
    assert_same_run(fast, slow)
    assert fast.status == "completed"


@needs_compiler
@pytest.mark.parametrize("name", ["linear", "units"])
def test_affine_transformations_in_jacobi_mode_on_the_kernel_are_the_python_run(
    typed: Path, tmp_path: Path, name: str
) -> None:
    """Jacobi with transformed connections: not the FMU-only Jacobi kernel but the
    Gauss-Seidel kernel in Jacobi's order, the transformations applied in C at the
    transfer; the same run as the Python Jacobi path."""
    jacobi = {"algorithm": "jacobi", "solve_loops": False, "input_extrapolation": False}
    scenario = scenario_on(material(name, typed, tmp_path), tmp_path, 2, **jacobi)
    fast, slow = run_on_both_paths(scenario, "use_jacobi_kernel")
    assert fast.metadata["kernel"] == "gs_kernel" and slow.metadata["kernel"] == "python"
    assert_same_run(fast, slow)
    assert fast.status == "completed"


def test_a_mapping_transformation_keeps_the_python_path(typed: Path, tmp_path: Path) -> None:
    system = material("transforms", typed, tmp_path)
    scenario = scenario_on(system, tmp_path, 0, ["a.real_out", "b.real_out"])
    with Master(scenario) as master:
        result = master.run(progress=False)
    assert result.metadata["kernel"] == "python"
    assert result.metadata["kernel_fallback"] == (
        "a connection into unit 'b' has a mapping transformation (applied on the Python path)"
    )

"""The dive's block FMUs (DiveReference, DiveController, DiveMonitor, DiveEstimator) against the
FunctionBlocks they are generated from: validators, the declared structure, the same
numbers as casadi's virtual machine, the same failure texts, the refused parameters and
polars, a rebuild from ``sources/``."""

from __future__ import annotations

import math
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from support.estimator_states import measured_states
from support.fmu_harness import LoadedFmu
from support.tools import fmpy_compiled_copy

from orchestrator.constants import DEG
from orchestrator.cosim.function_block import FunctionBlock
from orchestrator.dive.block_fmus import BLOCKS
from orchestrator.dive.blocks import controller_block, monitor_block, reference_block
from orchestrator.dive.estimator import estimator_block
from orchestrator.kite.parameters import read_declared_variables

BLOCK_OF: dict[str, Callable[[], FunctionBlock]] = {
    "DiveReference": reference_block,
    "DiveController": controller_block,
    "DiveMonitor": monitor_block,
    "DiveEstimator": estimator_block,
}
DISCARD = 2
LAST_SUCCESSFUL_TIME = 2  # fmi2StatusKind


class BlockFmu:
    """A loaded block FMU with its FunctionBlock: inputs in, outputs out, by vector."""

    def __init__(self, fmu: LoadedFmu, block: FunctionBlock) -> None:
        self.fmu, self.block = fmu, block
        self.u_vrs = [fmu.vr(n) for n in block.inputs]
        self.y_vrs = [fmu.vr(n) for n in block.outputs]

    def outputs(self, u: np.ndarray) -> tuple[int, np.ndarray | None]:
        """(status, outputs) of fmi2SetReal(u) then fmi2GetReal (no doStep between)."""
        self.fmu.slave.setReal(self.u_vrs, [float(x) for x in u])
        try:
            return 0, np.array(self.fmu.slave.getReal(self.y_vrs))
        except FMICallException as exc:
            return int(exc.status), None

    def last_message(self) -> str:
        return self.fmu.messages[-1][1] if self.fmu.messages else ""


@contextmanager
def _started(path: Path, name: str, **parameters: float) -> Iterator[BlockFmu]:
    with LoadedFmu(path) as fmu:
        fmu.initialize(**parameters)
        yield BlockFmu(fmu, BLOCK_OF[name]())


# ---- the domain each block is drawn in ----------------------------------------------


def _reference_parameters(rng: np.random.Generator) -> dict[str, float]:
    return {
        "gamma_theta": rng.uniform(-3.0, -0.3) * DEG,
        "mu_theta": rng.uniform(-0.3, 0.3),
        "gamma_r": rng.uniform(-6.0, -0.5),
        "mu_r": rng.uniform(-8.0, 8.0),
        "theta_start": rng.uniform(65.0, 75.0) * DEG,
        "reel_speed_scale": rng.uniform(0.8, 1.5),
    }


def _reference_inputs(rng: np.random.Generator) -> np.ndarray:
    return np.array([rng.uniform(60.0, 85.0) * DEG])


def _controller_parameters(rng: np.random.Generator) -> dict[str, float]:
    return {
        "mass": rng.uniform(5.0, 30.0),
        "area": rng.uniform(10.0, 25.0),
        "torque_constant": rng.uniform(1.0, 4.0),
        "drum_radius": rng.uniform(0.2, 0.4),
        "omega": rng.uniform(1.0, 3.0),
        "zeta": rng.uniform(0.7, 1.2),
        "lambda_r": rng.uniform(2.0, 6.0),
    }


def _controller_inputs(rng: np.random.Generator) -> np.ndarray:
    """A dive state (theta 60-85 deg, r 400-500 m, reel speed -6..-0.1 m/s, alpha0
    -0.1..0.2 rad, wind 6-14 m/s) and the references DiveReference gives there."""
    theta = rng.uniform(60.0, 85.0) * DEG
    state = [
        theta,
        rng.uniform(-4.0, 0.0) * DEG,
        rng.uniform(400.0, 500.0),
        rng.uniform(-6.0, -0.1),
        rng.uniform(-0.1, 0.2),
        rng.uniform(6.0, 14.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
    ]
    return np.array([*state, *reference_block().evaluate([theta])])


def _monitor_parameters(rng: np.random.Generator) -> dict[str, float]:
    return {
        "alpha_crit": rng.uniform(-4.0, 0.0) * DEG,
        "wind_nominal": rng.uniform(8.0, 12.0),
        "tether_end": rng.uniform(390.0, 410.0),
    }


def _monitor_inputs(rng: np.random.Generator) -> np.ndarray:
    """Every dive status: alpha around alpha_crit, slack and taut, past the ground and
    the tether's end."""
    return np.array(
        [
            rng.uniform(-6.0, 15.0) * DEG,
            rng.uniform(5.0, 40.0),
            rng.uniform(-200.0, 3000.0),
            rng.uniform(60.0, 95.0) * DEG,
            rng.uniform(380.0, 510.0),
        ]
    )


def _estimator_parameters(rng: np.random.Generator) -> dict[str, float]:
    return {
        "mass": rng.uniform(5.0, 30.0),
        "area": rng.uniform(10.0, 25.0),
        "rho_air": rng.uniform(1.0, 1.3),
        "alpha_max": rng.uniform(10.0, 13.0) * DEG,
    }


def _estimator_inputs(rng: np.random.Generator) -> np.ndarray:
    """What the sensors read at a dive-like state (tests/support/estimator_states.py)."""
    return measured_states(rng, 1)[0][0]


DOMAIN = {
    "DiveReference": (_reference_parameters, _reference_inputs),
    "DiveController": (_controller_parameters, _controller_inputs),
    "DiveMonitor": (_monitor_parameters, _monitor_inputs),
    "DiveEstimator": (_estimator_parameters, _estimator_inputs),
}


# ---- standard checks -----------------------------------------------------------------


# fmpy validate and fmutool -check: tests/fmus/test_fmu_conformance.py (all six FMUs)


@pytest.mark.parametrize("name", BLOCKS)
def test_model_description_is_the_block(
    block_fmu_paths: dict[str, Path], name: str, tmp_path: Path
) -> None:
    """Variables, starts, ranges (read as the plant's are), units and dependencies come
    from the FunctionBlock."""
    block = BLOCK_OF[name]()
    with zipfile.ZipFile(block_fmu_paths[name]) as archive:
        archive.extract("modelDescription.xml", tmp_path)
    declared = read_declared_variables(tmp_path / "modelDescription.xml")
    assert list(declared) == [*block.parameter_names, *block.inputs, *block.outputs]
    assert [v.value_reference for v in declared.values()] == list(range(len(declared)))
    for p in block.parameters:
        v = declared[p.name]
        assert (v.causality, v.type_name, v.start) == ("parameter", "Real", p.default)
        assert (v.min, v.max, v.min_exclusive) == (
            p.minimum if math.isfinite(p.minimum) else None,
            p.maximum if math.isfinite(p.maximum) else None,
            p.minimum_open,
        )
    assert all(declared[n].causality == "input" for n in block.inputs)
    assert all(declared[n].causality == "output" for n in block.outputs)
    md = read_model_description(str(block_fmu_paths[name]))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units == {
        **{p.name: p.unit or None for p in block.parameters},
        **{n: block.signal_units.get(n) or None for n in (*block.inputs, *block.outputs)},
    }
    dependencies = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    assert dependencies == block.feedthrough()
    assert md.coSimulation.canInterpolateInputs is False


@pytest.mark.parametrize("name", BLOCKS)
def test_sources_hold_every_listed_file(block_fmu_paths: dict[str, Path], name: str) -> None:
    md = read_model_description(str(block_fmu_paths[name]))
    listed = set(md.buildConfigurations[0].sourceFileSets[0].sourceFiles)
    with zipfile.ZipFile(block_fmu_paths[name]) as archive:
        packed = {n.split("/", 1)[1] for n in archive.namelist() if n.startswith("sources/")}
    assert listed == {n for n in packed if n.endswith(".c")}
    assert f"{name}_casadi.c" in listed and "kc_block.c" in listed


# ---- the numbers and the failures are the block's --------------------------------------


# relative 1e-12 (the bound): the generated C and casadi's virtual machine
# perform the same operations in the same order, and measured they agree bit for bit;
# another libm or compiler could differ by a few ulp. The controller's table comes from
# the resource through the plant's C reader and slopes, the VM's from Python's Polar.
RTOL = 1e-12


@pytest.mark.parametrize("name", BLOCKS)
def test_fmu_agrees_with_casadi_vm_on_random_inputs(
    block_fmu_paths: dict[str, Path], name: str
) -> None:
    """Inputs set, outputs read (with and without a doStep between): the casadi VM's
    numbers, and where the block fails, fmi2Discard with its message."""
    block = BLOCK_OF[name]()
    draw_parameters, draw_inputs = DOMAIN[name]
    rng = np.random.default_rng(20240612)
    compared = 0
    for set_index in range(3):
        parameters = {} if set_index == 0 else draw_parameters(rng)
        p = block.default_parameters()
        for key, value in parameters.items():
            p[block.parameter_names.index(key)] = value
        with _started(block_fmu_paths[name], name, **parameters) as fmu:
            for k in range(60):
                u = draw_inputs(rng)
                expected = block.evaluate(u, p)
                failed = block.failure(u, expected)
                status, y = fmu.outputs(u)
                if failed is not None:
                    assert status == DISCARD and fmu.last_message() == failed[1]
                    continue
                assert status == 0, fmu.fmu.messages
                np.testing.assert_allclose(y, expected, rtol=RTOL, atol=0.0)
                compared += 1
                if k % 5 == 0:  # outputs at the end of a step: those of the inputs held
                    fmu.fmu.step(0.01)
                    after = np.array(fmu.fmu.slave.getReal(fmu.y_vrs))
                    np.testing.assert_array_equal(after, y)
    assert compared >= 150  # the domain is the block's valid one (a few failures at most)


def test_alpha_beyond_the_polar_is_discarded_with_the_blocks_message(
    block_fmu_paths: dict[str, Path],
) -> None:
    rng = np.random.default_rng(3)
    with _started(block_fmu_paths["DiveController"], "DiveController") as fmu:
        fmu.fmu.step(0.01)
        good = _controller_inputs(rng)
        bad = good.copy()
        bad[fmu.block.inputs.index("alpha0")] = 3.0  # [rad]: alpha_model beyond +90 deg
        expected = fmu.block.evaluate(bad)
        code, text = fmu.block.failure(bad, expected)
        assert text.startswith("alpha_model = 3.") and "outside the controller's polar" in text
        status, _ = fmu.outputs(bad)
        assert status == DISCARD and fmu.last_message() == text
        # the step is refused and time does not advance; other inputs are taken again
        with pytest.raises(FMICallException) as refused:
            fmu.fmu.slave.doStep(currentCommunicationPoint=0.01, communicationStepSize=0.01)
        assert refused.value.status == DISCARD and fmu.last_message() == text
        assert fmu.fmu.slave.getRealStatus(LAST_SUCCESSFUL_TIME) == pytest.approx(0.01)
        status, y = fmu.outputs(good)
        assert status == 0 and np.allclose(y, fmu.block.evaluate(good), rtol=RTOL, atol=0.0)
        fmu.fmu.step(0.01)


def test_an_output_that_is_not_finite_is_discarded_with_the_blocks_message(
    block_fmu_paths: dict[str, Path],
) -> None:
    with _started(block_fmu_paths["DiveMonitor"], "DiveMonitor") as fmu:
        u = np.array([1.7e308, 20.0, 1000.0, 1.2, 500.0])  # sigma overflows
        expected = fmu.block.evaluate(u)
        failed = fmu.block.failure(u, expected)
        assert failed is not None and failed[1].startswith("output sigma is not finite")
        status, _ = fmu.outputs(u)
        assert status == DISCARD and fmu.last_message() == failed[1]
        assert f"alpha = {1.7e308:.17g}, airspeed = 20," in fmu.last_message()


def test_a_nan_input_is_refused_naming_it(block_fmu_paths: dict[str, Path]) -> None:
    with _started(block_fmu_paths["DiveController"], "DiveController") as fmu:
        with pytest.raises(FMICallException):
            fmu.fmu.set(alpha0=math.nan)
        assert "alpha0 = nan is not a finite number" in fmu.fmu.errors()


def test_a_singular_decoupling_matrix_is_refused(block_fmu_paths: dict[str, Path]) -> None:
    """b22 = -beta_r k_m / r_d is 0 for torque_constant = 0: its declared range (the
    WinchMotor's, exclusive minimum 0) refuses it before any evaluation."""
    block = controller_block()
    declared = next(p for p in block.parameters if p.name == "torque_constant")
    assert declared.minimum == 0.0 and declared.minimum_open
    with LoadedFmu(block_fmu_paths["DiveController"]) as fmu:
        fmu.slave.setupExperiment(startTime=0.0)
        with pytest.raises(FMICallException):
            fmu.set(torque_constant=0.0)
        assert "torque_constant = 0 is outside its admissible range (0, 1000000]" in fmu.errors()


def _with_polar(source: Path, target: Path, polar_text: str) -> Path:
    """A copy of the FMU ``source`` whose resources/polar.csv is ``polar_text``."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for item in old.infolist():
            data = old.read(item.filename)
            if item.filename == "resources/polar.csv":
                data = polar_text.encode()
            new.writestr(item, data)
    return target


def test_a_polar_of_another_knot_count_is_refused_naming_the_file_and_counts(
    block_fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    rows = "\n".join(f"{a},{0.1 * a},{0.01 + 0.001 * a * a}" for a in range(-10, 11))
    path = _with_polar(
        block_fmu_paths["DiveController"], tmp_path / "c.fmu", f"alpha_deg,cl,cd\n{rows}\n"
    )
    n_knots = controller_block().tables[0].values.size // 5
    with LoadedFmu(path) as fmu:
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode()
        with pytest.raises(FMICallException):
            fmu.slave.exitInitializationMode()
        errors = fmu.errors()
    assert "polar.csv' has 21 knots" in errors and f"a polar of {n_knots} knots" in errors


@pytest.mark.parametrize("name", BLOCKS)
def test_state_save_and_restore_reproduce_the_outputs(
    block_fmu_paths: dict[str, Path], name: str
) -> None:
    rng = np.random.default_rng(5)
    draw = DOMAIN[name][1]
    with _started(block_fmu_paths[name], name) as fmu:
        first_u = draw(rng)
        _, first = fmu.outputs(first_u)
        fmu.fmu.step(0.01)
        state = fmu.fmu.slave.getFMUstate()
        serialized = fmu.fmu.slave.serializeFMUstate(state)
        fmu.outputs(draw(rng))
        fmu.fmu.slave.setFMUstate(state)
        np.testing.assert_array_equal(np.array(fmu.fmu.slave.getReal(fmu.y_vrs)), first)
        fmu.fmu.slave.freeFMUstate(state)
        restored = fmu.fmu.slave.deSerializeFMUstate(serialized)
        fmu.outputs(draw(rng))
        fmu.fmu.slave.setFMUstate(restored)
        np.testing.assert_array_equal(np.array(fmu.fmu.slave.getReal(fmu.y_vrs)), first)
        assert fmu.fmu.slave.getRealStatus(LAST_SUCCESSFUL_TIME) == pytest.approx(0.01)
        fmu.fmu.slave.freeFMUstate(restored)


def test_input_derivatives_are_refused(block_fmu_paths: dict[str, Path]) -> None:
    with _started(block_fmu_paths["DiveReference"], "DiveReference") as fmu:
        with pytest.raises(FMICallException):
            fmu.fmu.slave.setRealInputDerivatives([fmu.fmu.vr("theta")], [1], [0.1])
        assert "theta: DiveReference is algebraic" in fmu.fmu.errors()


def test_fmpy_compile_rebuilds_a_working_controller(
    block_fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """sources/ alone (the glue, the generated casadi C, the table loader and the
    plant's polar reader) rebuild the binary; it computes the same outputs."""
    copy = fmpy_compiled_copy(block_fmu_paths["DiveController"], tmp_path)
    rng = np.random.default_rng(8)
    inputs = [_controller_inputs(rng) for _ in range(20)]
    runs = []
    for path in (block_fmu_paths["DiveController"], copy):
        with _started(path, "DiveController", mass=12.0) as fmu:
            runs.append([fmu.outputs(u)[1] for u in inputs])
    # another compiler invocation (flags differ) may reorder floating point: 1e-12 relative
    np.testing.assert_allclose(np.array(runs[0]), np.array(runs[1]), rtol=RTOL, atol=0.0)

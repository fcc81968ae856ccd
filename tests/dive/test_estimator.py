"""The wind estimator: its inversion of the planar force balance, its failures, and the
dive wired with it (``wind_source = "estimate"``) beside the dive that knows the wind."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest
from support.dive_reference import OMEGA
from support.estimator_states import measured_states
from support.gs_runs import assert_same_run, run_both

import orchestrator.cosim.native as native
from orchestrator.constants import DEG
from orchestrator.cosim.master import Master
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.dive.blocks import OUT_OF_POLAR
from orchestrator.dive.control import Reference, TrackingController
from orchestrator.dive.estimator import WindEstimator, estimator_block
from orchestrator.dive.scenarios import (
    complete_dive_scenario,
    dive_scenario_dict,
    dive_source_dict,
)
from orchestrator.dive.wind_source import ESTIMATOR_RECORD, estimator_connections
from orchestrator.errors import ScenarioError, UnitError
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar
from orchestrator.kite.model import KiteParameters
from orchestrator.paths import REPO_ROOT

needs_compiler = pytest.mark.skipif(native.find_compiler() is None, reason="no C compiler")
REFERENCE = Reference.from_paper_units(OMEGA)
ESTIMATE = {"wind_source": "estimate"}

# The estimate is exact in exact arithmetic when its assumptions hold (W_y = 0, the
# sensors noise-free, the model the plant's, α attached). What is left is the Newton
# solve (its last change of α is < 1e-12 rad: test below; bisection alone < 1e-9 rad)
# and rounding: W_e is V (cosΔα, sinΔα) with V < 60 m/s, so 1e-9 rad of α moves the
# wind by < 6e-8 m/s.
ALPHA_TOL = 1e-9  # [rad]
WIND_TOL = 1e-7  # [m/s]


def _evaluate(inputs: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    block = estimator_block()
    return np.array([block.evaluate(u, p) for u in inputs])


def test_noise_free_sensors_give_the_true_wind_and_alpha() -> None:
    """1500 states of the dive's range (θ 15–89°, θ̇ −12…2 °/s, r 380–520 m, ṙ, r̈, an
    in-plane wind of 4–16 m/s with ±3 m/s vertical, α from −2° to 12°)."""
    inputs, truth = measured_states(np.random.default_rng(16), 1500)
    y = _evaluate(inputs)
    column = dict(zip(estimator_block().outputs, y.T, strict=True))
    assert np.all(column["status"] == 0.0)
    np.testing.assert_allclose(column["alpha"], truth["alpha"], rtol=0, atol=ALPHA_TOL)
    np.testing.assert_allclose(column["wind_x"], truth["wind_x"], rtol=0, atol=WIND_TOL)
    np.testing.assert_allclose(column["wind_z"], truth["wind_z"], rtol=0, atol=WIND_TOL)
    np.testing.assert_allclose(column["airspeed"], truth["airspeed"], rtol=0, atol=WIND_TOL)
    assert np.all(column["wind_y"] == 0.0)


def test_the_estimators_model_is_its_parameters() -> None:
    """A heavier kite: the estimate from its measurements is exact with its parameters,
    and off with the default ones (the parameters reach the law)."""
    params = KiteParameters(mass=12.0, area=20.0)
    inputs, truth = measured_states(np.random.default_rng(5), 200, params)
    unit = WindEstimator("estimator")
    unit.configure({"mass": 12.0, "area": 20.0})
    right = _evaluate(inputs, unit.p)
    np.testing.assert_allclose(right[:, 0], truth["wind_x"], rtol=0, atol=WIND_TOL)
    wrong = _evaluate(inputs)
    assert np.max(np.abs(wrong[:, 0] - truth["wind_x"])) > 0.1


def test_attached_states_fit_to_rounding() -> None:
    """The converged Newton change (``residual``) is rounding."""
    block = estimator_block()
    inputs, _ = measured_states(np.random.default_rng(9), 500)
    column = dict(zip(block.outputs, _evaluate(inputs).T, strict=True))
    assert np.max(np.abs(column["residual"])) < 1e-12  # [rad]


def test_a_stalled_kite_is_estimated_as_its_attached_twin() -> None:
    """Past the force angle's peak (13.3°) a stalled α has an attached twin of the same
    force direction: the estimate is that twin, within the attached branch, valid
    (the controller flies on), and its wind is not the true one (docs/estimator.md)."""
    block = estimator_block()
    alpha_max = block.default_parameters()[block.parameter_names.index("alpha_max")]
    inputs, truth = measured_states(np.random.default_rng(7), 100, alpha_range_deg=(15.0, 21.0))
    column = dict(zip(block.outputs, _evaluate(inputs).T, strict=True))
    assert np.all(column["status"] == 0.0)
    assert np.all(column["alpha"] <= alpha_max)
    assert np.max(np.abs(column["residual"])) < 1e-12  # the twin fits the direction exactly
    assert np.median(np.abs(column["wind_x"] - truth["wind_x"])) > 0.5


def test_an_interval_beyond_the_polar_is_out_of_polar(tmp_path: Path) -> None:
    """A polar that ends at 3°: an α searched above it is the controller's status."""
    polar = read_polar(DEFAULT_POLAR)
    keep = polar.alpha <= 3.0 * DEG
    rows = "\n".join(
        f"{np.degrees(a):.6f},{cl:.9g},{cd:.9g}"
        for a, cl, cd in zip(
            polar.alpha[keep], polar.cl_knots[keep], polar.cd_knots[keep], strict=True
        )
    )
    path = tmp_path / "short.csv"
    path.write_text(f"alpha_deg,cl,cd\n{rows}\n")
    unit = WindEstimator("estimator")
    inputs, _ = measured_states(np.random.default_rng(8), 5, alpha_range_deg=(6.0, 10.0))
    unit.configure({"polar_file": str(path), "alpha_max": 10.0 * DEG})
    y = unit.block.evaluate(inputs[0], unit.p, *unit.tables)
    assert y[-1] == OUT_OF_POLAR


# ------------------------------------------------------------------ the wiring


def test_default_dive_is_the_dive_that_knows_the_wind() -> None:
    """No estimator unless asked: the default document is the one with wind_source
    'true' given but that option, and both read the wind unit."""
    default = dive_scenario_dict(REFERENCE, -2 * DEG)
    stated = dive_scenario_dict(REFERENCE, -2 * DEG, controller={"wind_source": "true"})
    assert "estimator" not in default["python_units"]
    del stated["python_units"]["controller"]["options"]["wind_source"]
    assert stated == default
    links = {(c["from"], c["to"]) for c in default["connections"]}
    assert {(f"wind.wind_{c}", f"controller.wind_{c}") for c in "xyz"} <= links


def test_estimate_wires_the_estimator_once() -> None:
    doc = dive_scenario_dict(REFERENCE, -2 * DEG, controller=ESTIMATE)
    links = [(c["from"], c["to"]) for c in doc["connections"]]
    assert set(estimator_connections()) <= set(links)
    assert not any(a.startswith("wind.") and b.startswith("controller.") for a, b in links)
    assert all(s in doc["record"]["signals"] for s in ESTIMATOR_RECORD)
    options = doc["python_units"]["estimator"]["options"]
    assert options["mass"] == KiteParameters().mass and "polar_file" in options
    again = complete_dive_scenario(copy.deepcopy(doc)).document
    assert again == doc  # completing a completed dive changes nothing


def test_a_stated_estimator_option_is_a_model_error_kept_and_noted() -> None:
    """An estimator whose air density is 5 % off the plant's: kept, named in a note."""
    rho = 1.05 * KiteParameters().rho_air
    source = dive_source_dict(REFERENCE, -2 * DEG, controller=ESTIMATE, estimator={"rho_air": rho})
    setup = complete_dive_scenario(source)
    assert setup.document["python_units"]["estimator"]["options"]["rho_air"] == rho
    assert any("estimator.options.rho_air" in note for note in setup.notes)


def test_dive_toml_takes_the_estimator() -> None:
    """The scenario file's own wind connections are replaced, not doubled."""
    path = REPO_ROOT / "scenarios" / "dive.toml"
    doc = tomllib.loads(path.read_text())
    doc["python_units"]["controller"]["options"]["wind_source"] = "estimate"
    done = complete_dive_scenario(doc, path).document
    into = [c["from"] for c in done["connections"] if c["to"].startswith("controller.wind_")]
    assert into == [f"estimator.wind_{c}" for c in "xyz"]
    parse_scenario(done, path)


@pytest.mark.parametrize("value", ["truth", 1, "Estimate"])
def test_bad_wind_source_is_refused_naming_key_and_value(value: object) -> None:
    doc = dive_scenario_dict(REFERENCE, -2 * DEG)
    doc["python_units"]["controller"]["options"]["wind_source"] = value
    with pytest.raises(ScenarioError, match="controller.options.wind_source") as exc:
        complete_dive_scenario(doc)
    assert repr(value) in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(UnitError, match="wind_source"):
        TrackingController("controller").configure({"wind_source": value})


# ------------------------------------------------------------------ dives


@needs_compiler
def test_calm_dive_estimates_the_wind_it_flies_in(fmu_paths: dict[str, Path]) -> None:
    """Without turbulence W_y = 0 and every assumption holds: the estimate is the wind
    unit's wind and the plant's α at every point, and the dive is the one that knows the
    wind. The bound is the loop solve's: T and r̈ are consistent to its tolerance
    (scaled residual 1e-10, ~1e-7 N of ~1 kN), which moves α by ~1e-10 rad."""
    knows = dive_scenario_dict(REFERENCE, -2 * DEG)
    measures = dive_scenario_dict(REFERENCE, -2 * DEG, controller=ESTIMATE)
    with Master(parse_scenario(knows)) as master:
        true = master.run(progress=False)
    with Master(parse_scenario(measures)) as master:
        est = master.run(progress=False)
    assert est.status == true.status == "completed"
    d = est.data
    np.testing.assert_allclose(d["estimator.wind_x"], 10.0, rtol=0, atol=1e-6)
    np.testing.assert_allclose(d["estimator.wind_z"], 0.0, rtol=0, atol=1e-6)
    np.testing.assert_allclose(d["estimator.alpha"], d["kite.alpha"], rtol=0, atol=1e-8)
    # the controller's inputs differ by the loop's tolerance, so the dives by as little
    for signal in ("kite.theta", "winch.tether_length"):
        np.testing.assert_allclose(d[signal], true.data[signal], rtol=0, atol=1e-6)


@needs_compiler
def test_turbulent_dive_with_the_estimator_on_the_kernel_is_the_python_dive(
    fmu_paths: dict[str, Path],
) -> None:
    """The estimator inside the kite-winch-controller loop: every record, the Newton
    statistics and the end identical on both paths; under lateral gusts (W_y ≠ 0, not
    observable in the plane) the estimate stays within a few cm/s of the wind while the
    kite flies attached (this dive ends near stall, where it does not)."""
    doc = dive_scenario_dict(
        REFERENCE, -2 * DEG, intensity_factor=0.11, seed=1, controller=ESTIMATE
    )
    fast, slow = run_both(parse_scenario(doc))
    assert_same_run(fast, slow)
    assert fast.metadata["loops"][0]["units"] == ["kite", "winch", "controller", "estimator"]
    d = fast.data
    error = np.abs(d["estimator.wind_x"] - 10.0 - d["wind.turbulence_x"])
    attached = d["kite.alpha"] < 13.0 * DEG  # below the force angle's peak
    assert attached.mean() > 0.5 and 0.0 < error[attached].max() < 0.05

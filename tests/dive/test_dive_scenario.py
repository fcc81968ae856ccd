"""The dive as a user's scenario: the shipped ``scenarios/dive.toml`` is what
``kitecosim dive`` builds; the kite's parameters are stated once and reach the controller's
model and the start state; a dive's outcome is told honestly."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support.dive_reference import OMEGA

from orchestrator.constants import DEG
from orchestrator.cosim.master import Master
from orchestrator.cosim.results import RunResult
from orchestrator.cosim.scenario import parse_scenario
from orchestrator.dive.blocks import kite_parameter_values
from orchestrator.dive.control import Reference, quasi_steady_alpha0
from orchestrator.dive.outcome import (
    DR_ERROR_BOUND,
    DTHETA_ERROR_BOUND,
    LIMITED_FRACTION_BOUND,
    dive_outcome,
    is_completed,
)
from orchestrator.dive.scenarios import (
    DERIVED,
    complete_dive_scenario,
    dive_metrics,
    dive_scenario_dict,
    dive_source_dict,
    is_dive_scenario,
)
from orchestrator.errors import ScenarioError
from orchestrator.kite.aero.polar import DEFAULT_POLAR
from orchestrator.kite.model import KiteParameters
from orchestrator.kite.scenario_parameters import (
    kite_parameter_keys,
    kite_parameters_from_units,
    nominal_wind_from_units,
    wind_profile_from_units,
)
from orchestrator.kite.wind_profile import WindProfile
from orchestrator.paths import REPO_ROOT

DIVE_TOML = REPO_ROOT / "scenarios" / "dive.toml"
REFERENCE = Reference.from_paper_units(OMEGA)


def _get(doc: dict, dotted: str) -> object:
    node: object = doc
    for part in dotted.split("."):
        node = node[part]  # type: ignore[index]
    return node


# ------------------------------------------------------------ the shipped scenario


def test_the_shipped_dive_is_what_kitecosim_dive_builds_by_default() -> None:
    """``scenarios/dive.toml`` states the dive ``kitecosim dive`` runs without options (the
    optimiser's Ω of the (-2°, 6°) row, μ = 0, seed 0) key for key, every value to the bit:
    when the optimiser, the FMUs' defaults or the dive's wiring change, this fails and the
    file is brought in step (its values are the ones printed in the failure)."""
    from orchestrator.cli.dive_setup import DEFAULT_ROW_DEG, reference_for

    reference, optimised = reference_for(None, None, None)
    built = dive_source_dict(reference, math.radians(DEFAULT_ROW_DEG[0]))
    shipped = tomllib.loads(DIVE_TOML.read_text())
    assert shipped.pop("description")  # the user's text, which the builder has not
    assert (DIVE_TOML.parent / shipped.pop("system")).resolve() == Path(built.pop("system"))
    polar = shipped["python_units"]["controller"]["options"].pop("polar_file")
    assert (DIVE_TOML.parent / polar).resolve() == Path(
        built["python_units"]["controller"]["options"].pop("polar_file")
    )
    assert shipped == built
    assert optimised["sigma_ref_deg"] == DEFAULT_ROW_DEG[1]


def test_a_dive_scenario_is_recognised_by_its_units() -> None:
    assert is_dive_scenario(tomllib.loads(DIVE_TOML.read_text()))
    open_loop = tomllib.loads((REPO_ROOT / "scenarios" / "open_loop_reel_in.toml").read_text())
    assert not is_dive_scenario(open_loop)
    old_names = dive_source_dict(REFERENCE, -2 * DEG)  # scenario files of kitecosim < 0.1
    old_names["python_units"]["controller"]["class"] = "orchestrator.control:TrackingController"
    assert is_dive_scenario(old_names)
    no_monitor = dive_source_dict(REFERENCE, -2 * DEG)
    del no_monitor["python_units"]["monitor"]
    assert not is_dive_scenario(no_monitor)


# ------------------------------------------------------------ parameters stated once


def test_the_plant_parameters_are_read_where_the_fmus_read_them() -> None:
    units = {
        "kite": {"parameters": {"mass": 10, "theta_start_deg": 70.0}},
        "winch": {"parameters": {"inertia": 3.5}},
        "wind": {"parameters": {"wind_nominal": 12.0}},
    }
    params = kite_parameters_from_units(units)
    expected = dataclasses.replace(KiteParameters(), mass=10.0, drum_inertia=3.5)
    assert params == expected  # the other nine: the FMUs' declared defaults
    assert nominal_wind_from_units(units) == 12.0
    assert nominal_wind_from_units({}) == 10.0
    assert kite_parameters_from_units(None) == KiteParameters()
    assert kite_parameter_keys()["drum_inertia"] == "units.winch.parameters.inertia"


@pytest.mark.parametrize(
    ("units", "key"),
    [
        ({"kite": {"parameters": {"mass": 0.0}}}, "units.kite.parameters.mass"),
        ({"kite": {"parameters": {"mass": "heavy"}}}, "units.kite.parameters.mass"),
        ({"winch": {"parameters": {"inertia": math.inf}}}, "units.winch.parameters.inertia"),
        ({"wind": {"parameters": {"wind_nominal": -1.0}}}, "units.wind.parameters.wind_nominal"),
    ],
)
def test_a_bad_plant_parameter_is_named_by_its_key(units: dict, key: str) -> None:
    with pytest.raises(ScenarioError, match=rf"s\.toml: {key}: "):
        kite_parameters_from_units(units, "s.toml")
        nominal_wind_from_units(units, "s.toml")


def test_the_kite_reaches_the_controller_the_start_and_the_monitor() -> None:
    """A 10 kg kite in a 12 m/s wind, stated once in the plant's tables: the completed
    scenario gives the controller's model those values, and starts the kite at θ̄ on its
    reference with the α0 that holds θ̈ = 0 for that kite and wind (not the 7 kg one)."""
    heavy = dataclasses.replace(KiteParameters(), mass=10.0)
    source = dive_source_dict(REFERENCE, -2 * DEG, params=heavy, wind_nominal=12.0)
    assert "mass" not in source["python_units"]["controller"]["options"]  # stated once
    setup = complete_dive_scenario(source)
    doc = setup.document
    assert (setup.params, setup.wind_nominal, setup.notes) == (heavy, 12.0, ())
    options = doc["python_units"]["controller"]["options"]
    assert {k: options[k] for k in kite_parameter_values(heavy)} == kite_parameter_values(heavy)
    assert doc["python_units"]["monitor"]["options"]["wind_nominal"] == 12.0
    kite, winch = doc["units"]["kite"]["parameters"], doc["units"]["winch"]["parameters"]
    dtheta, _, dr, _ = REFERENCE.evaluate(REFERENCE.theta_start)
    assert (kite["theta_start"], kite["dtheta_start"], winch["speed_start"]) == (
        REFERENCE.theta_start,
        dtheta,
        dr,
    )
    alpha0 = quasi_steady_alpha0(REFERENCE, 500.0, 12.0, DEFAULT_POLAR, heavy)
    assert kite["alpha0_start"] == alpha0
    # the 7 kg kite in 10 m/s needs another α0: the start follows the parameters
    assert abs(alpha0 - quasi_steady_alpha0(REFERENCE)) > 0.5 * DEG
    for key in DERIVED:  # every derived key is there (KeyError otherwise)
        _get(doc, key)
    assert complete_dive_scenario(doc).document == doc  # completing twice changes nothing


def test_a_derived_key_the_scenario_states_is_kept_and_named() -> None:
    """A perturbed start or a controller model that is not the plant's is the user's choice:
    kept, and named in a note with the value it would have had."""
    source = dive_source_dict(REFERENCE, -2 * DEG)
    source["units"]["kite"]["parameters"]["alpha0_start"] = 0.0
    source["units"]["kite"]["parameters"]["mass"] = 10.0
    source["python_units"]["controller"]["options"]["mass"] = 7.0
    setup = complete_dive_scenario(source)
    assert setup.document["units"]["kite"]["parameters"]["alpha0_start"] == 0.0
    assert setup.document["python_units"]["controller"]["options"]["mass"] == 7.0
    assert len(setup.notes) == 2
    assert setup.notes[0].startswith("units.kite.parameters.alpha0_start = 0.0 is kept")
    assert setup.notes[1].startswith(
        "python_units.controller.options.mass = 7.0 is kept; derived, it would be 10.0"
    )


def test_a_dive_records_what_its_metrics_read(tmp_path: Path) -> None:
    source = dive_source_dict(REFERENCE, -2 * DEG)
    source["record"]["signals"] = ["kite.x", "kite.theta"]
    setup = complete_dive_scenario(source, tmp_path / "s.toml")
    signals = setup.document["record"]["signals"]
    assert signals[:2] == ["kite.x", "kite.theta"] and "monitor.dive_status" in signals
    assert setup.notes[-1].startswith("record.signals: added kite.dtheta, ")


def test_a_relative_polar_is_beside_the_scenario_and_a_missing_one_named(tmp_path: Path) -> None:
    source = dive_source_dict(REFERENCE, -2 * DEG)
    source["python_units"]["controller"]["options"]["polar_file"] = "polar.csv"
    with pytest.raises(ScenarioError, match="python_units.controller.options.polar_file"):
        complete_dive_scenario(source, tmp_path / "s.toml")
    (tmp_path / "polar.csv").write_text(DEFAULT_POLAR.read_text())
    complete_dive_scenario(source, tmp_path / "s.toml")


def test_a_heavier_kite_stated_once_flies_the_same_reference(fmu_paths: dict[str, Path]) -> None:
    """A 10 kg kite where the controller's model and the start α0 are the 7 kg kite's (what
    ``mass = 10`` in ``[units.kite.parameters]`` gave before it was stated once) pins its
    motor and loses the reel speed: flagged. Stated once, the same reference flies to its
    end as designed (errors of the start transient and of a free first-order reel loop:
    below 0.1 °/s and 0.01 m/s, as for the 7 kg kite, and no input on a limit)."""
    heavy = dataclasses.replace(KiteParameters(), mass=10.0)
    results = {}
    mismatched = dive_scenario_dict(REFERENCE, -2 * DEG)  # completed for 7 kg
    mismatched["units"]["kite"]["parameters"]["mass"] = 10.0
    for name, doc in (
        ("mismatched", mismatched),
        ("stated once", dive_scenario_dict(REFERENCE, -2 * DEG, params=heavy)),
    ):
        with Master(parse_scenario(doc)) as master:
            result = master.run(progress=False)
        results[name] = (dive_metrics(result), result)
    metrics, result = results["mismatched"]
    assert metrics["status"] == "completed_untracked", result.reason
    assert metrics["dr_error_max_mps"] > DR_ERROR_BOUND
    metrics, result = results["stated once"]
    assert metrics["status"] == "completed", result.reason
    assert metrics["dtheta_error_max_degps"] < 0.1 and metrics["dr_error_max_mps"] < 0.01
    assert metrics["limited_fraction"] == 0.0
    assert result.end_values["winch.tether_length"] == pytest.approx(400.0, abs=0.05)


# ------------------------------------------------------------ honest outcomes


def fake_dive(
    status: str = "completed",
    end_code: float = 4.0,
    dr_error: float = 0.0,
    dtheta_error: float = 0.0,
    limited: float = 0.0,
    points: int = 101,
) -> RunResult:
    """A 100 s dive of constant signals; ``limited`` is the share of points on a limit."""
    t = np.linspace(0.0, 100.0, points)
    on_limit = np.zeros(points)
    on_limit[: round(limited * points)] = 1.0
    status_signal = np.zeros(points)
    status_signal[-1] = end_code
    frame = pd.DataFrame(
        {
            "time": t,
            "winch.power_electric": np.full(points, -1e3),
            "kite.theta": np.full(points, 0.1),
            "monitor.sigma": np.full(points, 6 * DEG),
            "kite.tension": np.full(points, 1e3),
            "kite.alpha": np.zeros(points),
            "controller.dtheta_error": np.full(points, -dtheta_error),
            "controller.dr_error": np.full(points, -dr_error),
            "wind.turbulence_norm": np.zeros(points),
            "controller.guard": np.zeros(points),
            "controller.limited": on_limit,
            "monitor.dive_status": status_signal,
        }
    )
    return RunResult(data=frame, status=status)


def test_a_completion_within_its_bounds_stays_completed_and_has_its_cycle_power() -> None:
    run = fake_dive(dr_error=0.9 * DR_ERROR_BOUND, dtheta_error=0.9 * DTHETA_ERROR_BOUND)
    metrics = dive_metrics(run)
    assert metrics["status"] == "completed" and not dive_outcome(run).flags
    # eq. (7): (750 kJ - 100 kJ) / (50 s + 100 s)
    assert metrics["P_cyc_kW"] == pytest.approx(650.0 / 150.0, rel=1e-12)
    assert metrics["dt_p_s"] == 100.0


@pytest.mark.parametrize(
    ("signals", "status", "flag"),
    [
        ({"dr_error": 2 * DR_ERROR_BOUND}, "completed_untracked", "max |dr - dr_ref| = 2.00"),
        (
            {"dtheta_error": 1.2 * DTHETA_ERROR_BOUND},
            "completed_untracked",
            "max |dtheta - dtheta_ref| = 6.00 deg/s",
        ),
        ({"limited": 2 * LIMITED_FRACTION_BOUND}, "completed_limited", "on a limit 20 %"),
        (
            {"limited": 0.5, "dr_error": 11.0},  # the cause and its consequence: untracked
            "completed_untracked",
            "max |dr - dr_ref| = 11.00",
        ),
    ],
)
def test_a_completion_off_its_reference_is_flagged(signals: dict, status: str, flag: str) -> None:
    run = fake_dive(**signals)
    outcome = dive_outcome(run)
    assert outcome.status == status and is_completed(status)
    assert flag in outcome.flags[0]
    assert dive_metrics(run)["status"] == status
    assert math.isfinite(dive_metrics(run)["P_cyc_kW"])  # it did reel in: energy is real


@pytest.mark.parametrize(
    ("status", "end_code"),
    [("collapsed", 1.0), ("slack", 2.0), ("error", 0.0), ("completed", 0.0)],
)
def test_a_maneuver_that_did_not_complete_has_no_cycle_power(status: str, end_code: float) -> None:
    """A stop of eq. (13), an error, or the stop time reached while still flying (the core's
    ``completed``): no P_cyc and no Δt_p, whatever the flags; pandas' mean skips them."""
    run = fake_dive(status, end_code, limited=0.5)
    metrics = dive_metrics(run)
    assert metrics["status"] == status  # not relabelled: only a finished maneuver is
    assert math.isnan(metrics["P_cyc_kW"]) and math.isnan(metrics["dt_p_s"])
    assert dive_outcome(run).flags  # still told
    records = pd.DataFrame([metrics, dive_metrics(fake_dive())])
    assert records["P_cyc_kW"].mean() == pytest.approx(650.0 / 150.0, rel=1e-12)


# ------------------------------------------------------------ under wind shear


START_HEIGHT = 500.0 * math.cos(REFERENCE.theta_start)
LOG = WindProfile(kind="log", roughness_length=0.1).scaled_to(START_HEIGHT, 10.0)


def test_a_profile_is_stated_as_the_wind_units_parameters_and_read_back() -> None:
    source = dive_source_dict(REFERENCE, -2 * DEG, wind_profile=LOG)
    stated = source["units"]["wind"]["parameters"]
    assert {k: stated[k] for k in LOG.fmu_parameters()} == LOG.fmu_parameters()
    assert wind_profile_from_units(source["units"]) == LOG
    constant = dive_source_dict(REFERENCE, -2 * DEG, wind_profile=WindProfile.constant(10.0))
    assert constant == dive_source_dict(REFERENCE, -2 * DEG)  # the constant: as before


def test_a_sheared_dive_starts_in_the_wind_at_its_start_height() -> None:
    setup = complete_dive_scenario(dive_source_dict(REFERENCE, -2 * DEG, wind_profile=LOG))
    assert setup.wind_profile == LOG
    assert setup.wind_nominal == LOG.speed(START_HEIGHT)  # 10 m/s to rounding
    assert setup.wind_nominal == pytest.approx(10.0, rel=1e-15)
    doc = setup.document
    assert _get(doc, "python_units.monitor.options.wind_nominal") == setup.wind_nominal
    alpha0 = quasi_steady_alpha0(
        REFERENCE, 500.0, setup.wind_nominal, DEFAULT_POLAR, KiteParameters()
    )
    assert _get(doc, "units.kite.parameters.alpha0_start") == alpha0


@pytest.mark.parametrize(
    ("wind", "key"),
    [
        ({"wind_profile": 3}, "units.wind.parameters.wind_profile"),
        ({"wind_profile": 1, "roughness_length": 12.0}, "units.wind.parameters.reference_height"),
        ({"wind_profile": 2, "shear_exponent": -1.0}, "units.wind.parameters.shear_exponent"),
    ],
)
def test_a_bad_profile_parameter_is_named_by_its_key(wind: dict, key: str) -> None:
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        wind_profile_from_units({"wind": {"parameters": wind}})


def test_a_sheared_dive_flies_in_the_fmus_mean_wind(fmu_paths: dict[str, Path]) -> None:
    """Without turbulence the wind unit's W_n(h) is the Python profile at the kite's height
    (held per 0.01 s sample: the height of the step before), and the tether is reeled in."""
    doc = dive_scenario_dict(REFERENCE, -2 * DEG, wind_profile=LOG)
    doc["record"]["signals"] += ["wind.wind_x", "wind.wind_mean"]
    with Master(parse_scenario(doc)) as master:
        result = master.run(progress=False)
    assert result.status == "completed", result.reason
    data = result.data
    # row 0 is the wind unit's initialisation, at its start altitude (171 m, not yet the
    # kite's 171.01 m); each later sample reads the kite's height of the step before
    assert data["wind.wind_mean"].iloc[0] == LOG.speed(171.0)
    assert data["wind.wind_mean"].iloc[1] == LOG.speed(data["kite.z"].iloc[0])
    np.testing.assert_array_equal(data["wind.wind_x"], data["wind.wind_mean"])  # μ = 0
    # sampled at the height of the previous step; the kite moves < 0.1 m per step
    expected = LOG.speed(np.maximum(data["kite.z"].to_numpy(), 10.0))
    np.testing.assert_allclose(data["wind.wind_mean"], expected, rtol=1e-3)

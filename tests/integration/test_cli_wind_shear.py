"""The wind-shear options of the analysis verbs (orchestrator/cli/wind_options.py)."""

from __future__ import annotations

import json
import math

import pytest
from support.cli_process import run_cli, run_cli_in_process

from orchestrator.constants import DEG
from orchestrator.dive.optimizer import PassivePhaseSpec, optimize
from orchestrator.kite.wind_profile import WindProfile

ROW = ("--alpha-crit-deg", "-2", "--sigma-ref-deg", "6")


def test_optimize_under_a_log_profile_at_the_start_height_is_the_api_optimum() -> None:
    out = run_cli_in_process(
        "optimize",
        *ROW,
        "--json",
        "--wind-profile",
        "log",
        "--roughness-length",
        "0.1",
        "--wind-height",
        "start",
    )
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    start = 500.0 * math.cos(70.0 * DEG)
    profile = WindProfile(kind="log", roughness_length=0.1).scaled_to(start, 10.0)
    res = optimize(-2 * DEG, 6 * DEG, spec=PassivePhaseSpec().with_wind_profile(profile))
    assert got["P_cyc_kW"] == res.p_cyc / 1e3  # the same spec, the same solve
    # the reference file names the wind it was planned for (`dive --reference` checks it)
    assert got["plant"] == {
        "units.wind.parameters.wind_nominal": profile.reference_speed,
        "units.wind.parameters.wind_profile": 1.0,
    }


def test_flat_power_law_option_gives_the_constant_optimum() -> None:
    flat = run_cli_in_process(
        "optimize", *ROW, "--json", "--wind-profile", "power", "--shear-exponent", "0"
    )
    constant = run_cli_in_process("optimize", *ROW, "--json")
    got, want = json.loads(flat.stdout), json.loads(constant.stdout)
    assert got.pop("plant") == {
        "units.wind.parameters.wind_profile": 2.0,
        "units.wind.parameters.shear_exponent": 0.0,
    }
    assert got == want


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--wind-profile", "log", "--roughness-length", "-1"], "--roughness-length -1.0: must"),
        (["--wind-profile", "log", "--roughness-length", "20"], "--roughness-length 20.0: must"),
        (["--shear-exponent", "0.2"], "--shear-exponent 0.2: needs --wind-profile power"),
        (["--wind-profile", "log", "--shear-exponent", "0.2"], "needs --wind-profile power"),
        (["--wind-profile", "power", "--shear-exponent", "-1"], "--shear-exponent -1.0: must"),
        (["--wind-profile", "power", "--wind-height", "x"], "--wind-height 'x': must be"),
        (["--wind-height", "start"], "--wind-height 'start': needs --wind-profile"),
        (["--wind-profile", "linear"], "--wind-profile 'linear': must be one of constant, log"),
    ],
)
def test_bad_wind_options_are_one_line_and_exit_2(args: list[str], message: str) -> None:
    out = run_cli("optimize", *ROW, *args)
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and message in lines[0]


@pytest.mark.parametrize("verb", ["equilibria", "maps", "table1", "robustness"])
def test_every_verb_with_the_options_refuses_a_bad_profile(verb: str) -> None:
    out = run_cli(verb, "--wind-profile", "log", "--roughness-length", "0")
    assert out.returncode == 2
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "--roughness-length 0.0: must be finite and > 0" in lines[0]

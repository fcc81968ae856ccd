"""The dive as an SSP system: ``kitecosim dive --export DIR``, run by libcosim and Ecos.

One export of the main job's dive, the row (α∘, σ_ref) = (−2°, 6°) in turbulence
(μ = 11 %, seed 1), at a 1 ms communication step (:data:`STEP`), is made once for the
module (the CLI in-process). Then:

1. ``systems/dive/SystemStructure.ssd`` is what :mod:`orchestrator.dive.export`
   writes (the committed file is generated, not kept by hand);
2. the exported ``.ssd`` loads unchanged in our reader, with every component inside
   DIR and the values the dive sets bound (Ω in SI, the start state, μ, the wind's
   derived seed), and its DefaultExperiment covers the dive;
3. our master's run of the exported system (``DIR/results.csv``) is the dive of the
   Python blocks: the same laws, evaluated by the block FMUs;
4. libcosim (in a subprocess, ``bench/dive_external.py``) loads DIR unchanged and
   flies the dive within 0.5° in θ and 1.0 m in r of ``results.csv`` until our run's
   end, the issue's bounds; so does Ecos where ecospy is installed.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cli.main import main
from orchestrator.cosim.assembly import derive_seed
from orchestrator.cosim.results import read_results
from orchestrator.cosim.ssp import read_ssd
from orchestrator.dive.export import DIVE_SYSTEM, committed_system_text
from orchestrator.paths import REPO_ROOT

ROW = ("-2", "6")
MU_PCT, SEED = 11.0, 1
# [s] the communication step: libcosim and Ecos delay every connection by one step, which
# costs 2.3° in θ and 2.7 m in r at the dive's usual 10 ms and a tenth of that at 1 ms
STEP = 0.001
BENCH = REPO_ROOT / "bench" / "dive_external.py"
THETA_BOUND_DEG, R_BOUND_M = 0.5, 1.0  # the bounds
COMPONENTS = {
    "kite": "KitePlant.fmu",
    "winch": "WinchMotor.fmu",
    "wind": "DrydenWind.fmu",
    "reference": "DiveReference.fmu",
    "controller": "DiveController.fmu",
    "monitor": "DiveMonitor.fmu",
}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def exported(fmu_paths: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The main job's dive run (``run``) and exported (``export``) once, and the sha256
    of the exported ``.ssd`` as written."""
    work = tmp_path_factory.mktemp("dive_export")
    run, export = work / "run", work / "export"
    code = main(
        [
            "dive",
            "--alpha-crit-deg",
            ROW[0],
            "--sigma-ref-deg",
            ROW[1],
            "--mu-pct",
            str(MU_PCT),
            "--seed",
            str(SEED),
            "--set",
            f"run.step={STEP}",
            "--out",
            str(run),
            "--export",
            str(export),
            "--no-plot",
            "--quiet",
        ]
    )
    assert code == 0
    return {"run": run, "export": export, "ssd_sha256": sha256(export / "SystemStructure.ssd")}


def test_exported_system_loads_in_our_reader_with_the_dive_bound(
    exported: dict,
) -> None:
    folder = exported["export"]
    system = read_ssd(folder)
    for name, fmu in COMPONENTS.items():
        assert system.components[name] == (folder / "fmus" / fmu).resolve()
        assert system.components[name].is_file()
    summary = json.loads((exported["run"] / "summary.json").read_text())
    omega = summary["dive"]["omega"]
    reference = system.parameters["reference"]
    # Ω in SI, bit for bit what the reference unit of the dive computed
    assert reference["gamma_theta"] == math.radians(omega["gamma_theta_degps"])
    assert reference["mu_theta"] == omega["mu_theta_per_s"]
    assert reference["gamma_r"] == omega["gamma_r_mps"]
    assert reference["mu_r"] == pytest.approx(omega["mu_r_mps_per_deg"] * 180 / math.pi, 1e-15)
    # the start state: on the reference at θ̄, r = 500 m
    kite, winch = system.parameters["kite"], system.parameters["winch"]
    assert kite["theta_start"] == reference.get("theta_start", math.radians(70.0))
    assert kite["dtheta_start"] == reference["gamma_theta"]  # θ̇_ref(θ̄) = γ_θ
    assert "alpha0_start" in kite
    assert winch["length_start"] == 500.0
    assert winch["speed_start"] == reference["gamma_r"]  # ṙ_ref(θ̄) = γ_r
    wind = system.parameters["wind"]
    assert wind["intensity_factor"] == MU_PCT / 100.0
    assert wind["seed"] == derive_seed(SEED, "wind")  # what the master gave the wind unit
    # α∘ = -2° is the monitor FMU's default: bound only where it differs
    alpha_crit = system.parameters.get("monitor", {}).get("alpha_crit", math.radians(-2.0))
    assert alpha_crit == math.radians(float(ROW[0]))
    ours = read_results(folder)
    end = float(ours["time"].iloc[-1])
    assert system.start_time == 0.0
    assert system.stop_time == pytest.approx(end + STEP, abs=1e-9)  # covers the dive
    # our run loaded the file as it was written
    assert sha256(folder / "SystemStructure.ssd") == exported["ssd_sha256"]


def test_exported_system_run_is_the_dive_of_the_python_blocks(
    exported: dict,
) -> None:
    """The block FMUs evaluate the blocks' own functions: the dive is the same.

    1e-9 rad and 1e-9 m: the Python path and the FMU path compute every block with the
    same casadi-generated arithmetic; what may differ is the compiler's contraction of
    a few operations, far below these bounds over a 36 s dive.
    """
    ours = read_results(exported["export"])
    python = read_results(exported["run"])
    summary = json.loads((exported["export"] / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert "monitor.dive_status" in summary["reason"]
    assert len(ours) == len(python)
    for signal in ("kite.theta", "winch.tether_length"):
        np.testing.assert_allclose(
            ours[signal].to_numpy(), python[signal].to_numpy(), rtol=0, atol=1e-9
        )


HAVE = {
    tool: importlib.util.find_spec(module) is not None
    for tool, module in (
        ("libcosim", "libcosimpy"),
        ("ecos", "ecospy"),
    )
}


@pytest.fixture(scope="module")
def figures(exported: dict, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """``bench/dive_external.py`` on the export, once: every installed tool (each in a
    subprocess of its own) and our master in libcosim's mode."""
    tools = [tool for tool, present in HAVE.items() if present]
    if not tools:
        pytest.skip("neither libcosimpy nor ecospy is installed")
    out = tmp_path_factory.mktemp("external") / "figures.json"
    command = [sys.executable, str(BENCH), str(exported["export"]), "--tools", *tools, "jacobi"]
    proc = subprocess.run(
        [*command, "--json", str(out)], capture_output=True, text=True, timeout=300
    )
    print(proc.stdout)
    assert out.exists(), proc.stderr[-3000:]
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    return json.loads(out.read_text())


def check_bounds(row: dict, exported: dict) -> None:
    end = float(read_results(exported["export"])["time"].iloc[-1])
    assert row["until_s"] == pytest.approx(end, abs=1e-9)  # compared until our run's end
    assert row["theta_deg"] <= THETA_BOUND_DEG
    assert row["r_m"] <= R_BOUND_M


@pytest.mark.skipif(not HAVE["libcosim"], reason="libcosimpy is not installed")
def test_libcosim_flies_the_exported_dive_within_the_bounds(exported: dict, figures: dict) -> None:
    """libcosim tears the tension loop and delays every connection by a step. Our master
    in the same mode on the same system gives its run exactly (1e-12: the same FMU
    binaries called in the same order): the deviation from results.csv is the
    algorithm's, not a difference of system."""
    check_bounds(figures["libcosim"], exported)
    same = figures["libcosim_vs_jacobi"]
    assert same["theta_deg"] <= math.degrees(1e-12) and same["r_m"] <= 1e-12


@pytest.mark.skipif(not HAVE["ecos"], reason="ecospy is not installed")
def test_ecos_flies_the_exported_dive_within_the_bounds(exported: dict, figures: dict) -> None:
    check_bounds(figures["ecos"], exported)


def test_committed_dive_system_is_the_generated_one(fmu_paths: dict[str, Path]) -> None:
    """Regenerate with ``python -m orchestrator.dive.export`` when this fails."""
    assert DIVE_SYSTEM.read_text(encoding="utf-8") == committed_system_text()
    system = read_ssd(DIVE_SYSTEM)
    assert list(system.components) == list(COMPONENTS)
    assert not system.parameters  # a scenario gives the values

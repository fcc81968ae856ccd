"""The lateral step gust of a 3-D dive (issue 16's must-show): W_y stepping 0 → 2 m/s
during the dive on KitePlant3D (:func:`~orchestrator.dive.scenarios.fly_in_3d`), with the
roll controller and without it; ``kitecosim figure gust-3d`` draws it,
``tests/dive/test_dive_3d.py`` checks that φ is back within 1° in under 10 s."""

from __future__ import annotations

import copy
import math

import numpy as np

from orchestrator.dive.control import Reference
from orchestrator.dive.scenarios import complete_dive_scenario, dive_source_dict, is_3d_dive
from orchestrator.errors import ScenarioError
from orchestrator.kite.parameters import real_start


def with_lateral_step_gust(doc: dict, time: float, speed: float) -> dict:
    """A 3-D dive document with the lateral wind W_y stepping 0 → ``speed`` [m/s] at
    ``time`` [s] (within one communication step), in place of the wind unit's W_y, at the
    kite and at the tracking controller (which reads the wind the kite flies in). The
    recorded ``gust.wind_y`` is the step. A copy.

    Raises
    ------
    ScenarioError
        ``doc`` is not a 3-D dive, or it has turbulence (whose W_y the step would replace).
    """
    if not is_3d_dive(doc):
        raise ScenarioError("<scenario>", "python_units.roll", "a lateral gust needs a 3-D dive")
    wind = doc.get("units", {}).get("wind", {}).get("parameters", {})
    if float(wind.get("intensity_factor", real_start("DrydenWind", "intensity_factor"))) != 0.0:
        raise ScenarioError(
            "<scenario>",
            "units.wind.parameters.intensity_factor",
            "must be 0: the step gust replaces the turbulence's lateral component",
        )
    out = copy.deepcopy(doc)
    replaced = {"kite.wind_y", "controller.wind_y"}
    out["connections"] = [
        c for c in out["connections"] if not (c["from"] == "wind.wind_y" and c["to"] in replaced)
    ]
    out["connections"] += [{"from": "gust.wind_y", "to": to} for to in sorted(replaced)]
    step = float(out["run"]["step"])
    out["python_units"]["gust"] = {
        "class": "piecewise_linear",
        "options": {"times": [0.0, time, time + step], "values": {"wind_y": [0.0, 0.0, speed]}},
    }
    out["record"]["signals"] = [*out["record"]["signals"], "gust.wind_y"]
    return out


def without_roll_control(doc: dict) -> dict:
    """A 3-D dive document with the roll controller's output left unconnected: the kite
    flies at ψ = 0 (KitePlant3D's start value), the roll unit still records what it would
    command. The uncontrolled reference of the gust figure. A copy."""
    out = copy.deepcopy(doc)
    out["connections"] = [c for c in out["connections"] if c["to"] != "kite.roll_angle"]
    return out


#: the gust figure's dive (``kitecosim figure gust-3d``, ``tests/dive/test_dive_3d.py``):
#: the row (α∘, σ_ref) [deg] (θ̲ = 22°, far from the zenith, and σ_ref = 6° leaves the
#: margin in α that the gust's Δα takes: at (−2°, 3°) or (−2°, 4°) the gust alone
#: collapses the dive), the gust's time [s] and W_y [m/s] (issue 16's 2 m/s)
GUST_ROW_DEG, GUST_TIME, GUST_SPEED = (-3.0, 6.0), 4.0, 2.0


def lateral_gust_documents(reference: Reference, alpha_crit: float) -> dict[str, dict]:
    """The 3-D dive of ``reference`` and α∘ [rad] with the lateral step gust
    (:data:`GUST_TIME`, :data:`GUST_SPEED`, :func:`with_lateral_step_gust`), completed:
    ``"roll controller"`` and the uncontrolled kite ``"psi = 0"``
    (:func:`without_roll_control`)."""
    source = dive_source_dict(reference, alpha_crit, plant="3d")
    doc = complete_dive_scenario(with_lateral_step_gust(source, GUST_TIME, GUST_SPEED)).document
    return {"roll controller": doc, "psi = 0": without_roll_control(doc)}


def lateral_gust_figures(result: object) -> dict[str, float]:
    """What the gust figure reports of a run of :func:`lateral_gust_documents`:
    ``phi_peak_deg`` max |φ| [deg], ``phi_late_deg`` max |φ| from 10 s after the gust to
    the end (NaN: the run ended before), ``last_beyond_1deg_s`` the last time [s] |φ| ≥ 1°
    (NaN: never)."""
    d = result.columns  # type: ignore[attr-defined]
    t, phi = d["time"], np.abs(np.degrees(d["kite.phi"]))
    late = phi[t >= GUST_TIME + 10.0]
    beyond = t[phi >= 1.0]
    return {
        "phi_peak_deg": float(np.max(phi)),
        "phi_late_deg": float(np.max(late)) if late.size else math.nan,
        "last_beyond_1deg_s": float(beyond[-1]) if beyond.size else math.nan,
    }

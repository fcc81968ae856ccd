"""Reference generator and feedback-linearising tracking controller.

The decisive check: on the controller's own model (eq. 4, exact, continuous time) the
closed loop must make the tracking errors obey the designed linear dynamics
ë₁ + 2ζω ė₁ + ω² e₁ = 0 and ė₂ + λ e₂ = 0 - the definition of exact linearisation.
Then the co-simulated dive (FMUs, 10 ms) tracks its reference."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from support.dive_reference import OMEGA

from orchestrator.constants import DEG
from orchestrator.cosim.master import Master
from orchestrator.dive.control import Reference, TrackingController, quasi_steady_alpha0
from orchestrator.dive.scenarios import dive_metrics, dive_scenario
from orchestrator.errors import UnitError
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar
from orchestrator.kite.model import KiteModel


def test_reference_is_eq10_with_its_bounds() -> None:
    ref = Reference.from_paper_units(OMEGA)
    d, sd, r, sr = ref.evaluate(70 * DEG)
    assert d == pytest.approx(-5.8 * DEG) and r == pytest.approx(-0.1)
    assert sd == pytest.approx(-0.067) and sr == pytest.approx(0.035 / DEG)
    d, sd, r, sr = ref.evaluate(30 * DEG)
    assert d == pytest.approx((-5.8 + 0.067 * 40) * DEG)
    assert r == pytest.approx(-0.1 - 0.035 * 40)
    # far past the optimised range both bounds hold (reading note 4), with zero slope
    d, sd, r, sr = ref.evaluate(-200 * DEG)
    assert (d, sd) == (pytest.approx(-0.1 * DEG), 0.0)
    assert (r, sr) == (-6.0, 0.0)
    fast = Reference.from_paper_units(OMEGA, reel_speed_scale=2.0)
    assert fast.evaluate(30 * DEG)[2] == pytest.approx(2 * (-0.1 - 0.035 * 40))


def make_controller(**options: float) -> TrackingController:
    c = TrackingController("controller")
    c.set_parameters(options)
    c.initialize(0.0)
    return c


def control(
    c: TrackingController, x: np.ndarray, ref: Reference, wind=(10.0, 0.0, 0.0)
) -> tuple[float, float]:  # noqa: ANN001, E501
    theta, dtheta, r, dr, alpha0 = x
    c.set_inputs(np.array([theta, dtheta, r, dr, alpha0, *wind, *ref.evaluate(theta)]))
    out = np.zeros(len(c.outputs))
    c.get_outputs(out)
    return out[0], out[1]


def test_exact_linearisation_on_the_model() -> None:
    """Errors follow the designed linear ODE to integration accuracy (no plant mismatch)."""
    ref = Reference.from_paper_units(OMEGA)
    model = KiteModel(read_polar(DEFAULT_POLAR))
    c = make_controller(omega=2.0, zeta=1.0, lambda_r=4.0)
    alpha0 = quasi_steady_alpha0(ref)
    d0, s0, r0, _ = ref.evaluate(ref.theta_start)
    x0 = np.array(
        [ref.theta_start, d0 + 0.2 * DEG, 500.0, r0 + 0.3, alpha0]
    )  # start off the reference

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        u = control(c, x, ref)
        dx, _tension = model.winch_ode(x, u, [10.0, 0.0, 0.0])
        return np.asarray(dx).ravel()

    t_eval = np.linspace(0.0, 4.0, 81)
    sol = solve_ivp(rhs, (0.0, 4.0), x0, method="DOP853", rtol=1e-10, atol=1e-10, t_eval=t_eval)
    assert sol.success
    e1 = np.array([x[1] - ref.evaluate(x[0])[0] for x in sol.y.T])
    e2 = np.array([x[3] - ref.evaluate(x[0])[2] for x in sol.y.T])
    # analytic error dynamics from the initial errors
    ddtheta0 = float(model.outputs(x0, [10.0, 0, 0])[0])
    de1_0 = ddtheta0 - s0 * x0[1]
    w = 2.0
    e1_analytic = (e1[0] + (de1_0 + w * e1[0]) * t_eval) * np.exp(-w * t_eval)
    e2_analytic = e2[0] * np.exp(-4.0 * t_eval)
    # tolerance: DOP853 at rtol 1e-10 on states of O(1) rad/s and O(1) m/s
    np.testing.assert_allclose(e1, e1_analytic, atol=1e-7)
    np.testing.assert_allclose(e2, e2_analytic, atol=1e-7)


def test_singularity_guard_keeps_the_pitch_input_bounded() -> None:
    """At the wind-window edge dθ̈/dα0 -> 0; the floored b11 keeps |u_alpha| <= its limit."""
    ref = Reference.from_paper_units(OMEGA)
    model = KiteModel(read_polar(DEFAULT_POLAR))
    c = make_controller(u_alpha_max=50.0)
    # find a state with Δα ≈ 0: flying at θ̇ such that the radial effective wind vanishes
    theta, r = 20 * DEG, 450.0
    dr = math.sin(theta) * 10.0  # W_er = sinθ W_x − ṙ = 0
    x = np.array([theta, -3 * DEG, r, dr, 2 * DEG])
    u_alpha, _ = control(c, x, ref)
    out = np.zeros(len(c.outputs))
    c.get_outputs(out)
    fb = model.numeric_balance(x[0], x[1], x[2], x[3], alpha0=x[4])
    assert abs(float(fb.delta_alpha)) < 1e-9
    assert out[c.outputs.index("guard")] == 1.0  # the guard is active
    assert abs(u_alpha) <= 50.0


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("omega", -1.0),
        ("lambda_r", 0.0),
        ("u_alpha_max", -5.0),
        ("polar_file", "nope.csv"),
        ("gain", 3.0),
    ],
)
def test_bad_controller_options_name_the_option(option: str, value: object) -> None:
    c = TrackingController("controller")
    with pytest.raises(UnitError, match=option):
        c.set_parameters({option: value})


def test_cosimulated_dive_tracks_its_reference(fmu_paths: dict[str, Path]) -> None:
    ref = Reference.from_paper_units(OMEGA)
    scenario = dive_scenario(ref, -2 * DEG)
    with Master(scenario) as master:
        assert [g.units for g in master.groups][:3] == [
            ["reference"],
            ["controller"],
            ["kite", "winch"],
        ]
        result = master.run(progress=False)
    assert result.status == "completed", result.reason
    m = dive_metrics(result)
    # started on the reference with θ̈ = 0 while the reference accelerates (-μθ θ̇):
    # ė1(0) = μθ θ̇_ref ≈ 0.39 °/s²; critically damped at ω = 2 rad/s the peak error is
    # ė1(0)/(ω e) ≈ 0.07 °/s; sampling at 10 ms adds little
    assert m["dtheta_error_max_degps"] < 0.1
    assert m["dr_error_max_mps"] < 0.01
    assert 40.0 < m["dt_p_s"] < 52.0  # 100 m at |ṙ| from 0.1 to 3 m/s
    assert result.end_values["winch.tether_length"] == pytest.approx(400.0, abs=0.05)


def test_controller_polar_is_read_again_when_its_file_changes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Campaign workers start the controller for every run from a cached parse of its
    polar; an edited file (other size or mtime) must not be served from that cache."""
    import orchestrator.dive.control as control_module

    reads: list[str] = []

    def counted(path: str) -> object:
        reads.append(path)
        return read_polar(path)

    monkeypatch.setattr(control_module, "read_polar", counted)
    polar = tmp_path / "polar.csv"
    lines = DEFAULT_POLAR.read_text().splitlines()
    polar.write_text("\n".join(lines) + "\n")
    first = make_controller(polar_file=str(polar))
    again = make_controller(polar_file=str(polar))
    assert len(reads) == 1  # the same parse, not a new one
    assert np.array_equal(again.tables[0], first.tables[0])
    short = [ln for ln in lines if ln.startswith(("#", "alpha")) or float(ln.split(",")[0]) <= 30]
    polar.write_text("\n".join(short) + "\n")
    edited = make_controller(polar_file=str(polar))
    assert len(reads) == 2
    knots = edited.tables[0][: edited.tables[0].size // 5]  # the table starts with the knots
    assert knots[-1] == pytest.approx(30 * DEG)
    assert first.tables[0].size > edited.tables[0].size


def test_threads_asking_at_once_share_one_build_of_the_controller_block() -> None:
    """casadi symbolics are not thread-safe: the controller's block (its casadi Function),
    its compiled code and the start model are built once per process under one lock.
    Four threads asking at the same moment for a block, its compilation and a model not
    built yet get the same objects; without the lock each builds its own, concurrently."""
    import dataclasses
    import threading

    from orchestrator.cosim.function_unit import _compiled
    from orchestrator.dive.blocks import controller_block
    from orchestrator.dive.control import _cached_model
    from orchestrator.kite.model import KiteParameters

    params = dataclasses.replace(KiteParameters(), mass=KiteParameters().mass + 0.123)
    polar = str(Path(DEFAULT_POLAR).resolve())
    version = (polar, Path(polar).stat().st_mtime_ns, Path(polar).stat().st_size)
    together = threading.Barrier(4)
    blocks: list[object] = []
    compiled: list[object] = []
    models: list[object] = []

    def ask() -> None:
        together.wait()
        block = controller_block(37)  # a knot count no other test builds
        blocks.append(block)
        compiled.append(_compiled(block))
        models.append(_cached_model(*version, params))

    threads = [threading.Thread(target=ask) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(blocks) == len(compiled) == len(models) == 4  # no thread died
    assert all(b is blocks[0] for b in blocks)
    assert all(c is compiled[0] for c in compiled)
    assert all(m is models[0] for m in models)

"""The master algorithm: ordering, algebraic loops, stop conditions, rollback
(against mock units), and accuracy of the co-simulated plant against a
monolithic integration of eq. (4)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from support.master_paths import snapshot_and_restore
from support.scenario_text import constant_inputs

from orchestrator.cosim.master import Master, derive_seed, strongly_connected_components
from orchestrator.cosim.python_unit import PythonUnit
from orchestrator.cosim.scenario import load_scenario, parse_scenario
from orchestrator.errors import UnitError
from orchestrator.kite.aero.polar import read_polar
from orchestrator.kite.fmus import MODELS_DIR
from orchestrator.paths import REPO_ROOT

SYSTEM = REPO_ROOT / "systems" / "kite_plant"


# ---------------------------------------------------------------- mock units


class Gain(PythonUnit):
    """y = gain * u + offset (direct feedthrough)."""

    inputs = ("u",)
    outputs = ("y",)
    feedthrough = {"y": {"u"}}

    def __init__(self, name: str, gain: float, offset: float) -> None:
        super().__init__(name)
        self.gain, self.offset = gain, offset
        self.evaluations = 0

    def evaluate(self, time: float) -> None:
        self.evaluations += 1
        self.y[0] = self.gain * self.u[0] + self.offset


class Cubic(PythonUnit):
    """y = 0.1*u**3 + 1 (feedthrough); with an identity partner the loop
    u = 0.1*u**3 + 1 has the root u = 1.1537 nearest the start u = 0."""

    inputs = ("u",)
    outputs = ("y",)
    feedthrough = {"y": {"u"}}

    def evaluate(self, time: float) -> None:
        self.y[0] = 0.1 * self.u[0] ** 3 + 1.0


class Integrator(PythonUnit):
    """x' = u, y = x (no feedthrough); refuses steps longer than max_step."""

    inputs = ("u",)
    outputs = ("y",)
    state_attributes = ("x",)

    def __init__(self, name: str, max_step: float = np.inf) -> None:
        super().__init__(name)
        self.x = 1.0
        self.max_step = max_step
        self.rejected = 0

    def evaluate(self, time: float) -> None:
        self.y[0] = self.x

    def advance(self, time: float, step: float) -> None:
        if step > self.max_step:
            self.rejected += 1
            raise UnitError(self.name, "advance", "discard", time, f"step {step} too long")
        self.x += step * self.u[0]


def mock_scenario(tmp_path: Path, connections: list[tuple[str, str]], **run: object) -> object:
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(
        '<ssd:SystemStructureDescription version="1.0" name="empty" '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription">'
        '<ssd:System name="empty"><ssd:Elements/></ssd:System></ssd:SystemStructureDescription>'
    )
    data = {
        "system": str(ssd),
        "run": {"stop_time": 1.0, "step": 0.1, **run},
        "connections": [{"from": a, "to": b} for a, b in connections],
    }
    return parse_scenario(data, tmp_path / "mock.toml")


def test_loop_detection_is_per_variable_not_per_unit(tmp_path: Path) -> None:
    """a -> b -> c -> a through units is no algebraic loop when the path enters a unit
    through an input its outputs do not depend on (here: the integrator)."""
    src, g1, g2 = Integrator("src"), Gain("g1", 1.0, 0.0), Gain("g2", 2.0, 0.0)
    sc = mock_scenario(tmp_path, [("src.y", "g1.u"), ("g1.y", "g2.u"), ("g2.y", "src.u")])
    with Master(sc, units={"src": src, "g1": g1, "g2": g2}) as master:
        assert master.loops == []
        assert [grp.units for grp in master.groups] == [["g1"], ["g2"]]


def test_tarjan_finds_loops_in_topological_order() -> None:
    nodes = ["a", "b", "c", "d"]
    edges = {"a": {"b"}, "b": {"c"}, "c": {"b", "d"}, "d": set()}
    comps = strongly_connected_components(nodes, edges)
    assert [sorted(c) for c in reversed(comps)] == [["a"], ["b", "c"], ["d"]]


def test_linear_loop_is_solved_exactly(tmp_path: Path) -> None:
    # y1 = 2*u1 + 1, y2 = -0.5*u2 + 3, u1 = y2, u2 = y1  =>  y1 = 2*(-0.5*y1 + 3) + 1 -> y1 = 3.5
    a, b = Gain("a", 2.0, 1.0), Gain("b", -0.5, 3.0)
    sc = mock_scenario(tmp_path, [("a.y", "b.u"), ("b.y", "a.u")])
    with Master(sc, units={"a": a, "b": b}) as master:
        assert master.loops and sorted(master.loops[0].units) == ["a", "b"]
        result = master.run(progress=False)
    assert result.status == "completed"
    # converged to the loop tolerance (1e-9 of 1 + |u|, default): 1e-8 absolute is safe
    np.testing.assert_allclose(result.data["a.y"], 3.5, rtol=0, atol=1e-8)
    np.testing.assert_allclose(result.data["b.y"], 1.25, rtol=0, atol=1e-8)


def test_nonlinear_loop_converges_to_the_real_root(tmp_path: Path) -> None:
    cubic, ident = Cubic("c"), Gain("i", 1.0, 0.0)
    sc = mock_scenario(tmp_path, [("c.y", "i.u"), ("i.y", "c.u")], loop_tolerance=1e-12)
    with Master(sc, units={"c": cubic, "i": ident}) as master:
        result = master.run(progress=False)
    roots = [r.real for r in np.roots([0.1, 0, -1, 1]) if abs(r.imag) < 1e-12]
    root = min(roots, key=abs)
    assert result.status == "completed"
    assert result.data["i.y"].iloc[-1] == pytest.approx(root, abs=1e-10)


def test_loop_without_solution_is_reported_not_hidden(tmp_path: Path) -> None:
    # y1 = u1 + 1 and y2 = u2: u = u + 1 has no solution
    a, b = Gain("a", 1.0, 1.0), Gain("b", 1.0, 0.0)
    sc = mock_scenario(tmp_path, [("a.y", "b.u"), ("b.y", "a.u")], loop_max_iterations=8)
    with Master(sc, units={"a": a, "b": b}) as master:
        result = master.run(progress=False)
    assert result.status == "error"
    assert "algebraic loop through a, b did not converge at t = 0" in result.error


def test_unsolved_loop_is_torn_with_one_step_delay(tmp_path: Path) -> None:
    a, b = Gain("a", 2.0, 1.0), Gain("b", -0.5, 3.0)
    sc = mock_scenario(tmp_path, [("a.y", "b.u"), ("b.y", "a.u")], solve_loops=False)
    with Master(sc, units={"a": a, "b": b}) as master:
        result = master.run(progress=False)
    # torn in the order a, b: a.y(k) = 2*b.y(k-1) + 1 and b.y(k) = -0.5*a.y(k) + 3, starting
    # from b.y = 0 (units whose outputs all feed through are not read before their inputs
    # are set, so the tear starts from zero)
    expected, b_y = [], 0.0
    for _ in range(4):
        a_y = 2.0 * b_y + 1.0
        b_y = -0.5 * a_y + 3.0
        expected.append(a_y)
    assert list(result.data["a.y"].iloc[:4]) == expected


def test_gauss_seidel_order_follows_feedthrough(tmp_path: Path) -> None:
    # integrator -> gain: the integrator's output is final after the step (no
    # feedthrough); the gain is then evaluated on it, at the same point
    src, gain = Integrator("src"), Gain("g", 3.0, 0.0)
    sc = mock_scenario(tmp_path, [("src.y", "g.u"), ("g.y", "src.u")])
    with Master(sc, units={"src": src, "g": gain}) as master:
        assert [grp.units for grp in master.groups] == [["g"]]
        assert master.loops == []  # no feedthrough from g to the integrator's output
        result = master.run(progress=False)
    # x' = 3x with explicit Euler on h = 0.1: x_k = 1.3**k
    np.testing.assert_allclose(result.data["src.y"], 1.3 ** np.arange(11), rtol=1e-12)
    np.testing.assert_allclose(result.data["g.y"], 3 * 1.3 ** np.arange(11), rtol=1e-12)


def test_rejected_step_is_rolled_back_and_retried_in_halves(tmp_path: Path) -> None:
    src, gain = Integrator("src", max_step=0.06), Gain("g", 0.0, 1.0)
    sc = mock_scenario(tmp_path, [("g.y", "src.u")], max_step_retries=1)
    with Master(sc, units={"src": src, "g": gain}) as master:
        result = master.run(progress=False)
        assert master.retried_steps == 10
    assert result.status == "completed"
    assert src.rejected == 10
    # x' = 1: after rollback the halves add up exactly to the full step
    assert result.data["src.y"].iloc[-1] == pytest.approx(2.0, abs=1e-12)


def test_rejected_step_without_retries_ends_in_error_with_context(tmp_path: Path) -> None:
    src, gain = Integrator("src", max_step=0.06), Gain("g", 0.0, 1.0)
    sc = mock_scenario(tmp_path, [("g.y", "src.u")], max_step_retries=0)
    with Master(sc, units={"src": src, "g": gain}) as master:
        result = master.run(progress=False)
    assert result.status == "error"
    assert "unit 'src': advance returned discard at t = 0 s" in result.error
    assert len(result.data) == 1  # the initial point is kept


def test_stop_condition_ends_run_with_status_and_values(tmp_path: Path) -> None:
    src, gain = Integrator("src"), Gain("g", 0.0, 1.0)
    data = {
        "system": str(tmp_path / "SystemStructure.ssd"),
        "run": {"stop_time": 5.0, "step": 0.1},
        "connections": [{"from": "g.y", "to": "src.u"}],
        "stop": [{"signal": "src.y", "above": 1.45, "status": "ground"}],
    }
    mock_scenario(tmp_path, [])  # writes the empty system
    sc = parse_scenario(data, tmp_path / "mock.toml")
    with Master(sc, units={"src": src, "g": gain}) as master:
        result = master.run(progress=False)
    assert result.status == "ground"
    assert result.end_time == pytest.approx(0.5)  # x = 1 + t crosses 1.45 at the 0.5 s point
    assert "src.y > 1.45" in result.reason
    assert result.end_values["src.y"] == pytest.approx(1.5)


def test_seeds_derive_from_the_master_seed() -> None:
    assert derive_seed(1, "wind") == derive_seed(1, "wind")
    assert derive_seed(1, "wind") != derive_seed(2, "wind")
    assert derive_seed(1, "wind") != derive_seed(1, "wind2")


# ---------------------------------------------------------- plant accuracy

M, A, RHO, G = 7.0, 16.0, 1.225, 9.81
D_C, RHO_C, C_C = 0.005, 970.0, 1.2
R_D, J, K_M = 0.3, 2.25, 2.0
K_ALPHA = math.radians(0.3)


def monolithic_rhs(polar, u_alpha: float, u_e: float, wind: float):  # noqa: ANN001, ANN201
    """Eq. (4) as one ODE: rigid tether, combined inertia m + J/r_d^2 (scalar form)."""

    def rhs(_t: float, s: np.ndarray) -> np.ndarray:
        theta, dtheta, r, dr, alpha0 = s
        we_theta = math.cos(theta) * wind - r * dtheta
        we_r = math.sin(theta) * wind - dr
        speed = math.hypot(we_theta, we_r)
        dalpha = math.asin(we_r / speed)
        alpha = alpha0 + dalpha
        q = 0.5 * RHO * speed**2
        lift = q * A * polar.cl(alpha)
        drag = q * A * polar.cd(alpha) + 0.25 * q * C_C * r * D_C * math.cos(dalpha)
        m_c = 0.25 * RHO_C * math.pi * D_C**2 * r
        g_theta = (M + 0.5 * m_c) * G * math.sin(theta)
        g_r = -(M + 0.5 * m_c) * G * math.cos(theta)
        p_theta = -2.0 * M * dr * dtheta
        p_r = M * r * dtheta**2
        f_theta = g_theta + p_theta - lift * math.sin(dalpha) + drag * math.cos(dalpha)
        f_r = g_r + p_r + lift * math.cos(dalpha) + drag * math.sin(dalpha)
        ddtheta = f_theta / (M * r)
        ddr = (f_r - K_M / R_D * u_e) / (M + J / R_D**2)
        return np.array([dtheta, ddtheta, dr, ddr, K_ALPHA * u_alpha])

    return rhs


def open_loop(tmp_path: Path, algorithm: str, solve_loops: bool) -> object:
    text = f"""
name = "accuracy"
system = "{SYSTEM}"
[run]
stop_time = 20.0
step = 0.01
algorithm = "{algorithm}"
solve_loops = {str(solve_loops).lower()}
[units.wind.parameters]
intensity_factor = 0.0
{constant_inputs(0.5, 20.0)}[record]
signals = ["kite.theta", "kite.alpha0", "winch.tether_length"]
"""
    path = tmp_path / f"accuracy_{algorithm}_{solve_loops}.toml"
    path.write_text(text)
    return load_scenario(path)


@pytest.fixture(scope="module")
def monolithic() -> object:
    polar = read_polar(MODELS_DIR / "kite_plant" / "resources" / "naca4415.csv")
    s0 = [math.radians(70.0), 0.0, 500.0, 0.0, math.radians(-65.0)]
    t_eval = np.linspace(0.0, 20.0, 2001)
    sol = solve_ivp(
        monolithic_rhs(polar, 0.5, 20.0, 10.0),
        (0.0, 20.0),
        s0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
        t_eval=t_eval,
    )
    assert sol.success
    return sol


def test_cosimulation_matches_monolithic_eq4(
    fmu_paths: dict[str, Path], tmp_path: Path, monolithic: object, capsys: pytest.CaptureFixture
) -> None:
    """Loop solved: within 0.05 deg in theta and 0.05 m in r over 20 s (the issue's bound)."""
    from orchestrator.cosim.master import run

    errors = {}
    for algorithm, solve in (("gauss-seidel", True), ("gauss-seidel", False), ("jacobi", False)):
        result = run(open_loop(tmp_path, algorithm, solve), progress=False)
        assert result.status == "completed", result.reason
        d = result.data
        theta_err = np.degrees(np.max(np.abs(d["kite.theta"].to_numpy() - monolithic.y[0])))
        r_err = np.max(np.abs(d["winch.tether_length"].to_numpy() - monolithic.y[2]))
        errors[(algorithm, solve)] = (theta_err, r_err)
    with capsys.disabled():
        for (algorithm, solve), (te, re) in errors.items():
            print(
                f"\n  {algorithm:12s} loop solved={solve!s:5s}: "
                f"max |dtheta| {te:.2e} deg, max |dr| {re:.2e} m"
            )
    theta_err, r_err = errors[("gauss-seidel", True)]
    assert theta_err < 0.05
    assert r_err < 0.05
    # what loop solving buys: the one-step delay is measurably worse
    assert errors[("gauss-seidel", False)][1] > r_err


def test_system_snapshot_restore_reproduces_the_run_bit_for_bit(fmu_paths: dict[str, Path]) -> None:
    """Save the whole system mid-run, go on, restore, go on again: identical records; and
    identical to a run that never stopped (determinism across save/restore)."""
    scenario = load_scenario(REPO_ROOT / "scenarios" / "open_loop_turbulence.toml")
    scenario.run.stop_time = 6.0
    scenario.stop = []
    with Master(scenario) as master:
        straight = master.run(progress=False).data
    first, second = (r.data for r in snapshot_and_restore(scenario, 250))
    assert first.equals(second)
    assert first.equals(straight)
    assert len(first) == 601

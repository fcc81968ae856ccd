"""Controller-side model of the kite: eq. (1)–(4) at φ = 0, symbolic (casadi) and numeric.

The physics is the KitePlant FMU's (``models/kite_plant/readme.md``), written
once in :func:`force_balance` over a small math namespace, so the same lines
build casadi expressions (exact derivatives for the optimiser and the later
feedback-linearising controller) and evaluate numpy arrays (the vectorised
slot model of :mod:`orchestrator.dive.optimizer`). Frames: inertial (x downwind,
z up), local (e_θ, e_φ, e_r); θ is the complementary elevation, SI units and
radians throughout.

Effective wind (eq. 1, φ = φ̇ = 0)::

    W_e = [cosθ W_x − sinθ W_z − r θ̇,  W_y,  sinθ W_x + cosθ W_z − ṙ]   in (e_θ, e_φ, e_r)

Angle of attack (eq. 2): ``Δα = asin(W_er/‖W_e‖)``, ``α = α0 + Δα``. Forces
(vector form of the FMU: drag along W_e, lift along ``(W_e × e_φ)/‖W_e × e_φ‖``,
e_φ components left to the roll controller)::

    F_θ = G_θ + P_θ + D W_eθ/‖W_e‖ − L W_er/√(W_eθ² + W_er²)
    F_r = G_r + P_r + D W_er/‖W_e‖ + L W_eθ/√(W_eθ² + W_er²)
    m r θ̈ = F_θ,    T = F_r − m r̈

With ``W_y = 0`` and ``W_eθ > 0`` this is the scalar eq. (4):
``F_θ = (G+P)·e_θ − L sinΔα + D cosΔα``, ``F_r = (G+P)·e_r + L cosΔα + D sinΔα``
(``W_e = ‖W_e‖ [cosΔα, 0, sinΔα]``). The vector form is kept so that the
model also matches the FMU with lateral wind.

The polar enters through :class:`CasadiPolar`, the per-segment cubic form of
the project's Bessel–Hermite interpolant (:func:`orchestrator.kite.aero.polar.
hermite_coefficients`), with the segment chosen by exact 0/1 indicators (the
right-continuous rule of :class:`~orchestrator.kite.aero.polar.Polar`), so symbolic
and numeric values agree to rounding.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from orchestrator.cosim.native.casadi_native import BUILD_LOCK
from orchestrator.errors import KiteModelError
from orchestrator.kite.aero.polar import Polar, cubic, hermite_coefficients, segment_index
from orchestrator.kite.parameters import real_start

__all__ = [
    "CASADI_MATH",
    "NUMPY_MATH",
    "CasadiPolar",
    "ForceBalance",
    "KiteModel",
    "KiteModelError",
    "KiteParameters",
    "PARAMETER_SOURCES",
    "MathNamespace",
    "force_balance",
    "robustness_index",
]


#: field of :class:`KiteParameters` -> (unit, variable) of the plant FMU that declares it:
#: the one place its default and admissible range come from
PARAMETER_SOURCES: dict[str, tuple[str, str]] = {
    "mass": ("KitePlant", "mass"),
    "area": ("KitePlant", "area"),
    "rho_air": ("KitePlant", "rho_air"),
    "gravity": ("KitePlant", "gravity"),
    "tether_diameter": ("KitePlant", "tether_diameter"),
    "tether_density": ("KitePlant", "tether_density"),
    "tether_drag_coefficient": ("KitePlant", "tether_drag_coefficient"),
    "k_alpha": ("KitePlant", "k_alpha"),
    "drum_radius": ("WinchMotor", "drum_radius"),
    "drum_inertia": ("WinchMotor", "inertia"),
    "torque_constant": ("WinchMotor", "torque_constant"),
}


def _declared_start(field_name: str) -> float:
    return real_start(*PARAMETER_SOURCES[field_name])


@dataclass(frozen=True)
class KiteParameters:
    """Physical parameters of kite, tether and winch (paper values as defaults).

    Attributes
    ----------
    mass : float
        Kite mass m [kg].
    area : float
        Characteristic area A [m²].
    rho_air : float
        Air density ρ [kg/m³] (reading note 7).
    gravity : float
        g [m/s²].
    tether_diameter : float
        d_c [m].
    tether_density : float
        ρ_c [kg/m³].
    tether_drag_coefficient : float
        C_c [-].
    k_alpha : float
        Pitch gain k_α [rad/(s·V)] (0.3 deg/(s·V), reading note 5).
    drum_radius : float
        r_d [m].
    drum_inertia : float
        J [kg·m²].
    torque_constant : float
        k_m [N·m/V].
    """

    mass: float = _declared_start("mass")
    area: float = _declared_start("area")
    rho_air: float = _declared_start("rho_air")
    gravity: float = _declared_start("gravity")
    tether_diameter: float = _declared_start("tether_diameter")
    tether_density: float = _declared_start("tether_density")
    tether_drag_coefficient: float = _declared_start("tether_drag_coefficient")
    k_alpha: float = _declared_start("k_alpha")
    drum_radius: float = _declared_start("drum_radius")
    drum_inertia: float = _declared_start("drum_inertia")
    torque_constant: float = _declared_start("torque_constant")

    def __post_init__(self) -> None:
        for name in ("mass", "area", "rho_air", "drum_radius"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise KiteModelError(name, v, "must be finite and > 0")
        for name in (
            "gravity",
            "tether_diameter",
            "tether_density",
            "tether_drag_coefficient",
            "drum_inertia",
            "torque_constant",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise KiteModelError(name, v, "must be finite and >= 0")
        if not math.isfinite(self.k_alpha):
            raise KiteModelError("k_alpha", self.k_alpha, "must be finite")

    @property
    def beta_theta(self) -> float:
        """β_θ = 1/m [1/kg]."""
        return 1.0 / self.mass

    @property
    def beta_r(self) -> float:
        """β_r = 1/(m + J/r_d²) [1/kg]."""
        return 1.0 / (self.mass + self.drum_inertia / self.drum_radius**2)

    @property
    def beta_e(self) -> float:
        """β_e = k_m/r_d [N/V]."""
        return self.torque_constant / self.drum_radius


@dataclass(frozen=True)
class MathNamespace:
    """The elementary functions :func:`force_balance` needs (numpy or casadi)."""

    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    asin: Callable[[Any], Any]


#: numpy elementary functions (vectorised numeric evaluation).
NUMPY_MATH = MathNamespace(np.sin, np.cos, np.sqrt, np.arcsin)
#: casadi elementary functions (symbolic SX/MX or DM evaluation).
CASADI_MATH = MathNamespace(ca.sin, ca.cos, ca.sqrt, ca.asin)


class ForceBalance(NamedTuple):
    """Everything the force balance yields at one instant (SI, local frame).

    Attributes
    ----------
    we_theta, we_phi, we_r : array or casadi expression
        Effective wind components in (e_θ, e_φ, e_r) [m/s].
    airspeed : array or expression
        ‖W_e‖ [m/s].
    delta_alpha : array or expression
        Δα = asin(W_er/‖W_e‖) [rad].
    alpha0, alpha : array or expression
        Base and total angle of attack [rad].
    cl, cd : array or expression
        Lift and drag coefficients [-].
    lift, drag : array or expression
        ½ρA C_l ‖W_e‖² and ½ρ(A C_d + ¼ C_c r d_c cosΔα) ‖W_e‖² [N] (signed).
    mass_cable : array or expression
        m_c = ¼ ρ_c π d_c² r [kg].
    f_theta, f_r : array or expression
        (G + P + Γ)·e_θ and ·e_r [N].
    """

    we_theta: Any
    we_phi: Any
    we_r: Any
    airspeed: Any
    delta_alpha: Any
    alpha0: Any
    alpha: Any
    cl: Any
    cd: Any
    lift: Any
    drag: Any
    mass_cable: Any
    f_theta: Any
    f_r: Any


def force_balance(
    p: KiteParameters,
    coefficients: Callable[[Any], tuple[Any, Any]],
    theta: Any,
    dtheta: Any,
    r: Any,
    dr: Any,
    wind: tuple[Any, Any, Any],
    *,
    alpha0: Any = None,
    alpha: Any = None,
    xp: MathNamespace = NUMPY_MATH,
) -> ForceBalance:
    """Forces on the kite at one state (eq. 1–3 at φ = 0, the FMU's vector form).

    Give exactly one of ``alpha0`` (the FMU's state: α = α0 + Δα) or ``alpha``
    (the total angle, as in the quasi-steady slot model: α0 = α − Δα).

    Parameters
    ----------
    p : KiteParameters
        Physical parameters.
    coefficients : callable
        ``α [rad] -> (C_l, C_d)``, e.g. :meth:`CasadiPolar.coefficients` or
        ``lambda a: (polar.cl(a), polar.cd(a))``.
    theta : array or expression
        θ [rad].
    dtheta : array or expression
        θ̇ [rad/s].
    r : array or expression
        Tether length [m], > 0.
    dr : array or expression
        ṙ [m/s].
    wind : tuple of 3
        Total wind W_1 = (W_x, W_y, W_z) in inertial coordinates [m/s].
    alpha0, alpha : array or expression, optional
        Base or total angle of attack [rad] (exactly one).
    xp : MathNamespace, optional
        :data:`NUMPY_MATH` (default) or :data:`CASADI_MATH`.

    Returns
    -------
    ForceBalance

    Raises
    ------
    KiteModelError
        If not exactly one of ``alpha0`` and ``alpha`` is given.
    """
    if (alpha0 is None) == (alpha is None):
        raise KiteModelError("alpha0/alpha", (alpha0, alpha), "give exactly one of them")
    wx, wy, wz = wind
    st, ct = xp.sin(theta), xp.cos(theta)
    we_t = ct * wx - st * wz - r * dtheta
    we_p = wy
    we_r = st * wx + ct * wz - dr
    va = xp.sqrt(we_t * we_t + we_p * we_p + we_r * we_r)
    n_xz = xp.sqrt(we_t * we_t + we_r * we_r)  # ‖W_e × e_φ‖
    da = xp.asin(we_r / va)
    if alpha is None:
        alpha = alpha0 + da
    else:
        alpha0 = alpha - da
    cl, cd = coefficients(alpha)
    q = 0.5 * p.rho_air * va * va
    lift = q * p.area * cl
    # cos(Δα) = cos(asin(W_er/‖W_e‖)) = √(W_eθ² + W_eφ²)/‖W_e‖ >= 0, as the FMU's cos(da)
    cos_da = xp.sqrt(we_t * we_t + we_p * we_p) / va
    drag = q * (p.area * cd + 0.25 * p.tether_drag_coefficient * r * p.tether_diameter * cos_da)
    aero_t = drag * we_t / va - lift * we_r / n_xz
    aero_r = drag * we_r / va + lift * we_t / n_xz
    mc = 0.25 * p.tether_density * math.pi * p.tether_diameter**2 * r
    mg = (p.mass + 0.5 * mc) * p.gravity
    f_theta = mg * st - 2.0 * p.mass * dr * dtheta + aero_t
    f_r = -mg * ct + p.mass * r * dtheta * dtheta + aero_r
    return ForceBalance(
        we_t, we_p, we_r, va, da, alpha0, alpha, cl, cd, lift, drag, mc, f_theta, f_r
    )


def robustness_index(airspeed: Any, alpha: Any, alpha_crit: float, nominal_wind: float) -> Any:
    """Robustness index σ = (‖W_e‖/‖W_n‖)(α − α∘) of eq. (6).

    Parameters
    ----------
    airspeed : array or expression
        ‖W_e‖ [m/s].
    alpha : array or expression
        Total angle of attack [rad].
    alpha_crit : float
        Critical angle of attack α∘ [rad].
    nominal_wind : float
        ‖W_n‖ [m/s], > 0.

    Returns
    -------
    array or expression
        σ [rad].
    """
    return airspeed / nominal_wind * (alpha - alpha_crit)


class CasadiPolar:
    """The project's polar interpolant as casadi expressions.

    Parameters
    ----------
    polar : Polar
        The polar (knots, Bessel slopes).
    window : tuple of float, optional
        ``(alpha_lo, alpha_hi)`` [rad]: only the segments covering this range
        are put in the expression (fewer operations). Inside the window the
        value is the polar's exactly; outside it the end cubics extrapolate, so
        keep α bounded to the window (the optimiser does, by variable bounds).
        Default: the whole polar (an expression valid on the polar's range and
        extrapolating beyond it, where the FMU would stop with an error).

    Raises
    ------
    KiteModelError
        If the window is empty or not inside the polar range.

    Notes
    -----
    On segment ``k`` the value is ``c0 + s(c1 + s(c2 + s c3))`` with ``s = α − α_k``
    (:func:`~orchestrator.kite.aero.polar.cubic`); the coefficients are selected by indicators
    ``[α >= α_k] − [α >= α_{k+1}]`` (0 or 1 exactly), so the selected
    coefficients are bit-exact copies; the derivative of an indicator is zero,
    so ``jacobian`` gives the interpolant's slope.
    """

    def __init__(self, polar: Polar, window: tuple[float, float] | None = None) -> None:
        coeffs = hermite_coefficients(polar)
        knots = np.asarray(coeffs.knots)
        n_seg = knots.size - 1
        if window is None:
            k_lo, k_hi = 0, n_seg - 1
            self.window = (float(knots[0]), float(knots[-1]))
        else:
            lo, hi = (float(window[0]), float(window[1]))
            if not (knots[0] <= lo < hi <= knots[-1]):
                raise KiteModelError(
                    "window",
                    (math.degrees(lo), math.degrees(hi)),
                    f"must satisfy {math.degrees(knots[0]):.6g} <= lo < hi <= "
                    f"{math.degrees(knots[-1]):.6g} deg (the polar range)",
                )
            k_lo, k_hi = (int(segment_index(knots, b)) for b in (lo, hi))
            self.window = (lo, hi)
        self.polar = polar
        self._knots = knots[k_lo : k_hi + 2]
        self._cl = np.asarray(coeffs.cl)[k_lo : k_hi + 1]
        self._cd = np.asarray(coeffs.cd)[k_lo : k_hi + 1]

    @property
    def n_segments(self) -> int:
        """Number of cubic segments in the expression."""
        return int(self._cl.shape[0])

    def coefficients(self, alpha: Any) -> tuple[Any, Any]:
        """C_l and C_d of the interpolant.

        Parameters
        ----------
        alpha : casadi SX, MX or DM (scalar)
            Angle of attack [rad].

        Returns
        -------
        tuple
            ``(C_l, C_d)`` [-] as expressions of ``alpha``.
        """
        inner = self._knots[1:-1]
        n = self.n_segments
        if n == 1:
            indicators = [1.0]
        else:
            steps = [alpha >= float(b) for b in inner]  # step k: alpha >= knot_{k+1}
            indicators = [1 - steps[0]]
            indicators += [steps[k - 1] - steps[k] for k in range(1, n - 1)]
            indicators.append(steps[-1])

        def pick(column: np.ndarray) -> Any:
            out = 0
            for ind, c in zip(indicators, column, strict=True):
                if c != 0.0:
                    out = out + ind * float(c)
            return out

        origin = pick(self._knots[:-1])
        s = alpha - origin
        values = []
        for table in (self._cl, self._cd):
            values.append(cubic(*(pick(table[:, j]) for j in range(4)), s))
        return values[0], values[1]


class _KiteFunctions(NamedTuple):
    """The casadi functions of :class:`KiteModel` (see its attributes)."""

    forces: ca.Function
    quasi_steady: ca.Function
    plant_ode: ca.Function
    winch_ode: ca.Function
    outputs: ca.Function
    outputs_jacobian: ca.Function


class KiteModel:
    """casadi functions of the longitudinal kite model (the controller's model).

    Parameters
    ----------
    polar : Polar
        Lift/drag polar (the same file as the FMU's for parity).
    params : KiteParameters, optional
        Physical parameters (paper values by default).
    window : tuple of float, optional
        Angle-of-attack window of the polar expression [rad], see
        :class:`CasadiPolar`.

    Attributes
    ----------
    params : KiteParameters
    polar : Polar
    casadi_polar : CasadiPolar
    forces : casadi.Function
        ``(theta, dtheta, alpha0, r, dr, wind[3]) -> (f_theta, f_r, alpha,
        delta_alpha, airspeed, cl, cd, lift, drag, mass_cable)``, SI.
    quasi_steady : casadi.Function
        ``(theta, dtheta, r, dr, alpha, wind[3]) -> (f_theta, f_r, alpha0,
        airspeed, delta_alpha)``: the same balance with the total α given.
    plant_ode : casadi.Function
        The FMU's state derivative: ``(x[5], u[2], wind[3]) -> (dx[5],
        tension)`` with ``x = [θ, θ̇, α0, r, ṙ]``, ``u = [u_α, r̈]``,
        ``dx = [θ̇, F_θ/(m r), k_α u_α, ṙ, r̈]`` and ``T = F_r − m r̈``.
    winch_ode : casadi.Function
        Eq. (4) with the winch: ``(x[5], u[2], wind[3]) -> (dx[5], tension)``
        with ``x = [θ, θ̇, r, ṙ, α0]``, ``u = [u_α, u_e]``,
        ``r̈ = β_r (F_r − β_e u_e)``, ``T = F_r − m r̈`` (= ``(J/r_d²) r̈ + β_e
        u_e``, reading note 1). The angle state is the base angle α0 (the
        paper's x5 = α relates by α = α0 + Δα(x)).
    outputs : casadi.Function
        ``(x[5], wind[3]) -> (ddtheta, tension_no_accel, alpha, airspeed)``
        with x as in ``winch_ode``: θ̈ = F_θ/(m r), the tension F_r that the
        radial balance gives at r̈ = 0, α and ‖W_e‖.
    outputs_jacobian : casadi.Function
        Exact Jacobian of ``outputs`` with respect to ``x`` and ``wind``
        (casadi's ``Function.jacobian`` convention: inputs ``x, wind`` and the
        nominal outputs, outputs the blocks ``d out_k / d in_j``).
    """

    def __init__(
        self,
        polar: Polar,
        params: KiteParameters | None = None,
        *,
        window: tuple[float, float] | None = None,
    ) -> None:
        self.params = KiteParameters() if params is None else params
        self.polar = polar
        self.casadi_polar = CasadiPolar(polar, window)

    # the casadi functions are built on first use (about 1.5 s; the dive's start and the
    # optimiser need only the polar and the parameters), once, under casadi's build lock
    forces = property(lambda self: self._functions.forces)
    quasi_steady = property(lambda self: self._functions.quasi_steady)
    plant_ode = property(lambda self: self._functions.plant_ode)
    winch_ode = property(lambda self: self._functions.winch_ode)
    outputs = property(lambda self: self._functions.outputs)
    outputs_jacobian = property(lambda self: self._functions.outputs_jacobian)

    @functools.cached_property
    def _functions(self) -> _KiteFunctions:
        with BUILD_LOCK:
            return self._build_functions()

    def _build_functions(self) -> _KiteFunctions:
        p = self.params
        sx = ca.SX.sym
        theta, dtheta, alpha0, r, dr, alpha = (
            sx(n) for n in ("theta", "dtheta", "alpha0", "r", "dr", "alpha")
        )
        wind = sx("wind", 3)
        w = (wind[0], wind[1], wind[2])
        coef = self.casadi_polar.coefficients

        fb = force_balance(p, coef, theta, dtheta, r, dr, w, alpha0=alpha0, xp=CASADI_MATH)
        forces = ca.Function(
            "kite_forces",
            [theta, dtheta, alpha0, r, dr, wind],
            [
                fb.f_theta,
                fb.f_r,
                fb.alpha,
                fb.delta_alpha,
                fb.airspeed,
                fb.cl,
                fb.cd,
                fb.lift,
                fb.drag,
                fb.mass_cable,
            ],
            ["theta", "dtheta", "alpha0", "r", "dr", "wind"],
            [
                "f_theta",
                "f_r",
                "alpha",
                "delta_alpha",
                "airspeed",
                "cl",
                "cd",
                "lift",
                "drag",
                "mass_cable",
            ],
        )
        qs = force_balance(p, coef, theta, dtheta, r, dr, w, alpha=alpha, xp=CASADI_MATH)
        quasi_steady = ca.Function(
            "kite_quasi_steady",
            [theta, dtheta, r, dr, alpha, wind],
            [qs.f_theta, qs.f_r, qs.alpha0, qs.airspeed, qs.delta_alpha],
            ["theta", "dtheta", "r", "dr", "alpha", "wind"],
            ["f_theta", "f_r", "alpha0", "airspeed", "delta_alpha"],
        )

        x = sx("x", 5)
        u = sx("u", 2)
        # FMU state order [theta, dtheta, alpha0, r, dr], inputs [u_alpha, r_ddot]
        fp = force_balance(p, coef, x[0], x[1], x[3], x[4], w, alpha0=x[2], xp=CASADI_MATH)
        dx_plant = ca.vertcat(x[1], fp.f_theta / (p.mass * x[3]), p.k_alpha * u[0], x[4], u[1])
        plant_ode = ca.Function(
            "kite_plant_ode",
            [x, u, wind],
            [dx_plant, fp.f_r - p.mass * u[1]],
            ["x", "u", "wind"],
            ["dx", "tension"],
        )
        # eq. (4) order [theta, dtheta, r, dr, alpha0], inputs [u_alpha, u_e]
        fw = force_balance(p, coef, x[0], x[1], x[2], x[3], w, alpha0=x[4], xp=CASADI_MATH)
        ddr = p.beta_r * (fw.f_r - p.beta_e * u[1])
        dx_winch = ca.vertcat(x[1], fw.f_theta / (p.mass * x[2]), x[3], ddr, p.k_alpha * u[0])
        winch_ode = ca.Function(
            "kite_winch_ode",
            [x, u, wind],
            [dx_winch, fw.f_r - p.mass * ddr],
            ["x", "u", "wind"],
            ["dx", "tension"],
        )
        outputs = ca.Function(
            "kite_outputs",
            [x, wind],
            [fw.f_theta / (p.mass * x[2]), fw.f_r, fw.alpha, fw.airspeed],
            ["x", "wind"],
            ["ddtheta", "tension_no_accel", "alpha", "airspeed"],
        )
        return _KiteFunctions(
            forces, quasi_steady, plant_ode, winch_ode, outputs, outputs.jacobian()
        )

    def numeric_coefficients(self, alpha: Any) -> tuple[Any, Any]:
        """C_l, C_d from the :class:`Polar` (numpy, range-checked).

        Parameters
        ----------
        alpha : float or ndarray
            Angle of attack [rad] inside the polar range.

        Returns
        -------
        tuple
            ``(C_l, C_d)`` [-].

        Raises
        ------
        orchestrator.kite.aero.polar.PolarError
            Outside the polar range.
        """
        return self.polar.cl(alpha), self.polar.cd(alpha)

    def numeric_balance(
        self,
        theta: Any,
        dtheta: Any,
        r: Any,
        dr: Any,
        wind: tuple[Any, Any, Any] = (10.0, 0.0, 0.0),
        *,
        alpha0: Any = None,
        alpha: Any = None,
    ) -> ForceBalance:
        """:func:`force_balance` on numpy arrays with this model's polar.

        Parameters
        ----------
        theta, dtheta, r, dr : float or ndarray
            State [rad, rad/s, m, m/s] (broadcast together).
        wind : tuple of 3, optional
            Total wind (W_x, W_y, W_z) [m/s] (default the nominal 10 m/s).
        alpha0, alpha : float or ndarray, optional
            Base or total angle of attack [rad] (exactly one).

        Returns
        -------
        ForceBalance
            numpy values.

        Raises
        ------
        orchestrator.kite.aero.polar.PolarError
            If α leaves the polar range.
        """
        return force_balance(
            self.params,
            self.numeric_coefficients,
            np.asarray(theta, dtype=float),
            np.asarray(dtheta, dtype=float),
            np.asarray(r, dtype=float),
            np.asarray(dr, dtype=float),
            wind,
            alpha0=alpha0,
            alpha=alpha,
            xp=NUMPY_MATH,
        )

"""The nominal wind's height profile W_n(z): constant, logarithmic or power law.

One definition for every consumer: the equilibria and maps
(:mod:`orchestrator.kite.equilibria`), the slot model and NLP of the optimiser
(:mod:`orchestrator.dive.optimizer`) and, written once more in C with the same
operations in the same order, the DrydenWind FMU (``models/dryden_wind/readme.md``,
"Wind shear"; ``tests/fmus/test_dryden_wind_shear.py`` checks the two agree bit for bit).
Heights z are above ground [m], speeds along inertial +x [m/s]::

    constant:  W_n(z) = W_ref
    log:       W_n(z) = W_ref ln(z/z0) / ln(z_ref/z0)          (z > z0)
    power:     W_n(z) = W_ref (z/z_ref)^a                       (z > 0)

W_ref is the scenario's ``wind_nominal`` (the FMU parameter of that name), the
speed at the reference height z_ref; the constant profile returns it unchanged
(the same float, so every result of a constant wind is bit for bit today's).
A profile evaluates Python floats (``math``), numpy arrays and casadi
expressions (SX, MX, DM) alike. The kite's height in the x–z plane is
``z = r cos θ`` (θ the complementary elevation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from orchestrator.errors import WindProfileError
from orchestrator.kite.parameters import real_start, start_value

__all__ = [
    "PROFILE_KINDS",
    "W20_HEIGHT",
    "WIND_PROFILE_SOURCES",
    "WindProfile",
    "WindProfileError",
    "kite_height",
]

#: profile kinds, in the order of the DrydenWind FMU's ``wind_profile`` codes (0, 1, 2)
PROFILE_KINDS: tuple[str, ...] = ("constant", "log", "power")

#: MIL-F-8785C's 20 ft [m]: the turbulence intensity is σ_w = μ W_n(20 ft) (the FMU's
#: ``DRYDEN_W20_HEIGHT``, the same product)
W20_HEIGHT: float = 20.0 * 0.3048

#: field of :class:`WindProfile` -> the DrydenWind variable that declares it (its default)
WIND_PROFILE_SOURCES: dict[str, str] = {
    "reference_speed": "wind_nominal",
    "kind": "wind_profile",
    "reference_height": "reference_height",
    "roughness_length": "roughness_length",
    "exponent": "shear_exponent",
}


def _declared(field_name: str) -> Any:
    return start_value("DrydenWind", WIND_PROFILE_SOURCES[field_name])


def _is_symbolic(z: Any) -> bool:
    return isinstance(z, ca.SX | ca.MX | ca.DM)


def _log(z: Any) -> Any:
    if _is_symbolic(z):
        return ca.log(z)
    if isinstance(z, np.ndarray):
        return np.log(z)
    return math.log(z)


def kite_height(theta: Any, tether_length: Any) -> Any:
    """Height of the kite above ground in the x–z plane, ``z = r cos θ`` [m].

    Parameters
    ----------
    theta : float, ndarray or casadi expression
        Complementary elevation θ [rad].
    tether_length : float, ndarray or casadi expression
        r [m].

    Returns
    -------
    float, ndarray or casadi expression
        z [m].
    """
    cos = ca.cos if _is_symbolic(theta) or _is_symbolic(tether_length) else np.cos
    return tether_length * cos(theta)


@dataclass(frozen=True)
class WindProfile:
    """The mean wind speed W_n(z) along +x (SI units; defaults are the DrydenWind FMU's).

    Attributes
    ----------
    reference_speed : float
        W_ref [m/s], the speed at ``reference_height`` (everywhere for the constant
        profile), >= 0; the FMU's ``wind_nominal``.
    kind : str
        ``"constant"``, ``"log"`` or ``"power"`` (:data:`PROFILE_KINDS`).
    reference_height : float
        z_ref [m], > 0 (and > ``roughness_length`` for the log profile).
    roughness_length : float
        z0 [m] of the log profile, > 0.
    exponent : float
        a [-] of the power law, >= 0 (0: flat).

    Raises
    ------
    WindProfileError
        Naming the first field that is not admissible.
    """

    reference_speed: float = real_start("DrydenWind", "wind_nominal")
    kind: str = PROFILE_KINDS[int(_declared("kind"))]
    reference_height: float = real_start("DrydenWind", "reference_height")
    roughness_length: float = real_start("DrydenWind", "roughness_length")
    exponent: float = real_start("DrydenWind", "shear_exponent")

    def __post_init__(self) -> None:
        if self.kind not in PROFILE_KINDS:
            raise WindProfileError("kind", self.kind, f"must be one of {', '.join(PROFILE_KINDS)}")
        finite_positive = ("reference_height", "roughness_length")
        for name in finite_positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise WindProfileError(name, value, "must be finite and > 0 [m]")
        for name in ("reference_speed", "exponent"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise WindProfileError(name, value, "must be finite and >= 0")
        if self.kind == "log" and not self.reference_height > self.roughness_length:
            raise WindProfileError(
                "reference_height",
                self.reference_height,
                f"must exceed roughness_length = {self.roughness_length!r} m (log profile)",
            )

    @classmethod
    def constant(cls, speed: float) -> WindProfile:
        """The height-independent wind ``speed`` [m/s] (today's nominal wind)."""
        return cls(reference_speed=float(speed), kind="constant")

    @property
    def is_constant(self) -> bool:
        """True for the constant profile (W_n does not depend on z)."""
        return self.kind == "constant"

    @property
    def fmu_code(self) -> int:
        """The DrydenWind FMU's ``wind_profile`` value of this kind."""
        return PROFILE_KINDS.index(self.kind)

    def fmu_parameters(self) -> dict[str, float | int]:
        """The DrydenWind parameters that state this profile (variable -> value)."""
        values = {name: getattr(self, field) for field, name in WIND_PROFILE_SOURCES.items()}
        values["wind_profile"] = self.fmu_code
        return values

    def _check_height(self, z: Any) -> None:
        if _is_symbolic(z) and not isinstance(z, ca.DM):
            return  # symbolic: the caller's bounds keep z in the domain
        lowest = float(np.min(np.asarray(z, dtype=float)))
        floor = self.roughness_length if self.kind == "log" else 0.0
        if not lowest > floor:
            raise WindProfileError(
                "z", lowest, f"the {self.kind} profile is defined for z > {floor!r} m"
            )

    def speed(self, z: Any) -> Any:
        """W_n(z) [m/s].

        Parameters
        ----------
        z : float, ndarray or casadi expression
            Height above ground [m]: > z0 (log), > 0 (power); any for the constant.

        Returns
        -------
        float, ndarray or casadi expression
            The mean wind speed; for the constant profile ``reference_speed`` itself.

        Raises
        ------
        WindProfileError
            A numeric height outside the profile's domain.
        """
        if self.is_constant:
            return self.reference_speed
        self._check_height(z)
        if self.kind == "log":
            return (
                self.reference_speed
                * _log(z / self.roughness_length)
                / math.log(self.reference_height / self.roughness_length)
            )
        return self.reference_speed * (z / self.reference_height) ** self.exponent

    def slope(self, z: Any) -> Any:
        """dW_n/dz [1/s] at the height z [m] (domain as :meth:`speed`).

        ``W_ref / (z ln(z_ref/z0))`` (log), ``a W_n(z)/z`` (power), 0 (constant).
        """
        if self.is_constant:
            return 0.0
        self._check_height(z)
        if self.kind == "log":
            return self.reference_speed / (
                z * math.log(self.reference_height / self.roughness_length)
            )
        return self.exponent * self.speed(z) / z

    def scaled_to(self, height: float, speed: float) -> WindProfile:
        """The same shape with W_n(height) = speed: W_ref = speed W_ref/W_n(height).

        Parameters
        ----------
        height : float
            z [m] in the profile's domain.
        speed : float
            The wanted W_n(height) [m/s], >= 0.

        Returns
        -------
        WindProfile
        """
        if self.is_constant:
            return WindProfile.constant(speed)
        shape = WindProfile(1.0, self.kind, *self._shape_fields()).speed(float(height))
        return WindProfile(speed / shape, self.kind, *self._shape_fields())

    def _shape_fields(self) -> tuple[float, float, float]:
        return (self.reference_height, self.roughness_length, self.exponent)

    def describe(self) -> str:
        """One line for tables and logs, e.g. ``log, z0 = 0.1 m, W_n(10 m) = 7.4 m/s``."""
        ref = f"W_n({self.reference_height:g} m) = {self.reference_speed:.4g} m/s"
        if self.kind == "constant":
            return f"constant, W_n = {self.reference_speed:g} m/s"
        if self.kind == "log":
            return f"log, z0 = {self.roughness_length:g} m, {ref}"
        return f"power law, a = {self.exponent:g}, {ref}"

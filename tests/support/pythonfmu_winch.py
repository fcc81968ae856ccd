"""WinchMotor written with pythonfmu: a second implementation of one plant unit.

Same contract as ``models/winch_motor`` (the C FMU): the same variable names,
units, causalities, value references and parameter defaults, and the drum
equation

    J dω/dt = T r_d − k_m u_e,   dr/dt = r_d ω     (reel-out positive)

with the inputs T (tension [N]) and u_e (motor voltage [V]) held over a
communication step. With held inputs the drum acceleration is constant over
the step, so the step is integrated exactly:

    ω(t + h) = ω + a h,   r(t + h) = r + r_d (ω h + a h² / 2),   a = (T r_d − k_m u_e) / J.

The C unit integrates the same step with RK4 sub-steps of ``solver_step``;
RK4 is exact for a constant acceleration (its stage slopes are a, and
r_d (ω + a τ) averaged with weights 1/6, 2/6, 2/6, 1/6 over the sub-step), so
the two units differ only by floating-point rounding. ``solver_step`` is kept
as a parameter for the contract and checked, but not needed here.

Built at test time with pythonfmu's ``FmuBuilder`` (:func:`build`); the FMU is
never committed. pythonfmu itself writes no units, no output dependencies and
no ``InitialUnknowns``: :meth:`WinchMotor.to_xml` adds the units (and their
definitions) so that the contract holds, and the ``InitialUnknowns`` that
FMI 2 requires for outputs with ``initial="calculated"`` (without them
``fmpy validate``, and so ``kitecosim validate``, reports the FMU as invalid;
kitecosim's FmuUnit would still load and run it). It keeps pythonfmu's way of
declaring the outputs: no ``dependencies`` attribute, which FMI 2 reads as
"depends on every input".

This file is loaded inside the FMU by pythonfmu's runtime: it imports only
the standard library and pythonfmu.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

# SI unit of every variable, as in models/winch_motor/modelDescription.xml
UNITS: dict[str, str] = {
    "drum_radius": "m",
    "inertia": "kg.m2",
    "torque_constant": "N.m/V",
    "efficiency": "1",
    "length_start": "m",
    "speed_start": "m/s",
    "solver_step": "s",
    "tension": "N",
    "u_e": "V",
    "tether_length": "m",
    "reel_speed": "m/s",
    "reel_acceleration": "m/s2",
    "omega": "rad/s",
    "motor_torque": "N.m",
    "power_mechanical": "W",
    "power_electric": "W",
}

# FMI 2 base units (exponents of kg, m, s, A, rad) of the unit symbols above
BASE_UNITS: dict[str, dict[str, str]] = {
    "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "m/s2": {"m": "1", "s": "-2"},
    "rad/s": {"s": "-1", "rad": "1"},
    "kg.m2": {"kg": "1", "m": "2"},
    "N.m/V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"},
    "W": {"kg": "1", "m": "2", "s": "-3"},
    "s": {"s": "1"},
    "1": {},
}

# parameter defaults of the C unit: the start values of models/winch_motor/modelDescription.xml
# (tests/fmus/test_start_values.py checks that they agree)
DEFAULTS: dict[str, float] = {
    "drum_radius": 0.3,
    "inertia": 2.25,
    "torque_constant": 2.0,
    "efficiency": 0.8,
    "length_start": 500.0,
    "speed_start": 0.0,
    "solver_step": 1e-3,
}

# names of the model's full state (saved and restored by get/set FMU state)
STATE = (*DEFAULTS, "tension", "u_e", "length", "speed_omega", "initialised")


def electric_power(shaft_power: float, efficiency: float) -> float:
    """Power to the grid [W] for the shaft power the machine absorbs [W].

    Generating (shaft power ≥ 0): the grid receives ``efficiency`` of it;
    motoring: the grid supplies the shaft power divided by ``efficiency``.
    """
    return efficiency * shaft_power if shaft_power >= 0.0 else shaft_power / efficiency


class WinchMotor(Fmi2Slave):
    """Drum and electric machine of the ground station (pythonfmu slave).

    Parameters
    ----------
    **kwargs
        Passed by pythonfmu's runtime (``instance_name``, ``resources``).
    """

    author = "kitecosim developers"
    description = (
        "Drum and electric machine of a pumping kite ground station: "
        "J*domega/dt = T*r_d - k_m*u_e, reel-out positive (pythonfmu implementation)"
    )

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        for name, value in DEFAULTS.items():
            setattr(self, name, value)
        self.tension = 0.0
        self.u_e = 0.0
        # continuous states, valid once initialisation mode is left
        self.length = DEFAULTS["length_start"]
        self.speed_omega = 0.0
        self.initialised = False
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        for name in DEFAULTS:  # value references 0..6, as in the C unit
            self._register(name, Fmi2Causality.parameter, fixed, initial=Fmi2Initial.exact)
        for name in ("tension", "u_e"):  # 7, 8
            self._register(name, Fmi2Causality.input, continuous)
        outputs = {  # 9..15
            "tether_length": self._tether_length,
            "reel_speed": self._reel_speed,
            "reel_acceleration": self._reel_acceleration,
            "omega": self._omega,
            "motor_torque": self._motor_torque,
            "power_mechanical": self._power_mechanical,
            "power_electric": self._power_electric,
        }
        output = Fmi2Causality.output
        for name, getter in outputs.items():
            self._register(name, output, continuous, initial=Fmi2Initial.calculated, getter=getter)

    def _register(
        self, name: str, causality: Fmi2Causality, variability: Fmi2Variability, **options: Any
    ) -> None:
        """Declare the Real variable ``name`` (the next value reference)."""
        self.register_variable(Real(name, causality=causality, variability=variability, **options))

    # ---------------------------------------------------------------- model

    def _state(self) -> tuple[float, float]:
        """Tether length [m] and drum speed [rad/s]; the start values until initialised."""
        if self.initialised:
            return self.length, self.speed_omega
        return self.length_start, self.speed_start / self.drum_radius

    def _angular_acceleration(self) -> float:
        """dω/dt [rad/s²] from J dω/dt = T r_d − k_m u_e."""
        return (self.tension * self.drum_radius - self.torque_constant * self.u_e) / self.inertia

    def _tether_length(self) -> float:
        return self._state()[0]

    def _omega(self) -> float:
        return self._state()[1]

    def _reel_speed(self) -> float:
        return self.drum_radius * self._state()[1]

    def _reel_acceleration(self) -> float:
        return self.drum_radius * self._angular_acceleration()

    def _motor_torque(self) -> float:
        return -self.torque_constant * self.u_e

    def _power_mechanical(self) -> float:
        return self.tension * self._reel_speed()

    def _power_electric(self) -> float:
        return electric_power(-self._motor_torque() * self._state()[1], self.efficiency)

    def _check_parameters(self) -> str:
        """Empty if every parameter is admissible, else what is wrong (as the C unit)."""
        positive = ("drum_radius", "inertia", "torque_constant", "length_start")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                return f"{name} = {value!r} must be > 0"
        if not (0.0 < self.efficiency <= 1.0):
            return f"efficiency = {self.efficiency!r} must be in (0, 1]"
        if not (1e-6 <= self.solver_step <= 10.0):
            return f"solver_step = {self.solver_step!r} s must be in [1e-6, 10]"
        if not (math.isfinite(self.speed_start) and abs(self.speed_start) <= 1e3):
            return f"speed_start = {self.speed_start!r} m/s must be in [-1000, 1000]"
        return ""

    # ---------------------------------------------------------------- FMI

    def exit_initialization_mode(self) -> None:
        """Initial states from the start parameters."""
        problem = self._check_parameters()
        if problem:
            self.log(problem, Fmi2Status.error)
            raise ValueError(problem)
        self.length, self.speed_omega = self._state()
        self.initialised = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance the drum over [t, t + h] with the inputs held (exact solution)."""
        if not (self.length > 0.0):
            self.log(
                f"tether_length = {self.length:g} m: the drum is empty (length must stay > 0)",
                Fmi2Status.error,
            )
            return False
        h = step_size
        a = self._angular_acceleration()
        length = self.length + self.drum_radius * (self.speed_omega * h + 0.5 * a * h * h)
        if not (math.isfinite(length) and length > 0.0):
            self.log(
                f"tether_length = {length:g} m at t = {current_time + h:.17g} s: "
                "the drum is empty (length must stay > 0)",
                Fmi2Status.error,
            )
            return False
        self.length = length
        self.speed_omega = self.speed_omega + a * h
        return True

    def _get_fmu_state(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in STATE}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        for name, value in state.items():
            setattr(self, name, value)

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description plus the units of the contract."""
        root = super().to_xml(model_options or {})
        definitions = Element("UnitDefinitions")
        for unit in dict.fromkeys(UNITS.values()):
            node = SubElement(definitions, "Unit", name=unit)
            if BASE_UNITS[unit]:
                SubElement(node, "BaseUnit", BASE_UNITS[unit])
        # FMI 2 order: CoSimulation, UnitDefinitions, ..., LogCategories, ...
        position = [child.tag for child in root].index("CoSimulation") + 1
        root.insert(position, definitions)
        for variable in root.iter("ScalarVariable"):
            real = variable.find("Real")
            if real is not None:
                real.set("unit", UNITS[variable.get("name", "")])
        # FMI 2 wants every output with initial="calculated" in InitialUnknowns;
        # pythonfmu 0.7 writes none, which `fmpy validate` reports. List them as
        # pythonfmu lists the outputs: no dependencies attribute, i.e. "depends
        # on everything".
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs") if structure is not None else None
        if outputs is not None and structure.find("InitialUnknowns") is None:
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", dict(unknown.attrib))
        return root


def build(dest: Path) -> Path:
    """Build ``WinchMotor.fmu`` from this file into the folder ``dest``; returns its path.

    Run in a fresh process (``python pythonfmu_winch.py DEST``) when the
    caller must not import this module under pythonfmu's import rules.
    """
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    return FmuBuilder.build_FMU(
        Path(__file__),
        dest=dest,
        canGetAndSetFMUstate=True,
        needsExecutionTool=True,
    )


if __name__ == "__main__":
    import sys

    print(build(Path(sys.argv[1])))

"""The plant's parameters as a scenario states them, for the models that are not the FMUs.

A scenario sets a plant FMU's parameter under the component that runs it
(:data:`PLANT_COMPONENTS`, the names of ``systems/kite_plant``)::

    [units.kite.parameters]
    mass = 10.0               # KitePlant.mass [kg]
    [units.winch.parameters]
    inertia = 2.25            # WinchMotor.inertia [kg m^2]
    [units.wind.parameters]
    wind_nominal = 12.0       # DrydenWind.wind_nominal [m/s]

The FMUs read these themselves. Everything else that models the same kite (the
tracking controller's model, the optimiser, the equilibria, the dive's start state)
takes them from here: :func:`kite_parameters_from_units` reads each field of
:class:`~orchestrator.kite.model.KiteParameters` where
:data:`~orchestrator.kite.model.PARAMETER_SOURCES` puts it, and
:func:`nominal_wind_from_units` the nominal wind. A value the scenario does not
state is the FMU's declared default, so the two sides cannot differ.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from orchestrator.errors import KiteModelError, ScenarioError, WindProfileError
from orchestrator.kite.model import PARAMETER_SOURCES, KiteParameters
from orchestrator.kite.parameters import real_start
from orchestrator.kite.wind_profile import PROFILE_KINDS, WIND_PROFILE_SOURCES, WindProfile

__all__ = [
    "NOMINAL_WIND_SOURCE",
    "PLANT_COMPONENTS",
    "kite_parameter_keys",
    "kite_parameters_from_units",
    "nominal_wind_from_units",
    "wind_profile_from_units",
    "scenario_parameter_key",
]

#: the component of the plant system (``systems/kite_plant``) that runs each plant FMU
PLANT_COMPONENTS: dict[str, str] = {
    "KitePlant": "kite",
    "WinchMotor": "winch",
    "DrydenWind": "wind",
}
#: the nominal wind W_n [m/s] along x: (unit, variable) of the FMU that declares it
NOMINAL_WIND_SOURCE: tuple[str, str] = ("DrydenWind", "wind_nominal")


def scenario_parameter_key(unit: str, variable: str) -> str:
    """The dotted scenario key of a plant FMU's parameter:
    ``("WinchMotor", "inertia")`` -> ``"units.winch.parameters.inertia"``."""
    return f"units.{PLANT_COMPONENTS[unit]}.parameters.{variable}"


def kite_parameter_keys() -> dict[str, str]:
    """Field of :class:`~orchestrator.kite.model.KiteParameters` -> its scenario key
    (``"drum_inertia"`` -> ``"units.winch.parameters.inertia"``)."""
    return {name: scenario_parameter_key(*source) for name, source in PARAMETER_SOURCES.items()}


def _stated(
    units: Mapping[str, object] | None, unit: str, variable: str, file: str
) -> float | None:
    """The number a scenario's ``units`` table gives a plant parameter, or None."""
    table = (units or {}).get(PLANT_COMPONENTS[unit])
    params = table.get("parameters") if isinstance(table, Mapping) else None
    if not isinstance(params, Mapping) or variable not in params:
        return None
    value = params[variable]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        key = scenario_parameter_key(unit, variable)
        raise ScenarioError(file, key, f"must be a finite number, got {value!r}")
    return float(value)


def kite_parameters_from_units(
    units: Mapping[str, object] | None, file: str = "<scenario>"
) -> KiteParameters:
    """The kite's and winch's parameters a scenario states.

    Parameters
    ----------
    units : Mapping or None
        The scenario document's ``units`` table (``{"kite": {"parameters": {...}}}``).
    file : str
        The scenario file (or the option that gave the values), for messages.

    Returns
    -------
    KiteParameters
        Each field from its key of :func:`kite_parameter_keys`; the FMU's default
        where the scenario states none.

    Raises
    ------
    ScenarioError
        Naming the key of a value that is not a finite number or that the model
        refuses (a mass <= 0, ...).
    """
    stated = {}
    for name, (unit, variable) in PARAMETER_SOURCES.items():
        value = _stated(units, unit, variable, file)
        if value is not None:
            stated[name] = value
    try:
        return KiteParameters(**stated)
    except KiteModelError as exc:
        key = scenario_parameter_key(*PARAMETER_SOURCES[exc.name])
        raise ScenarioError(file, key, f"{exc.value!r}: {exc.reason}") from exc


def nominal_wind_from_units(units: Mapping[str, object] | None, file: str = "<scenario>") -> float:
    """The nominal wind W_n [m/s] a scenario states (``units.wind.parameters.wind_nominal``,
    else the DrydenWind FMU's default).

    Raises
    ------
    ScenarioError
        Naming the key of a value that is not a finite number > 0.
    """
    value = _stated(units, *NOMINAL_WIND_SOURCE, file)
    if value is None:
        return real_start(*NOMINAL_WIND_SOURCE)
    if not value > 0.0:
        key = scenario_parameter_key(*NOMINAL_WIND_SOURCE)
        raise ScenarioError(file, key, f"must be > 0, got {value!r}")
    return value


def wind_profile_from_units(
    units: Mapping[str, object] | None, file: str = "<scenario>"
) -> WindProfile:
    """The nominal wind's height profile W_n(z) a scenario states: the DrydenWind
    parameters of :data:`~orchestrator.kite.wind_profile.WIND_PROFILE_SOURCES`
    (``units.wind.parameters.wind_profile`` 0/1/2, ``reference_height``,
    ``roughness_length``, ``shear_exponent`` and ``wind_nominal``), the FMU's default
    where the scenario states none (the constant 10 m/s).

    Raises
    ------
    ScenarioError
        Naming the key of a value that is not a finite number, a ``wind_profile`` that
        is not 0, 1 or 2, or a profile the values cannot build (z0 >= z_ref, ...).
    """
    fields: dict[str, object] = {}
    for field, variable in WIND_PROFILE_SOURCES.items():
        value = _stated(units, "DrydenWind", variable, file)
        if value is None:
            continue
        if field == "kind":
            if value not in (0.0, 1.0, 2.0):
                key = scenario_parameter_key("DrydenWind", variable)
                raise ScenarioError(file, key, f"must be 0, 1 or 2, got {value!r}")
            fields[field] = PROFILE_KINDS[int(value)]
        else:
            fields[field] = value
    try:
        return WindProfile(**fields)  # type: ignore[arg-type]
    except WindProfileError as exc:
        key = scenario_parameter_key("DrydenWind", WIND_PROFILE_SOURCES[exc.name])
        raise ScenarioError(file, key, f"{exc.value!r}: {exc.reason}") from exc

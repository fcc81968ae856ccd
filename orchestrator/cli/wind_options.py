"""The options that choose the nominal wind's height profile W_n(z) of an analysis verb.

``--wind-profile constant|log|power`` with ``--roughness-length`` (log),
``--shear-exponent`` (power law) and ``--reference-height``, the height where W_n is the
verb's nominal wind speed; ``--wind-height`` moves that speed to another height (a number
of metres, or ``start``: the dive's start height r̄ cos θ̄) by rescaling W_n(z_ref).
Every value is checked by :class:`~orchestrator.kite.wind_profile.WindProfile`; a bad one
is a :class:`~orchestrator.errors.UsageError` naming its option (one line, exit status 2).
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from orchestrator.errors import UsageError, WindProfileError

if TYPE_CHECKING:
    from orchestrator.kite.wind_profile import WindProfile

__all__ = ["add_wind_profile_options", "wind_profile_from_args"]

#: WindProfile field -> the option that gives it
_OPTIONS = {
    "roughness_length": "--roughness-length",
    "exponent": "--shear-exponent",
    "reference_height": "--reference-height",
}
#: the options that only one kind reads
_KIND_OF_OPTION = {"roughness_length": "log", "exponent": "power"}


def add_wind_profile_options(p: argparse.ArgumentParser) -> None:
    """Add ``--wind-profile``, ``--roughness-length``, ``--shear-exponent``,
    ``--reference-height`` and ``--wind-height`` to ``p``."""
    g = p.add_argument_group("wind shear (W_n(z); default: constant)")
    # the kinds are checked by WindProfile (not imported here: casadi at every start)
    g.add_argument("--wind-profile", default="constant", metavar="constant|log|power")
    g.add_argument("--roughness-length", type=float, metavar="M", help="z0 [m] (log; 0.1)")
    g.add_argument("--shear-exponent", type=float, metavar="A", help="a (power law; 1/7)")
    g.add_argument(
        "--reference-height", type=float, metavar="M", help="z_ref [m] where W_n is given (10)"
    )
    g.add_argument(
        "--wind-height",
        metavar="M|start",
        help="give W_n at this height instead of z_ref: metres, or 'start' (r cos theta_start)",
    )


def wind_profile_from_args(
    args: argparse.Namespace, speed: float, start_height: float
) -> WindProfile:
    """The profile the options state, W_n(z_ref) (or W_n at ``--wind-height``) = ``speed``.

    Parameters
    ----------
    args : argparse.Namespace
        With the options of :func:`add_wind_profile_options`.
    speed : float
        The verb's nominal wind speed [m/s].
    start_height : float
        The height ``--wind-height start`` stands for [m].

    Returns
    -------
    WindProfile
        The constant ``speed`` without ``--wind-profile``.

    Raises
    ------
    UsageError
        An option of another kind, a value the profile refuses, a bad ``--wind-height``.
    """
    from orchestrator.kite.wind_profile import WindProfile

    kind = args.wind_profile
    fields: dict[str, float] = {}
    for field, option in _OPTIONS.items():
        value = getattr(args, option[2:].replace("-", "_"))
        if value is None:
            continue
        needs = _KIND_OF_OPTION.get(field)
        if kind == "constant" or (needs is not None and needs != kind):
            wanted = needs or "log or power"
            raise UsageError.invalid(option, value, f"needs --wind-profile {wanted}")
        fields[field] = value
    if args.wind_height is not None and kind == "constant":
        raise UsageError.invalid("--wind-height", args.wind_height, "needs --wind-profile")
    try:
        profile = WindProfile(speed, kind, **fields)  # type: ignore[arg-type]
        if args.wind_height is None:
            return profile
        height = _height(args.wind_height, start_height)
        return profile.scaled_to(height, speed)
    except WindProfileError as exc:
        if exc.name == "reference_height" and args.reference_height is None:
            z0 = args.roughness_length
            reason = f"must be below --reference-height's default {exc.value!r} m"
            raise UsageError.invalid("--roughness-length", z0, reason) from exc
        option = _OPTIONS.get(exc.name, "--wind-height" if exc.name == "z" else "--wind-profile")
        raise UsageError.invalid(option, exc.value, exc.reason) from exc


def _height(text: str, start_height: float) -> float:
    if text == "start":
        return start_height
    try:
        height = float(text)
    except ValueError:
        height = math.nan
    if not (math.isfinite(height) and height > 0.0):
        raise UsageError.invalid("--wind-height", text, "must be a height [m] > 0 or 'start'")
    return height

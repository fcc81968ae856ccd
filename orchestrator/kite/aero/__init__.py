"""Aerodynamic polar of the kite: file format, C¹ interpolation, AERODAS model.

* :mod:`orchestrator.kite.aero.polar`: :class:`Polar`, :func:`read_polar`,
  :func:`write_polar`, :func:`hermite_coefficients` (the interpolation rule
  shared with the KitePlant C code).
* :mod:`orchestrator.kite.aero.aerodas`: Spera's AERODAS pre-/post-stall model.
* :mod:`orchestrator.kite.aero.build_default_polar`: builds the default NACA 4415
  polar file from :class:`PolarParameters`.
"""

from orchestrator.kite.aero.polar import (
    HermiteCoefficients,
    Polar,
    PolarError,
    hermite_coefficients,
    read_polar,
    write_polar,
)

__all__ = [
    "HermiteCoefficients",
    "Polar",
    "PolarError",
    "hermite_coefficients",
    "read_polar",
    "write_polar",
]

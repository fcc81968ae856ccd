"""Numbers every layer shares: unit conversions that are no unit system's and no model's.

Neutral ground (see ``docs/architecture.md``): it knows no unit, no kite and no study.
"""

from __future__ import annotations

import math

__all__ = ["DEG"]

#: One degree in radians: ``x_deg * DEG`` is ``x`` in rad, ``x_rad / DEG`` in deg.
DEG = math.pi / 180.0

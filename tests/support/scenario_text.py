"""Pieces of scenario TOML shared by the tests that write their own scenarios."""

from __future__ import annotations


def constant_inputs(u_alpha: float, u_e: float) -> str:
    """A Python unit ``inputs`` holding the kite's pitch motor voltage ``u_alpha`` [V] and
    the winch's motor voltage ``u_e`` [V] constant, and its two connections: ``connections[0]`` to
    ``kite.u_alpha``, ``connections[1]`` to ``winch.u_e`` (TOML, ending in a newline)."""
    return f"""[python_units.inputs]
class = "constant"
options = {{ values = {{ u_alpha = {u_alpha}, u_e = {u_e} }} }}
[[connections]]
from = "inputs.u_alpha"
to = "kite.u_alpha"
[[connections]]
from = "inputs.u_e"
to = "winch.u_e"
"""

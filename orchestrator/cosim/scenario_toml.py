"""A scenario document written as TOML (:func:`dump_scenario`, the inverse of reading it
with :mod:`tomllib`): run folders, campaign stores and exports write the scenarios they ran
with it, and ``describe`` spells values as a scenario writes them."""

from __future__ import annotations

import math
import re

from orchestrator.errors import ScenarioError

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _toml_key(key: str) -> str:
    """A TOML key: bare where it may be, else quoted (``"inner.b"``, a flat unit name)."""
    if _BARE_KEY.fullmatch(key):
        return key
    return '"' + key.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_value(value: object, key: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ScenarioError("<scenario>", key, f"{value!r} cannot be written to TOML")
        return repr(value)  # shortest text that reads back to the same double
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v, key) for v in value) + "]"
    if isinstance(value, dict):
        return (
            "{ "
            + ", ".join(
                f"{_toml_key(k)} = {_toml_value(v, f'{key}.{k}')}" for k, v in value.items()
            )
            + " }"
        )
    raise ScenarioError("<scenario>", key, f"{type(value).__name__} cannot be written to TOML")


def dump_scenario(data: dict) -> str:
    """TOML text of a scenario document (the inverse of reading it with tomllib).

    Tables become ``[a.b]`` sections, lists of tables ``[[a]]``; floats are written
    with ``repr`` so that every value reads back bit for bit.
    """
    lines: list[str] = []

    def table(prefix: str, body: dict) -> None:
        scalars = {
            k: v
            for k, v in body.items()
            if not isinstance(v, dict)
            and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))
        }
        if prefix and (scalars or not body):
            lines.append(f"\n[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v, f'{prefix}.{k}' if prefix else k)}")
        for k, v in body.items():
            name = f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k)
            if isinstance(v, dict):
                table(name, v)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    for ik, iv in item.items():
                        lines.append(f"{_toml_key(ik)} = {_toml_value(iv, f'{name}.{ik}')}")

    table("", data)
    return "\n".join(lines).lstrip("\n") + "\n"


__all__ = ["dump_scenario"]

"""The package's layers and size limits (issue 11; the map is ``docs/architecture.md``).

Read from the sources with :mod:`ast`, so that the rules hold for every import, at module
level or inside a function:

- ``orchestrator.cosim`` imports nothing of ``kite``, ``dive`` or ``cli``; ``kite`` nothing of
  ``dive`` or ``cli``; ``dive`` nothing of ``cli``. The neutral modules (``errors``, ``paths``,
  ``compat``) import no layer at all.
- No module imports an underscore name from another module.
- No module is over 700 lines, no class over 400, no function over 100, unless the line
  above its ``def`` is a ``# size:`` comment that says why it is one step.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

from orchestrator.paths import REPO_ROOT

PACKAGE = REPO_ROOT / "orchestrator"
LAYERS = ("cosim", "kite", "dive", "cli")
#: what each layer may import (besides itself and the neutral modules)
ALLOWED = {
    "cosim": set(),
    "kite": {"cosim"},
    "dive": {"cosim", "kite"},
    "cli": {"cosim", "kite", "dive"},
    "neutral": set(),
    "package": {"cosim"},  # orchestrator/__init__.py: ``orchestrator.run``
}
NEUTRAL = {"errors", "paths", "compat", "constants"}
MAX_MODULE_LINES = 700
MAX_CLASS_LINES = 400
MAX_FUNCTION_LINES = 100
SIZE_MARK = "# size:"


@dataclass(frozen=True)
class Module:
    name: str  # dotted
    path: Path
    tree: ast.Module
    lines: list[str]

    @property
    def layer(self) -> str:
        parts = self.name.split(".")
        if len(parts) == 1:
            return "package"
        if parts[1] in LAYERS:
            return parts[1]
        assert parts[1] in NEUTRAL, f"{self.path}: a module outside the layers ({parts[1]})"
        return "neutral"


def modules() -> list[Module]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(REPO_ROOT).with_suffix("")
        parts = list(relative.parts)
        if parts[-1] == "__init__":
            parts.pop()
        text = path.read_text()
        found.append(Module(".".join(parts), path, ast.parse(text), text.splitlines()))
    return found


def imports(module: Module) -> list[tuple[int, str, list[str]]]:
    """(line, imported module, imported names) of every import of ``orchestrator``."""
    found = []
    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append((node.lineno, alias.name, []))
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{module.path}:{node.lineno}: a relative import"
            names = [alias.name for alias in node.names]
            found.append((node.lineno, node.module or "", names))
    return [item for item in found if item[1].split(".")[0] == "orchestrator"]


def layer_of(dotted: str) -> str:
    parts = dotted.split(".")
    if len(parts) == 1:
        return "package"
    return parts[1] if parts[1] in LAYERS else "neutral"


ALL = modules()


def test_the_package_has_its_layers() -> None:
    # guards the test itself: a move that empties a layer would make the rules vacuous
    counts = {layer: sum(m.layer == layer for m in ALL) for layer in LAYERS}
    assert all(n >= 3 for n in counts.values()), counts


def layer_violations(found: list[Module]) -> list[str]:
    wrong = []
    for module in found:
        for line, target, names in imports(module):
            # ``from orchestrator import x`` names a module of the package too
            targets = [target] if target != "orchestrator" else [f"orchestrator.{n}" for n in names]
            for dotted in targets:
                layer = layer_of(dotted)
                if layer == module.layer and layer != "neutral":
                    continue
                if layer == "neutral" and module.layer != "neutral":
                    continue
                if layer not in ALLOWED[module.layer]:
                    wrong.append(f"{module.path.relative_to(REPO_ROOT)}:{line}: {dotted}")
    return wrong


def underscore_violations(found: list[Module]) -> list[str]:
    wrong = []
    for module in found:
        for line, target, names in imports(module):
            private = [n for n in names if n.startswith("_") and not n.startswith("__")]
            if private and target != module.name:
                wrong.append(f"{module.path.relative_to(REPO_ROOT)}:{line}: {target} {private}")
    return wrong


def _marked(module: Module, node: ast.AST) -> bool:
    first = min([node.lineno, *(d.lineno for d in getattr(node, "decorator_list", []))])
    above = module.lines[first - 2].strip() if first >= 2 else ""
    return above.startswith(SIZE_MARK) and len(above) > len(SIZE_MARK) + 10


def size_violations(found: list[Module]) -> list[str]:
    wrong = []
    for module in found:
        where = module.path.relative_to(REPO_ROOT)
        if len(module.lines) > MAX_MODULE_LINES:
            wrong.append(f"{where}: {len(module.lines)} lines (module, max {MAX_MODULE_LINES})")
        for node in ast.walk(module.tree):
            if isinstance(node, ast.ClassDef):
                limit = MAX_CLASS_LINES
            elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                limit = MAX_FUNCTION_LINES
            else:
                continue
            size = node.end_lineno - node.lineno + 1
            if size > limit and not _marked(module, node):
                wrong.append(f"{where}:{node.lineno}: {node.name} {size} lines (max {limit})")
    return wrong


def test_dependencies_point_down_only() -> None:
    wrong = layer_violations(ALL)
    assert not wrong, "imports against the layers:\n" + "\n".join(wrong)


def test_no_module_imports_an_underscore_name_of_another() -> None:
    wrong = underscore_violations(ALL)
    assert not wrong, "underscore names imported:\n" + "\n".join(wrong)


def test_modules_classes_and_functions_stay_small() -> None:
    wrong = size_violations(ALL)
    assert not wrong, "over the size limits:\n" + "\n".join(wrong)


def made_up(name: str, text: str) -> Module:
    path = PACKAGE / Path(*name.split(".")[1:]).with_suffix(".py")
    return Module(name, path, ast.parse(text), text.splitlines())


LONG_BODY = "".join(f"    x{i} = {i}\n" for i in range(100))


@pytest.mark.parametrize(
    "module, check",
    [
        (made_up("orchestrator.cosim.made_up", "from orchestrator.dive.control import DEG\n"),
         layer_violations),
        (made_up("orchestrator.kite.made_up", "def f():\n    import orchestrator.cli.main\n"),
         layer_violations),
        (made_up("orchestrator.errors", "from orchestrator.cosim import master\n"),
         layer_violations),
        (made_up("orchestrator.dive.made_up", "from orchestrator.cosim.fmu import _failed_call\n"),
         underscore_violations),
        (made_up("orchestrator.cli.made_up", "def f():\n" + LONG_BODY), size_violations),
        (made_up("orchestrator.cli.made_up", "# size:\ndef f():\n" + LONG_BODY),
         size_violations),  # a mark without a reason does not count
    ],
)
def test_the_rules_catch_a_violation(module: Module, check: object) -> None:
    assert len(check([module])) == 1  # type: ignore[operator]


def test_a_reasoned_size_mark_and_allowed_imports_pass() -> None:
    fine = [
        made_up("orchestrator.cli.made_up", "# size: one table of options, read top down\n"
                "def f():\n" + LONG_BODY),
        made_up("orchestrator.dive.made_up", "from orchestrator.cosim.master import Master\n"
                "from orchestrator.kite.model import KiteModel\n"
                "from orchestrator.errors import X\n"),
        made_up("orchestrator.cosim.made_up", "from orchestrator.cosim.fmu import FmuUnit\n"),
    ]
    assert not layer_violations(fine) + underscore_violations(fine) + size_violations(fine)


def test_the_map_names_every_module_of_every_layer() -> None:
    # docs/architecture.md is the map a newcomer reads: a module missing there is lost
    text = (REPO_ROOT / "docs" / "architecture.md").read_text()
    missing = []
    for layer in LAYERS:
        for entry in sorted((PACKAGE / layer).iterdir()):
            if entry.name.startswith("__") or entry.suffix not in {".py", ".c", ""}:
                continue
            shown = f"`{entry.name}/`" if entry.is_dir() else entry.name
            if shown not in text:
                missing.append(f"{layer}/{entry.name}")
    assert not missing, f"docs/architecture.md does not name {missing}"

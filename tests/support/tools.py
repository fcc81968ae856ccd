"""Command-line tools that pip installs, found from the interpreter that runs the tests.

A tool is looked up in the folder of ``sys.executable`` (a venv's ``bin/``), never on the
caller's ``PATH``: ``make test`` does not put ``.venv/bin`` on ``PATH``, and a machine with a
global copy of a tool would otherwise test that copy instead of the declared one.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def interpreter_tool(name: str, package: str) -> Path:
    """The console script ``name`` installed beside ``sys.executable``.

    Parameters
    ----------
    name : str
        The script, e.g. ``"fmutool"``.
    package : str
        The pip package that installs it (named in the failure message).
    """
    # not .resolve(): a venv's python is a symlink to the base interpreter, whose bin/
    # does not hold the venv's scripts
    path = Path(sys.executable).parent / name
    if not path.is_file():
        pytest.fail(f"{name} (pip {package}) is not installed beside {sys.executable}")
    return path


def fmpy_compiled_copy(fmu: Path, folder: Path) -> Path:
    """A copy of ``fmu`` in ``folder`` whose binary ``fmpy compile`` rebuilt from the
    archive's sources/ alone (fails the test if the build fails).

    Parameters
    ----------
    fmu : Path
        The FMU (FMI 2.0 or 3.0).
    folder : Path
        Where the copy goes, under the FMU's file name.
    """
    copy = folder / fmu.name
    shutil.copy(fmu, copy)
    result = subprocess.run(
        [str(interpreter_tool("fmpy", "fmpy")), "compile", str(copy)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return copy

"""The command line run as a user runs it: ``python -m orchestrator.cli`` in a new process."""

from __future__ import annotations

import subprocess
import sys

from orchestrator.paths import REPO_ROOT


def run_cli(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    """Run ``kitecosim *args`` from the repository root and capture its output.

    Parameters
    ----------
    *args : str
        The command line after the program name, e.g. ``"optimize", "--json"``.
    timeout : float
        Seconds before the process is killed and ``subprocess.TimeoutExpired`` raised.
    """
    return subprocess.run(
        [sys.executable, "-m", "orchestrator.cli", *args],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=timeout,
    )

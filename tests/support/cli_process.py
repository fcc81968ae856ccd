"""The command line run as a user runs it: ``python -m orchestrator.cli`` in a new process
(:func:`run_cli`), or its ``main`` in this one (:func:`run_cli_in_process`)."""

from __future__ import annotations

import contextlib
import io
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


def run_cli_in_process(*args: str) -> subprocess.CompletedProcess[str]:
    """:func:`run_cli` in this process: ``main(args)`` from the repository root, its
    stdout and stderr captured, ``SystemExit`` (argparse's exit 2) taken as the exit code.

    The same command line and outcome at a fraction of the cost: the process's caches
    (the casadi models, the compiled blocks, the polar) serve every call after the first.
    Use :func:`run_cli` where the process itself matters (imports, signals, exit).
    """
    from orchestrator.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with (
        contextlib.chdir(REPO_ROOT),
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else 1
    return subprocess.CompletedProcess(["kitecosim", *args], code, out.getvalue(), err.getvalue())

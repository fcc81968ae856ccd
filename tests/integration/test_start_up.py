"""What the command line imports before it has work for a library (issue 15, seconds to
the first result): its start-up imports neither pandas, scipy.optimize nor matplotlib;
``optimize`` needs none of them; ``dive --no-plot`` needs pandas (its result table) but
neither scipy.optimize nor matplotlib. Each checked in a new process, by the modules it
holds at exit (not by time)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.paths import REPO_ROOT

HEAVY = ("pandas", "scipy.optimize", "matplotlib")

#: run the CLI's main on argv in this new process, then print which HEAVY modules it holds
_PROBE = """
import json, sys
argv = json.loads(sys.argv[1])
if argv:
    from orchestrator.cli.main import main
    code = main(argv)
else:
    import orchestrator.cli.main
    code = 0
print(json.dumps([code, sorted(m for m in {heavy} if m in sys.modules)]))
"""


def _imported(argv: list[str]) -> tuple[int, list[str]]:
    done = subprocess.run(
        [sys.executable, "-c", _PROBE.format(heavy=HEAVY), json.dumps(argv)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    code, modules = json.loads(done.stdout.strip().splitlines()[-1])
    return code, modules


def test_the_start_up_imports_no_heavy_library() -> None:
    assert _imported([]) == (0, [])


def test_optimize_imports_no_heavy_library() -> None:
    argv = ["optimize", "--alpha-crit-deg", "-2", "--sigma-ref-deg", "6", "--json"]
    assert _imported(argv) == (0, [])


@pytest.mark.usefixtures("fmu_paths")
def test_a_dive_without_plots_imports_pandas_only(tmp_path: Path) -> None:
    argv = ["dive", "--no-plot", "--quiet", "--out", str(tmp_path)]
    assert _imported(argv) == (0, ["pandas"])

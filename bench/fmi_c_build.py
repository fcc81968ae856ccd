"""Compiling the benchmarks' plain-C FMU drivers (``bench/*.c``) against fmpy's FMI 2 headers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parent
sys.path.insert(0, str(BENCH.parent / "tests"))
from support.kc_native import FMI_HEADERS  # noqa: E402


def compile_bench_program(source_name: str, out_dir: Path, *flags: str) -> Path:
    """Compile ``bench/<source_name>`` with ``gcc -O2 -std=c11`` into ``out_dir``.

    Parameters
    ----------
    source_name : str
        The C file in ``bench/``, e.g. ``"native_driver.c"``.
    out_dir : Path
        Where the executable goes (named as the source without ``.c``).
    *flags : str
        Further compiler options, e.g. ``"-Wall"``.

    Returns
    -------
    Path
        The executable (it loads the FMUs with ``dlopen``).
    """
    source = BENCH / source_name
    exe = out_dir / source.stem
    subprocess.run(
        [
            "gcc",
            "-O2",
            "-std=c11",
            *flags,
            "-I",
            str(FMI_HEADERS),
            str(source),
            "-o",
            str(exe),
            "-ldl",
        ],
        check=True,
    )
    return exe

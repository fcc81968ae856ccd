"""Build and run ``tests/support/kc_fmu_driver.c``, the plain-C FMU driver used
for the memory checks (tests/fmus/test_fmu_memory.py, bench/sanitize.py)."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy

DRIVER_SOURCE = Path(__file__).resolve().parent / "kc_fmu_driver.c"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
SANITIZE_FLAGS = [
    "-fsanitize=address,undefined",
    "-fno-omit-frame-pointer",
    "-fno-sanitize-recover=all",
]


def compile_driver(out_dir: Path, sanitize: bool = False) -> Path:
    """Compile the driver (optionally with ASan + UBSan) into ``out_dir``."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler (cc/gcc) on PATH")
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / ("kc_fmu_driver_asan" if sanitize else "kc_fmu_driver")
    command = [
        compiler,
        "-std=c11",
        "-O1" if sanitize else "-O2",
        "-g",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        *(SANITIZE_FLAGS if sanitize else []),
        f"-I{FMI_HEADERS}",
        "-o",
        str(exe),
        str(DRIVER_SOURCE),
        "-ldl",
        "-lm",
    ]
    subprocess.run(command, check=True, capture_output=True, text=True)
    return exe


def unzip_fmu(fmu: Path, out_dir: Path) -> Path:
    """Extract an FMU into ``out_dir/<name>`` (fresh) and return that folder."""
    target = out_dir / fmu.stem
    if target.exists():
        shutil.rmtree(target)
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(target)
    return target


def links_sanitizer(unzipped: Path) -> bool:
    """Was this unzipped FMU's binary built with AddressSanitizer?"""
    return any(b"libasan" in so.read_bytes() for so in unzipped.glob("binaries/*/*.so"))


def parse_fields(line: str) -> dict[str, str]:
    """``key=value`` pairs of one output line of the driver."""
    return dict(re.findall(r"(\w+)=(\S+)", line))

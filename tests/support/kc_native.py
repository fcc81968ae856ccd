"""Build and run the plain-C helpers of the FMU tests: ``tests/support/kc_fmu_driver.c``,
the FMU driver of the memory checks (tests/fmus/test_fmu_memory.py, bench/sanitize.py),
and ``tests/support/kc_variable_dump.c``, which prints a unit's compiled variable table
(tests/fmus/test_variable_tables.py)."""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import fmpy

DRIVER_SOURCE = Path(__file__).resolve().parent / "kc_fmu_driver.c"
VARIABLE_DUMP_SOURCE = Path(__file__).resolve().parent / "kc_variable_dump.c"
FMI_HEADERS = Path(fmpy.__file__).parent / "c-code"
SANITIZE_FLAGS = [
    "-fsanitize=address,undefined",
    "-fno-omit-frame-pointer",
    "-fno-sanitize-recover=all",
]


#: the KcType and KcKind enums of models/common/kc_model.h, in order
C_TYPES = ("Real", "Integer", "Boolean", "String")
C_KINDS = ("parameter", "input", "output")


def _compiler() -> str:
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise RuntimeError("no C compiler (cc/gcc) on PATH")
    return compiler


def compile_driver(out_dir: Path, sanitize: bool = False) -> Path:
    """Compile the driver (optionally with ASan + UBSan) into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / ("kc_fmu_driver_asan" if sanitize else "kc_fmu_driver")
    command = [
        _compiler(),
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


@dataclass(frozen=True)
class CVariable:
    """One row of a unit's compiled ``KcVariable`` table (SI units, as in the C code)."""

    value_reference: int
    name: str
    type_name: str
    causality: str
    start: float
    start_text: str
    min: float
    max: float
    min_exclusive: bool


def compiled_variable_table(
    common_dir: Path, unit_dir: Path, out_dir: Path, shared: Sequence[Path] = ()
) -> list[CVariable]:
    """Compile ``kc_variable_dump.c`` with a unit's C sources and read its table.

    Parameters
    ----------
    common_dir : Path
        The glue's folder (``models/common``).
    unit_dir : Path
        The unit's folder (``models/<unit>``).
    out_dir : Path
        Where the executable goes.
    shared : sequence of Path
        Files of other folders the unit is built with (its ``SHARED_SOURCES``,
        orchestrator/kite/fmus.py): the ``.c`` ones compiled, their folders included.

    Returns
    -------
    list of CVariable
        The table's rows in table order.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    exe = out_dir / f"kc_variable_dump_{unit_dir.name}"
    sources = sorted(common_dir.glob("*.c")) + sorted(unit_dir.glob("*.c"))
    sources += [p for p in shared if p.suffix == ".c"]
    shared_dirs = [f"-I{d}" for d in dict.fromkeys(p.parent for p in shared)]
    command = [
        _compiler(),
        "-std=c11",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Werror",
        f"-I{common_dir}",
        f"-I{unit_dir}",
        *shared_dirs,
        f"-I{FMI_HEADERS}",
        "-o",
        str(exe),
        str(VARIABLE_DUMP_SOURCE),
        *map(str, sources),
        "-lm",
    ]
    subprocess.run(command, check=True, capture_output=True, text=True)
    output = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    rows = []
    for line in output.splitlines():
        vr, name, type_index, kind, start, text, low, high, exclusive = line.split("\t")
        rows.append(
            CVariable(
                value_reference=int(vr),
                name=name,
                type_name=C_TYPES[int(type_index)],
                causality=C_KINDS[int(kind)],
                start=float(start),
                start_text=text,
                min=float(low),
                max=float(high),
                min_exclusive=exclusive == "1",
            )
        )
    return rows


def maneuver_command(driver: Path, dirs: dict[str, Path]) -> list[str]:
    """The driver's 20 s open-loop reel-in maneuver of the three unzipped FMUs in ``dirs``."""
    return [
        str(driver),
        "maneuver",
        str(dirs["KitePlant"]),
        str(dirs["WinchMotor"]),
        str(dirs["DrydenWind"]),
        "20",
    ]

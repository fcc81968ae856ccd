"""Build the plant FMUs (``kitecosim build``) from ``models/`` with CMake.

The FMUs land in ``fmus/``: the FMI 2.0 ones as ``fmus/<Id>.fmu``, the FMI 3.0
builds of the plant units (the same model sources with the FMI 3.0 glue layer,
``models/common/fmi3``) as ``fmus/fmi3/<Id>.fmu`` (:data:`FMI3_FMU_DIR`,
``fmu_paths(version=3)``). :func:`ensure_fmus` rebuilds only when an FMU of either
version is missing or older than any file under ``models/``, so every command can
call it cheaply before it needs the FMUs.

Every function takes ``extra``: further FMUs whose model folder is generated
elsewhere (:class:`~orchestrator.cosim.block_fmu.FmuSources`, e.g. the dive's block
FMUs of :mod:`orchestrator.dive.block_fmus`). They are built by the same CMake
project (``-DKC_EXTRA_FMUS``), and their folders and sources count for staleness.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

from orchestrator.cosim.block_fmu import FmuSources
from orchestrator.errors import BuildError
from orchestrator.paths import REPO_ROOT

MODELS_DIR = REPO_ROOT / "models"
FMU_DIR = REPO_ROOT / "fmus"
#: the folder of the FMI 3.0 builds under an FMU folder (``fmus/fmi3``)
FMI3_SUBDIR = "fmi3"
FMI3_FMU_DIR = FMU_DIR / FMI3_SUBDIR
BUILD_DIR = REPO_ROOT / "build" / "cmake"

#: model identifier -> folder under ``models/``
UNITS: dict[str, str] = {
    "KitePlant": "kite_plant",
    "WinchMotor": "winch_motor",
    "DrydenWind": "dryden_wind",
    "KitePlant3D": "kite_plant_3d",
}
#: model identifier -> the files (under ``models/``) a unit compiles and packs beside its
#: own folder's, as ``models/CMakeLists.txt`` lists them: KitePlant3D is built on
#: KitePlant's force-balance helpers, polar and variable rows
SHARED_SOURCES: dict[str, tuple[str, ...]] = {
    "KitePlant3D": (
        "kite_plant/kite_plant.c",
        "kite_plant/kite_plant.h",
        "kite_plant/kite_plant_polar.c",
        "kite_plant/kite_plant_polar.h",
        "kite_plant/kite_plant_vr.h",
        "kite_plant/kite_plant_variables.h",
    ),
}


def unit_sources(name: str) -> list[Path]:
    """The C files (``.c`` and ``.h``) of a plant unit beside the glue's: its folder's
    and its :data:`SHARED_SOURCES`.

    Parameters
    ----------
    name : str
        A model identifier of :data:`UNITS`.

    Returns
    -------
    list of Path
        The files, the unit's folder first.
    """
    folder = MODELS_DIR / UNITS[name]
    own = sorted(p for p in folder.iterdir() if p.suffix in {".c", ".h"})
    return [*own, *(MODELS_DIR / f for f in SHARED_SOURCES.get(name, ()))]


def fmu_paths(
    fmu_dir: Path = FMU_DIR, extra: Sequence[FmuSources] = (), version: int = 2
) -> dict[str, Path]:
    """Paths of the plant FMUs (which may not exist yet).

    Parameters
    ----------
    fmu_dir : Path
        The FMU folder of the build (``fmus/``).
    extra : sequence of FmuSources
        Further FMUs (FMI 2.0 only), whose paths follow the plant's.
    version : int
        2: the FMI 2.0 FMUs ``<fmu_dir>/<Id>.fmu``; 3: the FMI 3.0 builds of the
        plant units, ``<fmu_dir>/fmi3/<Id>.fmu``.

    Returns
    -------
    dict of str to Path
        Model identifier to FMU path.
    """
    if version == 3:
        if extra:
            raise ValueError("fmu_paths: only the plant units have FMI 3.0 builds")
        return {name: fmu_dir / FMI3_SUBDIR / f"{name}.fmu" for name in UNITS}
    if version != 2:
        raise ValueError(f"fmu_paths: version = {version!r}, expected 2 or 3")
    names = [*UNITS, *(model.identifier for model in extra)]
    return {name: fmu_dir / f"{name}.fmu" for name in names}


def _all_paths(fmu_dir: Path, extra: Sequence[FmuSources]) -> list[Path]:
    """Every FMU a build writes: the FMI 2.0 ones and the FMI 3.0 ones."""
    return [*fmu_paths(fmu_dir, extra).values(), *fmu_paths(fmu_dir, version=3).values()]


def _newest_source_mtime(extra: Sequence[FmuSources]) -> float:
    files = [p for p in MODELS_DIR.rglob("*") if "__pycache__" not in p.parts]
    for model in extra:
        files += [*model.folder.rglob("*"), *model.sources]
    return max((p.stat().st_mtime for p in files if p.is_file()), default=0.0)


def is_stale(fmu_dir: Path = FMU_DIR, extra: Sequence[FmuSources] = ()) -> bool:
    """True when an FMU (FMI 2.0 or 3.0) is missing or older than a file under
    ``models/`` (or of an ``extra`` FMU's folder and sources)."""
    newest = _newest_source_mtime(extra)
    for path in _all_paths(fmu_dir, extra):
        if not path.exists() or path.stat().st_mtime < newest:
            return True
    return False


def _extra_fmus_option(extra: Sequence[FmuSources]) -> str:
    """``-DKC_EXTRA_FMUS``: one ``id|folder|source|...`` entry per FMU (a CMake list)."""
    entries = []
    for model in extra:
        fields = [model.identifier, str(model.folder.resolve())]
        fields += [str(Path(p).resolve()) for p in model.sources]
        if any("|" in f or ";" in f for f in fields):
            raise BuildError("configure", fields, "a path holds '|' or ';'")
        entries.append("|".join(fields))
    return "-DKC_EXTRA_FMUS=" + ";".join(entries)


def _run(step: str, command: list[str], verbose: bool) -> None:
    result = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if verbose:
        sys.stdout.write(result.stdout)
    if result.returncode != 0:
        raise BuildError(step, command, result.stdout)


@contextlib.contextmanager
def _build_lock(build_dir: Path) -> Iterator[None]:
    """Hold the lock of one CMake build folder (other processes building it wait)."""
    build_dir.parent.mkdir(parents=True, exist_ok=True)
    with open(build_dir.parent / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


def build(
    fmu_dir: Path = FMU_DIR,
    build_dir: Path = BUILD_DIR,
    sanitize: bool = False,
    clean: bool = False,
    verbose: bool = False,
    extra: Sequence[FmuSources] = (),
) -> dict[str, Path]:
    """Configure and build every FMU with CMake.

    Concurrent builds of one build folder (``kitecosim build``, :func:`ensure_fmus` in
    test processes or Dask workers) run one after the other: two at once would pack an
    FMU while the other links its binary.

    Parameters
    ----------
    fmu_dir : Path
        Output folder of the ``.fmu`` files.
    build_dir : Path
        CMake build folder.
    sanitize : bool
        Compile with AddressSanitizer and UndefinedBehaviorSanitizer.
    clean : bool
        Remove the build folder first.
    verbose : bool
        Echo the compiler output.
    extra : sequence of FmuSources
        Further FMUs built with the plant's (their sources written already).

    Returns
    -------
    dict of str to Path
        Model identifier to FMI 2.0 FMU path (the FMI 3.0 ones: ``fmu_paths(fmu_dir,
        version=3)``).
    """
    with _build_lock(build_dir):
        return _build_locked(fmu_dir, build_dir, sanitize, clean, verbose, extra)


def _build_locked(
    fmu_dir: Path,
    build_dir: Path,
    sanitize: bool,
    clean: bool,
    verbose: bool,
    extra: Sequence[FmuSources],
) -> dict[str, Path]:
    cmake = shutil.which("cmake")
    if cmake is None:
        raise BuildError("configure", ["cmake"], "cmake is not on PATH")
    if clean and build_dir.exists():
        shutil.rmtree(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    _run(
        "configure",
        [
            cmake,
            "-S",
            str(MODELS_DIR),
            "-B",
            str(build_dir),
            f"-DKC_FMU_DIR={fmu_dir}",
            f"-DKC_SANITIZE={'ON' if sanitize else 'OFF'}",
            f"-DPython3_EXECUTABLE={sys.executable}",
            _extra_fmus_option(extra),
        ],
        verbose,
    )
    jobs = str(os.cpu_count() or 1)
    _run("build", [cmake, "--build", str(build_dir), "--parallel", jobs], verbose)
    missing = [str(p) for p in _all_paths(fmu_dir, extra) if not p.exists()]
    if missing:
        raise BuildError("package", ["cmake", "--build", str(build_dir)], f"missing {missing}")
    for path in _all_paths(fmu_dir, extra):  # mark them newer than every source
        path.touch()
    return fmu_paths(fmu_dir, extra)


def ensure_fmus(
    fmu_dir: Path = FMU_DIR, verbose: bool = False, extra: Sequence[FmuSources] = ()
) -> dict[str, Path]:
    """Build the FMUs (the plant's, FMI 2.0 and 3.0, and ``extra``) if missing or stale;
    return the FMI 2.0 paths (the FMI 3.0 ones: ``fmu_paths(fmu_dir, version=3)``).

    Concurrent callers (several test processes, Dask workers) serialise on a
    lock file so that only one of them builds.
    """
    if not is_stale(fmu_dir, extra):
        return fmu_paths(fmu_dir, extra)
    with _build_lock(BUILD_DIR):
        if is_stale(fmu_dir, extra):  # unless another process built them meanwhile
            return _build_locked(fmu_dir, BUILD_DIR, False, False, verbose, extra)
    return fmu_paths(fmu_dir, extra)


def main(argv: list[str] | None = None, extra: Sequence[FmuSources] = ()) -> int:
    """``python -m orchestrator.kite.fmus [--sanitize] [--clean] [--verbose]``, building
    the plant FMUs and ``extra``."""
    import argparse

    parser = argparse.ArgumentParser(prog="kitecosim build", description=__doc__)
    parser.add_argument("--sanitize", action="store_true", help="ASan + UBSan build")
    parser.add_argument("--clean", action="store_true", help="remove the build folder first")
    parser.add_argument("--verbose", action="store_true", help="show compiler output")
    args = parser.parse_args(argv)
    try:
        paths = build(sanitize=args.sanitize, clean=args.clean, verbose=args.verbose, extra=extra)
    except BuildError as exc:
        print(f"kitecosim build: {exc}", file=sys.stderr)
        return 1
    for name, path in paths.items():
        print(f"{name}: {path} ({path.stat().st_size} bytes)")
    for name, path in fmu_paths(version=3).items():
        print(f"{name} (FMI 3.0): {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

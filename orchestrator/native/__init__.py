"""C kernels of the master, compiled at first use and loaded through ctypes.

The C sources live beside this file: ``jacobi_kernel.c``, the fast path of the
Jacobi mode (:mod:`orchestrator.native.jacobi`); ``gs_kernel.c``, the fast path of
the default mode, and ``blocks.c``, the native twins of the dive's Python units
(:mod:`orchestrator.native.gauss_seidel`, :mod:`orchestrator.native.blocks`). :func:`load_library`
compiles one with the C compiler (``$CC``, else ``cc`` or ``gcc``) into a cache
folder, ``$KITECOSIM_CACHE`` or ``build/native`` in the repository, under a
name keyed by a hash of the source and the flags (a changed kernel gets a new
library; concurrent builders agree through an atomic rename), and loads it.
Without a working compiler it warns once and returns None: callers then take
their pure-Python path, with the same results.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

from orchestrator.build import REPO_ROOT

SOURCE_DIR = Path(__file__).resolve().parent
CACHE_DIR = Path(os.environ.get("KITECOSIM_CACHE", REPO_ROOT / "build" / "native"))
# warnings are on but not errors: a newer compiler's new warning must not cost the fast
# path (tests/test_jacobi_kernel.py builds with -Werror to keep the sources clean)
CFLAGS = ("-O2", "-std=c11", "-Wall", "-Wextra", "-Wpedantic", "-shared", "-fPIC")
# KITECOSIM_NATIVE_SANITIZE=1 builds the kernels with ASan and UBSan (bench/sanitize.py
# runs the kernel tests so, with the runtimes preloaded); the flags are part of the
# cache key, so sanitized and plain libraries never mix
if os.environ.get("KITECOSIM_NATIVE_SANITIZE") == "1":
    CFLAGS += ("-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
               "-fno-sanitize-recover=all")

_loaded: dict[str, ctypes.CDLL | None] = {}


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC`` (default ``cc``) if found, else ``gcc``, else None."""
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def library_path(name: str, cache_dir: Path | None = None) -> Path:
    """Where the library built from ``<name>.c`` with :data:`CFLAGS` is cached."""
    text = (SOURCE_DIR / f"{name}.c").read_bytes()
    digest = hashlib.sha256(text + b"\0" + " ".join(CFLAGS).encode()).hexdigest()[:16]
    return (cache_dir or CACHE_DIR) / f"{name}_{digest}.so"


def build_library(
    name: str, cache_dir: Path | None = None, compiler: str | None = None
) -> Path | None:
    """Compile ``<name>.c`` of this folder into the cache, if not there yet.

    Parameters
    ----------
    name : str
        Stem of the C source beside this module (``"jacobi_kernel"``).
    cache_dir : Path, optional
        Cache folder; :data:`CACHE_DIR` by default.
    compiler : str, optional
        Compiler executable; :func:`find_compiler` by default.

    Returns
    -------
    Path or None
        The shared library, or None (with a RuntimeWarning saying why) when
        there is no compiler or the build fails.
    """
    if not (SOURCE_DIR / f"{name}.c").exists():  # an install without the C sources
        return _unavailable(name, f"{SOURCE_DIR / name}.c is missing")
    library = library_path(name, cache_dir)
    if library.exists():
        return library
    compiler = compiler or find_compiler()
    if compiler is None or shutil.which(compiler) is None:
        return _unavailable(name, f"no C compiler found ({compiler or os.environ.get('CC', 'cc')})")
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
            out = Path(tmp) / library.name
            command = [compiler, *CFLAGS, str(SOURCE_DIR / f"{name}.c"), "-o", str(out)]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                return _unavailable(name, f"{' '.join(command)}: {result.stderr.strip()[-500:]}")
            out.replace(library)  # atomic: concurrent builders agree
    except OSError as exc:  # a read-only cache folder, a full disk
        return _unavailable(name, f"cannot build into {library.parent}: {exc}")
    return library


def load_library(name: str) -> ctypes.CDLL | None:
    """The kernel ``<name>`` loaded (built first if needed); None without a compiler.

    Built and loaded once per process; a failure is warned about once.
    """
    if name not in _loaded:
        library = build_library(name)
        loaded = None
        if library is not None:
            try:
                loaded = ctypes.CDLL(str(library))
            except OSError as exc:  # a damaged cache entry: delete it to rebuild
                _unavailable(name, f"cannot load {library}: {exc}")
        _loaded[name] = loaded
    return _loaded[name]


def function_address(handle: object) -> int | None:
    """Address of a ctypes function handle, for a kernel's function pointer (None: NULL)."""
    return None if handle is None else ctypes.cast(handle, ctypes.c_void_p).value


def writeable_address(array: np.ndarray, what: str) -> int:
    """Address of a C-contiguous, writeable float64 array a kernel writes into."""
    if array.dtype != np.float64 or not array.flags.c_contiguous or not array.flags.writeable:
        raise ValueError(f"{what} must be a writeable C-contiguous float64 array")
    return array.ctypes.data


def _unavailable(name: str, why: str) -> None:
    warnings.warn(
        f"native kernel {name} unavailable, using the Python path ({why})",
        RuntimeWarning,
        stacklevel=3,
    )
    return None


__all__ = [
    "CACHE_DIR",
    "CFLAGS",
    "build_library",
    "find_compiler",
    "function_address",
    "library_path",
    "load_library",
    "writeable_address",
]

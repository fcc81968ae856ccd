"""C kernels of the master, compiled at first use and loaded through ctypes.

The C sources live beside this file: ``jacobi_kernel.c``, the fast path of the
Jacobi mode (:mod:`orchestrator.cosim.native.jacobi`), and ``gs_kernel.c``, the fast path
of the default mode (:mod:`orchestrator.cosim.native.gauss_seidel`), which calls the
casadi-generated C of function units (:mod:`orchestrator.cosim.native.casadi_native`,
built through :func:`compile_library` into the same cache). :func:`load_library`
compiles a kernel with the C compiler (``$CC``, else ``cc`` or ``gcc``) into a cache
folder, ``$KITECOSIM_CACHE`` or ``build/native`` in the repository, under a name keyed
by a hash of the source and the flags (a changed kernel gets a new library; concurrent
builders agree through an atomic rename), and loads it. Without a working compiler it
warns once and returns None: callers then take their pure-Python path, with the same
results.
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

from orchestrator.paths import REPO_ROOT

SOURCE_DIR = Path(__file__).resolve().parent
CACHE_DIR = Path(os.environ.get("KITECOSIM_CACHE", REPO_ROOT / "build" / "native"))
# warnings are on but not errors: a newer compiler's new warning must not cost the fast
# path (tests/cosim/test_jacobi_kernel.py builds with -Werror to keep the sources clean)
CFLAGS = ("-O2", "-std=c11", "-Wall", "-Wextra", "-Wpedantic", "-shared", "-fPIC")
# KITECOSIM_NATIVE_SANITIZE=1 builds the kernels with ASan and UBSan (bench/sanitize.py
# runs the kernel tests so, with the runtimes preloaded); the flags are part of the
# cache key, so sanitized and plain libraries never mix
if os.environ.get("KITECOSIM_NATIVE_SANITIZE") == "1":
    CFLAGS += (
        "-g",
        "-fno-omit-frame-pointer",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
    )

_loaded: dict[str, ctypes.CDLL | None] = {}  # by source path without .c (SOURCE_DIR / name)


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC`` (default ``cc``) if found, else ``gcc``, else None."""
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def cached_library_path(
    name: str, text: bytes, flags: tuple[str, ...], cache_dir: Path | None = None
) -> Path:
    """The cache entry of C source ``text`` built with ``flags``: named by a hash of both."""
    digest = hashlib.sha256(text + b"\0" + " ".join(flags).encode()).hexdigest()[:16]
    return (cache_dir or CACHE_DIR) / f"{name}_{digest}.so"


def compile_library(
    name: str,
    text: bytes,
    flags: tuple[str, ...] = CFLAGS,
    cache_dir: Path | None = None,
    compiler: str | None = None,
    libraries: tuple[str, ...] = (),
) -> tuple[Path | None, str]:
    """Compile C source ``text`` into the one cache of native code, if not there yet.

    Every C kernel of the master and every casadi function compiled to C
    (:mod:`orchestrator.cosim.native.casadi_native`) goes through here: one cache folder,
    entries keyed by a hash of the source and the flags, written by an atomic rename so
    that concurrent builders agree.

    Parameters
    ----------
    name : str
        Stem of the library's file name.
    text : bytes
        The C source.
    flags : tuple of str
        Compiler flags (part of the cache key); :data:`CFLAGS` by default.
    cache_dir : Path, optional
        Cache folder; :data:`CACHE_DIR` by default.
    compiler : str, optional
        Compiler executable; :func:`find_compiler` by default.
    libraries : tuple of str
        Linker arguments after the output (``"-lm"``).

    Returns
    -------
    (Path or None, str)
        The shared library and ``""``; or None and why it could not be built (no
        compiler, a failed build, an unwritable cache).
    """
    library = cached_library_path(name, text, flags, cache_dir)
    if library.exists():
        return library, ""
    compiler = compiler or find_compiler()
    if compiler is None or shutil.which(compiler) is None:
        return None, f"no C compiler found ({compiler or os.environ.get('CC', 'cc')})"
    try:
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=library.parent) as tmp:
            source = Path(tmp) / f"{name}.c"
            source.write_bytes(text)
            out = Path(tmp) / library.name
            command = [compiler, *flags, str(source), "-o", str(out), *libraries]
            result = subprocess.run(command, capture_output=True, text=True)
            if result.returncode != 0:
                return None, f"{' '.join(command)}: {result.stderr.strip()[-500:]}"
            out.replace(library)  # atomic: concurrent builders agree
    except OSError as exc:  # a read-only cache folder, a full disk
        return None, f"cannot build into {library.parent}: {exc}"
    return library, ""


def build_library(
    name: str,
    cache_dir: Path | None = None,
    compiler: str | None = None,
) -> Path | None:
    """Compile the kernel ``<name>.c`` of this package into the cache, if not there yet.

    Parameters
    ----------
    name : str
        Stem of the C source (``"jacobi_kernel"``).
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
    source = SOURCE_DIR / f"{name}.c"
    if not source.exists():  # an install without the C sources
        return _unavailable(name, f"{source} is missing")
    try:
        text = inline_headers(source.read_bytes())
    except OSError as exc:
        return _unavailable(name, str(exc))
    library, problem = compile_library(name, text, CFLAGS, cache_dir, compiler)
    return library if library is not None else _unavailable(name, problem)


def inline_headers(text: bytes) -> bytes:
    """``text`` with each ``#include "<header>"`` line replaced by that header of this
    package (the kernels are compiled from one text, which is also the cache key)."""
    lines = []
    for line in text.splitlines(keepends=True):
        stripped = line.strip()
        if stripped.startswith(b'#include "') and stripped.endswith(b'"'):
            header = SOURCE_DIR / stripped[len(b'#include "') : -1].decode()
            lines.append(header.read_bytes())
        else:
            lines.append(line)
    return b"".join(lines)


def load_library(name: str) -> ctypes.CDLL | None:
    """The library of the kernel ``<name>.c`` loaded (built first if needed); None without
    a compiler.

    Built and loaded once per process; a failure is warned about once.
    """
    key = str(SOURCE_DIR / name)
    if key not in _loaded:
        library = build_library(name)
        loaded = None
        if library is not None:
            try:
                loaded = ctypes.CDLL(str(library))
            except OSError as exc:  # a damaged cache entry: delete it to rebuild
                _unavailable(name, f"cannot load {library}: {exc}")
        _loaded[key] = loaded
    return _loaded[key]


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
    "cached_library_path",
    "compile_library",
    "find_compiler",
    "function_address",
    "load_library",
    "writeable_address",
]

"""casadi functions compiled to native code and called through ctypes.

casadi's Python call path costs 20–90 µs per call whatever the function; a
controller evaluated at every 10 ms communication point cannot afford that.
:func:`native` generates C for a :class:`casadi.Function` (casadi's own code
generator), compiles it once with the C compiler into the one cache of native code
(:func:`orchestrator.cosim.native.compile_library`: keyed by a hash of the source and
the flags, so a changed function gets a new library) and calls it on the caller's
arrays, in place: about a microsecond per call. Without a working
compiler the casadi function itself is used, with the same interface.
"""

from __future__ import annotations

import ctypes
import functools
import threading
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import casadi as ca
import numpy as np

from orchestrator.cosim.native import compile_library

#: casadi's generated C is not held to the kernels' warning flags (it is not ours to fix)
CASADI_FLAGS = ("-O2", "-shared", "-fPIC")

# casadi's evaluation is thread-safe, its symbolics are not (reference counts and
# caches of SX/MX/DM nodes; casadi/casadi#1355, #3518), and its Python calls release
# the GIL: expressions are built by one thread at a time
BUILD_LOCK = threading.RLock()
_Built = TypeVar("_Built")


def built_once(maxsize: int) -> Callable[[Callable[..., _Built]], Callable[..., _Built]]:
    """``functools.lru_cache(maxsize)`` whose misses are built under one process-wide
    lock: threads asking at once (a Dask worker with several threads) get one object,
    built once, and never build casadi expressions concurrently."""

    def decorate(build: Callable[..., _Built]) -> Callable[..., _Built]:
        cached = functools.lru_cache(maxsize=maxsize)(build)

        @functools.wraps(build)
        def get(*args: object) -> _Built:
            with BUILD_LOCK:
                return cached(*args)

        get.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
        return get

    return decorate


@dataclass(frozen=True, eq=False)
class CasadiBinding:
    """A compiled casadi function bound to caller-owned arrays, for calls from C.

    ``function(arg, res, iw, w, 0)`` reads input ``i`` from ``inputs[i]`` and writes
    output ``j`` into ``outputs[j]`` (casadi's C function ABI, ``casadi_int`` = ``long
    long``); the work arrays are this binding's own.

    Attributes
    ----------
    name : str
        The function's name.
    function : int
        Address of ``int f(const double **arg, double **res, long long *iw, double *w, int mem)``;
        a non-zero return is the failure :func:`call_failure` describes.
    arg, res : int
        Addresses of the argument and result pointer arrays.
    iw, w : int
        Addresses of the integer and real work arrays.
    keep : tuple
        The objects those addresses point into, kept alive with the binding.
    """

    name: str
    function: int
    arg: int
    res: int
    iw: int
    w: int
    keep: tuple


class NativeFunction:
    """A casadi Function compiled to native code, called on the caller's arrays.

    :meth:`bind` gives the compiled function bound to arrays for calls from C,
    :meth:`bound_call` a Python call of it in place. Each binding has work arrays of its
    own, so one NativeFunction serves callers in several threads. Without a working
    compiler (one warning) :meth:`bind` gives None and :meth:`bound_call` evaluates with
    casadi itself.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self.name = function.name()
        self.n_in, self.n_out = function.n_in(), function.n_out()
        self._fn = self._load()

    def _load(self):  # noqa: ANN202 - a ctypes function, or None
        generator = ca.CodeGenerator(
            f"{self.name}.c", {"with_header": False, "main": False, "casadi_int": "long long int"}
        )
        generator.add(self.function)
        text = generator.dump()
        library, problem = compile_library(
            self.name, text.encode(), CASADI_FLAGS, libraries=("-lm",)
        )
        if library is None:
            warnings.warn(
                f"casadi function {self.name} runs without native code ({problem})",
                RuntimeWarning,
                stacklevel=3,
            )
            return None
        self._lib = ctypes.CDLL(str(library))
        fn = getattr(self._lib, self.name)
        fn.restype = ctypes.c_int
        return fn

    def bind(
        self, inputs: Sequence[np.ndarray], outputs: Sequence[np.ndarray]
    ) -> CasadiBinding | None:
        """The compiled function on the caller's arrays (float64, contiguous, one per
        input and output of the function's sizes), or None without native code."""
        fn = self._fn
        if fn is None:
            return None
        f = self.function
        for kind, arrays, count, size in (
            ("input", inputs, self.n_in, f.nnz_in),
            ("output", outputs, self.n_out, f.nnz_out),
        ):
            if len(arrays) != count:
                raise ValueError(f"{self.name}: {len(arrays)} {kind} arrays for {count} {kind}s")
            for i, a in enumerate(arrays):
                if a.dtype != np.float64 or not a.flags.c_contiguous or a.size != size(i):
                    raise ValueError(f"{self.name}: {kind} {i} is not {size(i)} contiguous doubles")
        dbl_p = ctypes.POINTER(ctypes.c_double)
        arg = (dbl_p * max(f.sz_arg(), 1))(*[a.ctypes.data_as(dbl_p) for a in inputs])
        res = (dbl_p * max(f.sz_res(), 1))(*[r.ctypes.data_as(dbl_p) for r in outputs])
        iw = (ctypes.c_longlong * max(f.sz_iw(), 1))()
        w = (ctypes.c_double * max(f.sz_w(), 1))()
        return CasadiBinding(
            name=self.name,
            function=ctypes.cast(fn, ctypes.c_void_p).value,  # type: ignore[arg-type]
            arg=ctypes.addressof(arg),
            res=ctypes.addressof(res),
            iw=ctypes.addressof(iw),
            w=ctypes.addressof(w),
            keep=(arg, res, iw, w, tuple(inputs), tuple(outputs), self),
        )

    def bound_call(
        self, inputs: Sequence[np.ndarray], outputs: Sequence[np.ndarray]
    ) -> Callable[[], None]:
        """A call without arguments that evaluates the function from ``inputs`` into
        ``outputs`` in place (the caller's arrays, as :meth:`bind` takes them): no copies,
        about a microsecond natively; casadi's own evaluation without native code.

        Raises (when called) the error of :func:`call_failure` on a failed evaluation.
        """
        binding = self.bind(inputs, outputs)
        name = self.name
        if binding is None:
            function = self.function

            def evaluate_in_casadi() -> None:
                values = function(*inputs)
                values = values if isinstance(values, tuple | list) else [values]
                for out, value in zip(outputs, values, strict=True):
                    out[:] = np.asarray(value).ravel(order="F")

            return evaluate_in_casadi
        fn = self._fn
        arg, res, iw, w = binding.keep[:4]

        def evaluate_natively() -> None:
            if fn(arg, res, iw, w, 0) != 0:  # type: ignore[misc]
                raise call_failure(name)

        evaluate_natively.binding = binding  # type: ignore[attr-defined]  # keeps it alive
        return evaluate_natively


def call_failure(name: str) -> RuntimeError:
    """The error of a call of compiled function ``name`` that returned non-zero (from
    Python or from C: one text)."""
    return RuntimeError(f"casadi function {name} failed")


def native(function: ca.Function) -> NativeFunction:
    """Compile (or load from the cache) ``function`` and return it ready to call."""
    return NativeFunction(function)

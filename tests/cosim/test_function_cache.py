"""The on-disk cache of casadi Functions (orchestrator.cosim.native.function_cache):
a loaded Function evaluates as the built one, bit for bit; a changed definition or
casadi version is a miss; a damaged entry is rebuilt with one warning; concurrent
writers leave one valid entry."""

from __future__ import annotations

import multiprocessing
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from orchestrator.cosim.native import function_cache
from orchestrator.cosim.native.function_cache import (
    cache_path,
    cached_function,
    definition_digest,
)
from orchestrator.kite.aero.polar import DEFAULT_POLAR, read_polar
from orchestrator.kite.model import KiteModel


@dataclass(frozen=True)
class _Definition:
    gain: float
    offsets: np.ndarray


def _small_function(gain: float = 2.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function("small", [x], [gain * ca.sin(x) + ca.sqrt(ca.sumsqr(x))])


class _Builder:
    """A build callable that counts its calls."""

    def __init__(self, build=_small_function) -> None:  # noqa: ANN001
        self.build = build
        self.calls = 0

    def __call__(self) -> ca.Function:
        self.calls += 1
        return self.build()


def test_loaded_kite_outputs_equal_built_bit_for_bit(tmp_path: Path) -> None:
    """The controller model's output function (a polar expression over every segment)
    through the cache: the same outputs and Jacobian to the last bit at 200 states."""
    model = KiteModel(read_polar(DEFAULT_POLAR))
    digest = definition_digest("kite_outputs", model.params)
    stored = cached_function("kite_outputs", digest, lambda: model.outputs, tmp_path)
    assert stored is model.outputs  # a miss returns the built object itself
    loaded = cached_function("kite_outputs", digest, pytest.fail, tmp_path)
    rng = np.random.default_rng(15)
    for _ in range(200):
        x = [rng.uniform(0.2, 1.2), rng.uniform(-0.5, 0.5), rng.uniform(200, 600)]
        x += [rng.uniform(-6, 0), rng.uniform(-0.1, 0.1)]
        wind = rng.uniform(-2, 12, 3)
        built = model.outputs(x, wind)
        again = loaded(x, wind)
        for a, b in zip(built, again, strict=True):
            assert np.array_equal(np.asarray(a), np.asarray(b))
    jac_built = cached_function("kite_jac", digest, lambda: model.outputs_jacobian, tmp_path)
    jac_loaded = cached_function("kite_jac", digest, pytest.fail, tmp_path)
    args = [[0.8, 0.0, 500.0, -5.0, 0.0], [10.0, 0.0, 0.0], 0, 0, 0, 0]
    for a, b in zip(jac_built(*args), jac_loaded(*args), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_changed_definition_misses() -> None:
    base = definition_digest("f", _Definition(1.0, np.zeros(3)), {"tol": 1e-8})
    assert base == definition_digest("f", _Definition(1.0, np.zeros(3)), {"tol": 1e-8})
    assert base != definition_digest("f", _Definition(1.0 + 2**-52, np.zeros(3)), {"tol": 1e-8})
    assert base != definition_digest(
        "f", _Definition(1.0, np.array([0.0, 0, 1e-300])), {"tol": 1e-8}
    )
    assert base != definition_digest("f", _Definition(1.0, np.zeros(3)), {"tol": 1e-9})
    assert base != definition_digest("g", _Definition(1.0, np.zeros(3)), {"tol": 1e-8})
    with pytest.raises(TypeError, match="object"):
        definition_digest(object())


def test_other_casadi_version_misses(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    build = _Builder()
    cached_function("small", definition_digest("small"), build, tmp_path)
    cached_function("small", definition_digest("small"), build, tmp_path)
    assert build.calls == 1
    monkeypatch.setattr(function_cache.ca, "__version__", "99.0.0")
    cached_function("small", definition_digest("small"), build, tmp_path)
    assert build.calls == 2


@pytest.mark.parametrize(
    "damage",
    [
        lambda data: data[: len(data) // 2],  # truncated
        lambda data: data[:-10] + b"0123456789",  # payload changed
        lambda data: b"not an entry",
        lambda data: b"",
    ],
)
def test_damaged_entry_rebuilt_with_one_warning(tmp_path: Path, damage) -> None:  # noqa: ANN001
    build = _Builder()
    digest = definition_digest("small")
    cached_function("small", digest, build, tmp_path)
    path = cache_path("small", digest, tmp_path)
    path.write_bytes(damage(path.read_bytes()))
    with pytest.warns(RuntimeWarning, match="unusable, rebuilding") as caught:
        again = cached_function("small", digest, build, tmp_path)
    assert len(caught) == 1 and build.calls == 2
    assert float(again([1.0, 2.0, 3.0])[0]) == float(_small_function()([1.0, 2.0, 3.0])[0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the rebuilt entry is whole again
        cached_function("small", digest, pytest.fail, tmp_path)


def _write_entry(cache_dir: str, rounds: int) -> None:
    digest = definition_digest("small")
    for _ in range(rounds):
        cache_path("small", digest, Path(cache_dir)).unlink(missing_ok=True)
        cached_function("small", digest, _small_function, Path(cache_dir))


def test_concurrent_writers_leave_a_valid_entry(tmp_path: Path) -> None:
    """Two processes deleting and writing the same entry 30 times each: each rename
    installs a whole entry, so what is left loads without a warning, and no temporary
    file stays behind."""
    context = multiprocessing.get_context("spawn")
    workers = [context.Process(target=_write_entry, args=(str(tmp_path), 30)) for _ in range(2)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
        assert worker.exitcode == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        loaded = cached_function("small", definition_digest("small"), pytest.fail, tmp_path)
    assert float(loaded([1.0, 2.0, 3.0])[0]) == float(_small_function()([1.0, 2.0, 3.0])[0])
    assert [p.name for p in (tmp_path / "casadi").iterdir()] == [
        cache_path("small", definition_digest("small"), tmp_path).name
    ]


def test_unwritable_cache_warns_and_still_returns(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache folder would be")
    with pytest.warns(RuntimeWarning, match="cannot write") as caught:
        function = cached_function("small", definition_digest("small"), _small_function, blocker)
    assert function.name() == "small" and len(caught) == 1


def test_least_recently_used_entries_are_evicted_over_the_limit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    digests = [definition_digest("small", gain) for gain in (1.0, 2.0, 3.0)]
    for gain, digest in zip((1.0, 2.0, 3.0), digests, strict=True):
        cached_function("small", digest, lambda gain=gain: _small_function(gain), tmp_path)
    paths = [cache_path("small", digest, tmp_path) for digest in digests]
    for age, path in enumerate(paths):  # written oldest first, one second apart
        os.utime(path, ns=(10**18 + age * 10**9,) * 2)
    cached_function("small", digests[0], pytest.fail, tmp_path)  # a load renews the first
    size = paths[0].stat().st_size
    monkeypatch.setenv("KITECOSIM_CASADI_CACHE_MB", str(2.5 * size / 2**20))
    cached_function("small", definition_digest("small", 4.0), _small_function, tmp_path)
    assert [path.exists() for path in paths] == [True, False, False]
    assert cache_path("small", definition_digest("small", 4.0), tmp_path).exists()

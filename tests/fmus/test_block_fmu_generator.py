"""The generic block-FMU generator (orchestrator/cosim/block_fmu.py) on a made-up block
that has what any block may have: a table read from a resource by a hand-written
loader, failure codes on an input and on an output, a unit-less signal, codes the
block does not declare, and parameters with open, closed and no bounds. Its FMU is
compiled here with the glue (gcc, the build's warning flags) and must say exactly
what FunctionBlock.failure_message says."""

from __future__ import annotations

import importlib.util
import math
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from support.fmu_harness import LoadedFmu
from support.kc_native import FMI_HEADERS

from orchestrator.cosim.block_fmu import (
    BLOCK_GLUE_DIR,
    GLUE_DIR,
    base_units,
    write_block_fmu,
)
from orchestrator.cosim.function_block import (
    BlockFailure,
    BlockParameter,
    BlockTable,
    FunctionBlock,
)
from orchestrator.errors import InvalidValueError

LOADER = r"""
#include <stdio.h>

#include "kc_block.h"

KC_TABLE_LOADER(MadeUpBlock_load_offsets) {
    FILE *f = fopen(path, "r");
    size_t i;
    if (!f) return kc_fail(err, "cannot open '%s'", path);
    for (i = 0; i < size; i++)
        if (fscanf(f, "%lf", &values[i]) != 1) {
            fclose(f);
            return kc_fail(err, "'%s': value %zu is missing", path, i);
        }
    fclose(f);
    return 0;
}
"""
OFFSETS = (0.25, 3.0)


def made_up_block() -> FunctionBlock:
    """z = k x + t0 [m], w = sqrt(y - lo) + t1 [1] (not finite for y < lo), status 1
    while x < lo, ``big`` while x > 10 (a parameter, so any code can be asked for)."""
    u, p, t = ca.SX.sym("u", 2), ca.SX.sym("p", 3), ca.SX.sym("offsets", 2)
    x, y = u[0], u[1]
    k, lo, big = p[0], p[1], p[2]
    status = ca.if_else(x < lo, 1.0, ca.if_else(x > 10.0, big, 0.0))
    z = k * x + t[0]
    return FunctionBlock(
        identifier="MadeUpBlock",
        function=ca.Function("made_up", [u, p, t], [ca.vertcat(z, ca.sqrt(y - lo) + t[1], status)]),
        inputs=("x", "y"),
        outputs=("z", "w", "status"),
        parameters=(
            BlockParameter("k", 2.0, "m", "gain", 0.0, 10.0, minimum_open=True),
            BlockParameter("lo", -1.0, "", "lower bound of x and y"),
            BlockParameter("big", 2.0, "1", "status while x > 10", -5.0),
        ),
        tables=(BlockTable("offsets", np.array(OFFSETS), "t0 [m], t1 [1]", "offsets.txt"),),
        signal_units={"x": "", "y": "m/(s.rad)", "z": "m", "w": "1", "status": "1"},
        status="status",
        failures=(
            BlockFailure(1, "is below  lo", "x"),  # unit-less: spaces collapse as in Python
            BlockFailure(2, "is too large", "z"),
        ),
        description="A made-up block",
        signal_descriptions={"x": "the first input", "w": "a root"},
    )


def _package_module():  # noqa: ANN202 - the build's packaging script, as CMake runs it
    spec = importlib.util.spec_from_file_location("package_fmu", GLUE_DIR / "package_fmu.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


@pytest.fixture(scope="module")
def made_up_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The block's FMU: generated, compiled with -Werror, packed as the build packs."""
    work = tmp_path_factory.mktemp("made_up")
    loader = work / "made_up_tables.c"
    loader.write_text(LOADER)
    (work / "offsets.txt").write_text(" ".join(repr(v) for v in OFFSETS) + "\n")
    sources = write_block_fmu(
        made_up_block(),
        work / "MadeUpBlock",
        input_starts={"x": 1.0, "y": 0.0},
        resources={"offsets.txt": work / "offsets.txt"},
        sources=[loader],
    )
    c_files = [
        *GLUE_DIR.glob("*.c"),
        *sources.folder.glob("*.c"),
        *(p for p in sources.sources if p.suffix == ".c"),
    ]
    binary = work / "MadeUpBlock.so"
    compiler = shutil.which("cc") or "gcc"
    command = [compiler, "-std=c11", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2"]
    command += ["-fPIC", "-shared", "-fvisibility=hidden", "-o", str(binary)]
    command += [f"-I{d}" for d in (GLUE_DIR, BLOCK_GLUE_DIR, sources.folder, FMI_HEADERS)]
    result = subprocess.run(
        [*command, *map(str, c_files), "-lm"], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    out = work / "MadeUpBlock.fmu"
    _package_module().package("MadeUpBlock", binary, sources.folder, GLUE_DIR, out, sources.sources)
    return out


def test_the_made_up_fmu_validates(made_up_fmu: Path) -> None:
    assert validate_fmu(str(made_up_fmu)) == []


def _outputs(fmu: LoadedFmu, x: float, y: float) -> tuple[int, list[float] | None, str]:
    fmu.set(x=x, y=y)
    try:
        values = fmu.slave.getReal([fmu.vr(n) for n in ("z", "w", "status")])
        return 0, values, ""
    except FMICallException as exc:
        return int(exc.status), None, fmu.messages[-1][1]


@pytest.mark.parametrize(
    ("big", "x", "y"),
    [
        (2.0, 0.5, 4.0),  # valid
        (2.0, -3.0, 4.0),  # code 1, on the unit-less input x
        (2.0, 11.0, 4.0),  # code 2, on the output z
        (2.5, 11.0, 4.0),  # int(2.5) = 2
        (4.0, 11.0, 4.0),  # a code the block does not declare
        (-0.5, 11.0, 4.0),  # int(-0.5) = 0, which is no failure code either
        (-1.0, 11.0, 4.0),  # -1: the code of a non-finite output, though all are finite
        (2.0, 0.5, -4.0),  # w = sqrt(-3): not finite
    ],
)
def test_fmu_answers_as_the_function_block(
    made_up_fmu: Path, big: float, x: float, y: float
) -> None:
    block = made_up_block()
    p = np.array([2.0, -1.0, big])
    u = np.array([x, y])
    expected = block.evaluate(u, p)
    failed = block.failure(u, expected)
    with LoadedFmu(made_up_fmu) as fmu:
        fmu.initialize(big=big)
        status, values, message = _outputs(fmu, x, y)
    if failed is None:
        assert status == 0 and values == list(expected)
    else:
        assert (status, message) == (2, failed[1])


def test_the_texts_are_the_ones_expected(made_up_fmu: Path) -> None:
    """Spot checks of what the parametrised test compares (not vacuous)."""
    block = made_up_block()
    p = np.array([2.0, -1.0, 4.0])
    cases = {
        (-3.0, 4.0): "x = -3 is below lo",
        (11.0, 4.0): "status status = 4, which is not a failure code of the block",
        (0.5, -4.0): "output w is not finite (inputs x = 0.5, y = -4)",
    }
    for (x, y), text in cases.items():
        u = np.array([x, y])
        assert block.failure(u, block.evaluate(u, p))[1] == text
        with LoadedFmu(made_up_fmu) as fmu:
            fmu.initialize(big=4.0)
            assert _outputs(fmu, x, y)[2] == text


def test_parameters_out_of_range_are_refused_naming_them(made_up_fmu: Path) -> None:
    with LoadedFmu(made_up_fmu) as fmu:
        fmu.slave.setupExperiment(startTime=0.0)
        for name, value, text in (
            ("k", 0.0, "k = 0 is outside its admissible range (0, 10]"),
            ("big", -6.0, "big = -6 is outside its admissible range [-5, inf]"),
        ):
            with pytest.raises(FMICallException):
                fmu.set(**{name: value})
            assert text in fmu.errors()
            fmu.slave.reset()
            fmu.slave.setupExperiment(startTime=0.0)


def test_units_are_read_as_si_base_units() -> None:
    assert base_units("m/(s.rad)") == {"m": 1, "s": -1, "rad": -1}
    assert base_units("rad/(s3.V)") == {"rad": 1, "kg": -1, "m": -2, "A": 1}
    assert base_units("N.m/V") == {"s": 1, "A": 1}
    assert base_units("kg.m2") == {"kg": 1, "m": 2}
    assert base_units("1/s") == {"s": -1}
    assert base_units("1") == {}
    for bad in ("m/", "furlong", "m/(s", "m s"):
        with pytest.raises(InvalidValueError):
            base_units(bad)


def test_the_generator_refuses_what_the_fmu_cannot_hold(tmp_path: Path) -> None:
    block = made_up_block()
    resources = {"offsets.txt": tmp_path / "offsets.txt"}
    resources["offsets.txt"].write_text("0 0\n")
    with pytest.raises(InvalidValueError, match="the block fails there"):
        write_block_fmu(block, tmp_path / "a", input_starts={"x": -5.0}, resources=resources)
    with pytest.raises(InvalidValueError, match="no file given"):
        write_block_fmu(block, tmp_path / "b", input_starts={"x": 1.0})
    with pytest.raises(InvalidValueError, match="not inputs"):
        write_block_fmu(block, tmp_path / "c", input_starts={"q": 1.0}, resources=resources)
    assert math.isfinite(block.evaluate([1.0, 0.0])[1])


def test_rewriting_unchanged_sources_keeps_their_time_stamps(tmp_path: Path) -> None:
    """A build is stale only when a generated file changed."""
    resources = {"offsets.txt": tmp_path / "offsets.txt"}
    resources["offsets.txt"].write_text("0 0\n")
    first = write_block_fmu(made_up_block(), tmp_path / "g", resources=resources)
    stamps = {p: p.stat().st_mtime_ns for p in first.folder.rglob("*") if p.is_file()}
    (first.folder / "left_over.c").write_text("/* an older block's */\n")
    write_block_fmu(made_up_block(), tmp_path / "g", resources=resources)
    assert {p: p.stat().st_mtime_ns for p in first.folder.rglob("*") if p.is_file()} == stamps

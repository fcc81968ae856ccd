"""The SSP test material (``tests/data/ssp/``) in libcosim and fmpy, bit for bit (issue 14).

Where libcosim (libcosimpy 0.0.x, in a subprocess through ``tests/support/libcosim_run.py``)
takes a feature, it runs the same file as our Jacobi master (``[run] algorithm =
"jacobi"``, step 0.125 s, no step retried) and every Real variable of every unit is the
same, row for row, to the last bit (``tests/support/ssp_parity.py`` says how the samples
line up). The features libcosim takes, each on material it reads (a flat system, every
connected connector declared, no Enumeration connection):

- a flat system as a folder and as an ``.ssp`` archive, with a component's inline binding
  (``flat/``), on the C kernel and on the Python path;
- component-level ParameterBindings, inline and from an ``.ssv`` file in a subfolder, a
  bound name that is no variable ignored (``component_bindings/``);
- connection LinearTransformations, factor and offset, factor alone, offset alone
  (``linear/``);
- ``suppressUnitConversion`` (``units/``: the connection it marks; libcosim converts no unit
  on any connection, so the converted ones are not compared).

What libcosim or fmpy does otherwise with the material (fails, or runs ignoring a part of
the file) is not tested here: it is in ``docs/ssp-support.md``.

fmpy's ``simulate_ssp`` takes nested systems in an ``.ssp`` with Real and Integer
connections through system connectors, and applies no binding and no transformation: on
``plain_nested/`` its every component connector equals ours.
"""

from __future__ import annotations

import importlib.util
import shutil
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from support import typed_fmu
from support.ssp_parity import (
    assert_fmpy_parity,
    assert_libcosim_parity,
    fmpy_ssp_run,
    jacobi_run,
    libcosim_run,
    material,
    pack,
    real_signals,
)

STEPS = 8  # [steps of 0.125 s] the material's DefaultExperiment: 0 to 1 s

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)
needs_libcosim = pytest.mark.skipif(
    importlib.util.find_spec("libcosimpy") is None, reason="libcosimpy is not installed"
)


@pytest.fixture(scope="module")
def typed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return typed_fmu.build(tmp_path_factory.mktemp("typed_fmu"))


# ---------------------------------------------------------------- libcosim


@needs_libcosim
@pytest.mark.parametrize(
    ("form", "kernel"),
    [("folder", True), ("folder", False), ("ssp", True)],
    ids=["folder-kernel", "folder-python", "ssp-kernel"],
)
def test_a_flat_chain_is_libcosims_to_the_last_bit(
    typed: Path, tmp_path: Path, form: str, kernel: bool
) -> None:
    """``flat/``: a -> b -> c, b's gain bound inline; the folder, or the folder packed as
    an .ssp, given to both as it is."""
    system = material("flat", typed, tmp_path)
    if form == "ssp":
        system = pack(system, tmp_path / "flat.ssp")
    signals = real_signals("abc")
    ours = jacobi_run(system, tmp_path / "ours", signals, kernel=kernel)
    assert ours.metadata["jacobi_kernel"] is kernel
    assert set(ours.data["b.gain"]) == {0.5}  # the binding, not the FMU's start value 2
    theirs = libcosim_run(system, tmp_path / "libcosim", signals, STEPS)
    assert_libcosim_parity(ours, theirs, signals)


@needs_libcosim
@pytest.mark.parametrize("kernel", [True, False], ids=["kernel", "python"])
def test_component_bindings_inline_and_from_an_ssv_are_libcosims(
    typed: Path, tmp_path: Path, kernel: bool
) -> None:
    """``component_bindings/``: a's inline values (the Real "0.1"), b's from
    ``values/b.ssv`` ("-3.3e-1"), whose ``no_such`` we ignore with a warning; the bound
    gains carried along a -> b -> c. libcosim_run.py records Real variables only: the
    Integer, Boolean and String values bound to a show in no signal compared here."""
    system = material("component_bindings", typed, tmp_path)
    signals = real_signals("abc")
    with pytest.warns(RuntimeWarning, match=r"unit 'b' that are no variable.*no_such"):
        ours = jacobi_run(system, tmp_path / "ours", signals, kernel=kernel)
    assert ours.metadata["jacobi_kernel"] is kernel
    assert set(ours.data["a.gain"]) == {0.1} and set(ours.data["b.gain"]) == {-0.33}
    theirs = libcosim_run(system, tmp_path / "libcosim", signals, STEPS)
    assert_libcosim_parity(ours, theirs, signals)


@needs_libcosim
def test_linear_transformations_are_libcosims_to_the_last_bit(typed: Path, tmp_path: Path) -> None:
    """``linear/``: b.real_in = 0.3 * a.real_out + 0.1, two roundings (a fused multiply-add
    rounds once and differs on some points: the comparison sees the order of operations);
    c.real_in = -2.5 * b.real_out; d.real_in = a.t_seen + 0.7. Ours runs on the Python
    path (the kernels take no transformation)."""
    system = material("linear", typed, tmp_path)
    signals = real_signals("abcd")
    ours = jacobi_run(system, tmp_path / "ours", signals)
    assert not ours.metadata["jacobi_kernel"]
    a_out = ours.data["a.real_out"].to_numpy()
    used = np.concatenate([a_out[:1], a_out[:-1]])  # each step's input: the last point's output
    b_in = ours.data["b.real_in"].to_numpy()
    np.testing.assert_array_equal(b_in, used * 0.3 + 0.1)
    fused = np.array([float(Fraction(x) * Fraction(0.3) + Fraction(0.1)) for x in used])
    assert np.count_nonzero(b_in != fused) >= 1  # the test has teeth: the bits tell the order
    theirs = libcosim_run(system, tmp_path / "libcosim", signals, STEPS)
    assert_libcosim_parity(ours, theirs, signals)


@needs_libcosim
def test_a_connection_with_suppressed_unit_conversion_is_libcosims(
    typed: Path, tmp_path: Path
) -> None:
    """``units/``: a.h_seen (deg) -> d.real_in (rad) with suppressUnitConversion, passed as
    it is by both; a's and d's every Real variable compared. libcosim converts no unit on
    any connection, so b and c (deg -> rad, degC -> K, converted by us) are left out."""
    system = material("units", typed, tmp_path)
    signals = real_signals("ad")
    ours = jacobi_run(system, tmp_path / "ours", signals)
    # a.h_seen of the last point (0 before the first step, then 0.125), not 0.125 * pi / 180
    assert list(ours.data["d.real_in"][:3]) == [0.0, 0.0, 0.125]
    theirs = libcosim_run(system, tmp_path / "libcosim", signals, STEPS)
    assert_libcosim_parity(ours, theirs, signals)


# ---------------------------------------------------------------- fmpy


def test_a_nested_system_in_an_ssp_is_fmpys_simulate_ssp(typed: Path, tmp_path: Path) -> None:
    """``plain_nested/`` packed as an .ssp: a's Real and Integer outputs through inner's
    connectors into b, b's output out through y into c; every component connector fmpy
    records (outputs and inputs, with its shifts) equals ours, bit for bit."""
    archive = pack(material("plain_nested", typed, tmp_path), tmp_path / "plain_nested.ssp")
    outputs = ["a.t_seen", "a.counter", "inner.b.real_out", "inner.b.int_out", "c.real_out"]
    inputs = ["inner.b.real_in", "inner.b.int_in", "c.real_in"]
    ours = jacobi_run(archive, tmp_path / "ours", outputs + inputs)
    theirs = fmpy_ssp_run(archive, stop_time=1.0)
    assert set(outputs + inputs) <= set(theirs.dtype.names)
    assert_fmpy_parity(ours, theirs, outputs, inputs)
    # the values are not all zero: b.int_out = int_in + 100 + counter, int_in = a.counter
    counter = np.arange(len(ours.data))
    np.testing.assert_array_equal(
        ours.data["inner.b.int_out"], np.maximum(counter - 1, 0) + 100 + counter
    )

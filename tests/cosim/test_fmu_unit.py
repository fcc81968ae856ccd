"""Loading FMUs as master units: from several threads at once (a Dask worker with more
than one thread), and when the FMU's library cannot be loaded."""

from __future__ import annotations

import os
import shutil
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest

from orchestrator.cosim.fmu import FmuUnit
from orchestrator.errors import UnitError


def test_units_load_from_several_threads_at_once(fmu_paths: dict[str, Path]) -> None:
    """fmpy chdirs into an FMU's folder to load its library and validates the model
    description with lxml's schema parser; neither is safe in two threads at once. Four
    threads loading 45 units each (the plant FMUs in turn): every load succeeds, every
    unit steps like one loaded alone, and the working directory is where it was.
    (Without the load lock, most of these 180 loads fail: "No such file or directory" from
    os.getcwd, or a spurious "Document is not valid XML Schema".)"""
    cwd = os.getcwd()
    names = sorted(fmu_paths)
    errors: list[str] = []
    outputs: dict[str, list[np.ndarray]] = {name: [] for name in names}

    def first_outputs(unit: FmuUnit) -> np.ndarray:
        """Outputs after one 10 ms step from the start values."""
        unit.initialize(0.0)
        unit.do_step(0.0, 0.01)
        out = np.empty(len(unit.interface.output_names))
        unit.get_outputs(out)
        return out

    start_together = threading.Barrier(4)

    def work(i: int) -> None:
        for k in range(45):
            name = names[(i + k) % len(names)]
            start_together.wait()  # the four loads of round k at the same moment
            try:
                unit = FmuUnit(f"{name}_{i}_{k}", fmu_paths[name])
                try:
                    outputs[name].append(first_outputs(unit))
                finally:
                    unit.close()
            except Exception as exc:  # noqa: BLE001 - collected, asserted below
                errors.append(f"{name}: {type(exc).__name__}: {exc}")

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert os.getcwd() == cwd
    for name in names:
        alone = FmuUnit(name, fmu_paths[name])
        try:
            expected = first_outputs(alone)
        finally:
            alone.close()
        assert len(outputs[name]) == 4 * 45 // len(names)  # every FMU loaded as often
        for got in outputs[name]:
            np.testing.assert_array_equal(got, expected)  # same start, same step: same bits


def test_a_library_that_does_not_load_is_a_unit_error_and_the_cwd_stays(
    fmu_paths: dict[str, Path], tmp_path: Path
) -> None:
    """An FMU whose binary is not a shared library: UnitError naming the unit and the
    file; fmpy leaves the process in the library's folder when loading fails (a folder
    the unit then deletes), so the unit restores the working directory itself."""
    broken = tmp_path / "WinchMotor.fmu"
    with zipfile.ZipFile(fmu_paths["WinchMotor"]) as source, zipfile.ZipFile(broken, "w") as out:
        for item in source.infolist():
            data = source.read(item)
            if item.filename.endswith(".so"):
                data = b"not a shared library"
            out.writestr(item, data)
    cwd = os.getcwd()
    with pytest.raises(UnitError) as caught:
        FmuUnit("winch", broken)
    assert "unit 'winch'" in str(caught.value) and str(broken) in str(caught.value)
    assert os.getcwd() == cwd  # raises FileNotFoundError if left in the deleted folder
    assert shutil.disk_usage(cwd)  # and the folder is usable

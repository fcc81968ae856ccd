"""The instances of one FMU share one extracted folder, so that its library is loaded once
(issue 15: a copy of the code per instance made the cost per unit grow with their number,
``bench/scaling.py``), and stay independent instances; the folder goes with the last one."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from support import typed_fmu

from orchestrator.cosim.fmu import FmuUnit

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler"
)


def test_instances_of_one_fmu_share_a_folder_and_stay_independent(tmp_path: Path) -> None:
    fmu = typed_fmu.build(tmp_path)
    first, second = FmuUnit("first", fmu), FmuUnit("second", fmu)
    try:
        folder = first._unzip_dir  # noqa: SLF001 - the folder is what the test is about
        assert folder is not None and folder == second._unzip_dir  # noqa: SLF001
        for unit, gain in ((first, 3.0), (second, -0.5)):
            unit.set_parameters({"gain": gain})
            unit.initialize(0.0)
        assert first.get_value("gain2") == 6.0 and second.get_value("gain2") == -1.0
        first.close()
        assert os.path.isdir(folder)  # the second instance still uses it
        assert second.get_value("gain2") == -1.0
    finally:
        first.close()
        second.close()
    assert not os.path.exists(folder)


def test_a_rebuilt_fmu_file_is_extracted_anew(tmp_path: Path) -> None:
    fmu = typed_fmu.build(tmp_path)
    old = FmuUnit("old", fmu)
    try:
        stat = fmu.stat()
        os.utime(fmu, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
        new = FmuUnit("new", fmu)
        try:
            assert new._unzip_dir != old._unzip_dir  # noqa: SLF001
        finally:
            new.close()
    finally:
        old.close()

"""Pack one FMU archive reproducibly (fixed timestamps and order), called by CMake.

Layout: modelDescription.xml, binaries/linux64/<id>.so, resources/..., sources/
(every .c and .h of models/common -- the glue's kc_*.c and kc_glue.h, kc_model.h --
of the unit's folder and the ``--extra-source`` files (a block FMU's glue and table
loaders), flat, so that ``fmpy compile`` can rebuild the binary from the archive
alone; <SourceFiles> of the modelDescription lists the .c files).
"""

from __future__ import annotations

import argparse
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path

FIXED_DATE = (2020, 1, 1, 0, 0, 0)


def _add(archive: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, date_time=FIXED_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    archive.writestr(info, data)


def package(
    identifier: str,
    binary: Path,
    model_dir: Path,
    common_dir: Path,
    out: Path,
    extra_sources: Sequence[Path] = (),
) -> None:
    """Write ``out`` from the built binary, the unit's folder and further sources."""
    sources = sorted(
        [p for p in common_dir.iterdir() if p.suffix in {".c", ".h"}]
        + [p for p in model_dir.iterdir() if p.suffix in {".c", ".h"}]
        + list(extra_sources),
        key=lambda p: p.name,
    )
    names = [p.name for p in sources]
    if len(set(names)) != len(names):
        duplicates = sorted({n for n in names if names.count(n) > 1})
        sys.exit(
            f"package_fmu: duplicate source file names {duplicates} in {model_dir}, "
            f"{common_dir} and the extra sources"
        )
    resources = sorted(p for p in (model_dir / "resources").rglob("*") if p.is_file())
    library = binary.read_bytes()
    if not library:
        sys.exit(f"package_fmu: {binary} is empty (still being linked by another build?)")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w") as archive:
        _add(archive, "modelDescription.xml", (model_dir / "modelDescription.xml").read_bytes())
        _add(archive, f"binaries/linux64/{identifier}.so", library, executable=True)
        dir_info = zipfile.ZipInfo("resources/", date_time=FIXED_DATE)
        dir_info.external_attr = (0o40755 << 16) | 0x10
        archive.writestr(dir_info, b"")
        for path in resources:
            rel = path.relative_to(model_dir / "resources").as_posix()
            _add(archive, f"resources/{rel}", path.read_bytes())
        for path in sources:
            _add(archive, f"sources/{path.name}", path.read_bytes())
    tmp.replace(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--identifier", required=True)
    parser.add_argument("--binary", type=Path, required=True)
    parser.add_argument("--model-dir", type=Path, required=True)
    parser.add_argument("--common-dir", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument(
        "--extra-source", type=Path, action="append", default=[], help="a further .c/.h file"
    )
    args = parser.parse_args()
    package(
        args.identifier, args.binary, args.model_dir, args.common_dir, args.out, args.extra_source
    )


if __name__ == "__main__":
    main()

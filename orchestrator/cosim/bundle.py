"""Self-contained run folders: a scenario with every file it needs, copied beside it.

A run folder (``kitecosim run``/``dive``) or a campaign store holds::

    scenario.toml          what ran; every path in it is relative and inside the folder
    SystemStructure.ssd    the system, its components' sources rewritten to fmus/
    fmus/*.fmu             the FMUs that ran (the system's, and any unit's ``fmu`` swap)
    files/*                data files: Python unit options named ``*_file`` and String
                           parameters that name a file (``./files/x.csv``)
    SHA256SUMS             sha256 of every copied file (``sha256sum -c SHA256SUMS`` format)

so that ``kitecosim run DIR/scenario.toml --out OTHER``, from any working directory on
a copy of DIR, reproduces ``results.csv`` bit for bit. :func:`verify_bundle` checks the
digests when a scenario beside a ``SHA256SUMS`` is loaded: a file that differs is named
(a :class:`~orchestrator.errors.ScenarioError`, exit 2 in the CLI).

Python units given as ``module:Class`` are code, not data: they come from the installed
package (``orchestrator.*``) or the user's environment, and are not copied.
"""

from __future__ import annotations

import copy
import hashlib
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from orchestrator.errors import ScenarioError

if TYPE_CHECKING:
    from orchestrator.cosim.ssp import SystemDescription

MANIFEST = "SHA256SUMS"
SCENARIO_FILE = "scenario.toml"
SYSTEM_FILE = "SystemStructure.ssd"
FMU_DIR = "fmus"
SYSTEM_DIR = "system"
DATA_DIR = "files"
#: a String parameter with this prefix is a path relative to the scenario file
RELATIVE_PREFIXES = ("./", "../")
#: a Python unit option with this suffix is a path relative to the scenario file
FILE_OPTION_SUFFIX = "_file"

_COMPONENT_TAG = re.compile(r"<(?:[\w.-]+:)?Component\b[^>]*>")
_SOURCE_ATTRIBUTE = re.compile(r"""(\bsource\s*=\s*)(["'])(.*?)\2""")
_COMMENT = re.compile(r"<!--.*?-->", re.DOTALL)


@dataclass
class Bundle:
    """What :func:`bundle_scenario` wrote.

    Attributes
    ----------
    scenario_file : Path
        The folder's ``scenario.toml``.
    files : dict
        Path relative to the folder -> sha256 (hex) of every copied file.
    document : dict
        The scenario document as written (relative paths).
    """

    scenario_file: Path
    files: dict[str, str] = field(default_factory=dict)
    document: dict = field(default_factory=dict)


def sha256_of(path: Path) -> str:
    """The sha256 (hex) of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def is_file_parameter(value: object) -> bool:
    """Whether a String parameter value names a file relative to the scenario file."""
    return isinstance(value, str) and value.startswith(RELATIVE_PREFIXES)


class _Copier:
    """Copies files into one folder under unique names, once each."""

    def __init__(self, out_dir: Path, file: str, write: bool) -> None:
        self.out_dir = out_dir
        self.file = file
        self.write = write
        self.files: dict[str, str] = {}
        self._by_source: dict[Path, str] = {}

    def add_as(self, source: Path, relative: str, key: str) -> str:
        """Copy ``source`` to ``relative`` (a path in the out folder) exactly."""
        source = source.resolve()
        if not source.is_file():
            raise ScenarioError(self.file, key, f"file not found: {source}")
        copied = source
        if self.write:
            copied = self.out_dir / relative
            copied.parent.mkdir(parents=True, exist_ok=True)
            if copied.resolve() != source:
                tmp = copied.with_name(copied.name + ".tmp")
                shutil.copyfile(source, tmp)
                tmp.replace(copied)
        self.files[relative] = sha256_of(copied)
        self._by_source[source] = relative
        return relative

    def add(self, source: Path, folder: str, key: str) -> str:
        """Copy ``source`` into ``folder``; return its path relative to the out folder."""
        resolved = source.resolve()
        if resolved in self._by_source:  # a file used twice is copied once
            return self._by_source[resolved]
        stem, suffix = resolved.stem, resolved.suffix
        relative = f"{folder}/{resolved.name}"
        n = 2
        while relative in self.files:
            relative = f"{folder}/{stem}-{n}{suffix}"
            n += 1
        return self.add_as(resolved, relative, key)


def bundle_scenario(data: dict, source: Path | None, out_dir: Path, write: bool = True) -> Bundle:
    """Copy a scenario and every file it refers to into ``out_dir``.

    Parameters
    ----------
    data : dict
        The scenario document (as read from TOML, overrides applied).
    source : Path, optional
        The scenario file it was read from: relative paths resolve against its folder.
        None for a document built in code (relative paths resolve against the
        working directory).
    out_dir : Path
        The run folder or campaign store (created).
    write : bool
        False: write nothing, only say what would be written, with the digests (a
        campaign's job is known before its store is touched).

    Returns
    -------
    Bundle
        The written ``scenario.toml``, the copied files and their sha256.
    """
    from orchestrator.cosim.scenario import flat_unit_tables, parse_scenario
    from orchestrator.cosim.ssp import read_ssd

    out_dir = Path(out_dir)
    if write:
        out_dir.mkdir(parents=True, exist_ok=True)
    # parsed: checked, and every path in it resolved the one way scenario.py resolves them
    scenario = parse_scenario(data, Path(source).resolve() if source is not None else None)
    doc = copy.deepcopy(data)
    copier = _Copier(out_dir, scenario.file, write)
    units = flat_unit_tables(doc.get("units", {}))
    if "units" in doc:
        doc["units"] = units
    system = read_ssd(scenario.system)
    texts: dict[str, str] = {}  # bundled path -> text of the system's .ssd files
    if scenario.system.suffix == ".ssp":  # an archive holds its FMUs and files
        doc["system"] = copier.add(scenario.system, SYSTEM_DIR, "system")
        for name, override in scenario.units.items():
            if override.fmu is not None:
                units[name]["fmu"] = copier.add(override.fmu, FMU_DIR, f"units.{name}.fmu")
    else:
        texts = _system_texts(scenario, system, copier, units)
        doc["system"] = SYSTEM_FILE
    for name, override in scenario.units.items():
        for key, value in override.parameters.items():
            # "./x" (resolved by the parser) or an absolute path: a file the FMU reads (a
            # value the system binds travels in the system's files)
            if isinstance(value, str) and Path(value).is_absolute() and key not in override.origins:
                where = f"units.{name}.parameters.{key}"
                units[name]["parameters"][key] = "./" + copier.add(Path(value), DATA_DIR, where)
    for name, spec in scenario.python_units.items():
        for key, value in spec.options.items():
            if key.endswith(FILE_OPTION_SUFFIX) and isinstance(value, str):
                where = f"python_units.{name}.options.{key}"
                doc["python_units"][name]["options"][key] = copier.add(Path(value), DATA_DIR, where)
    for rel, text in texts.items():
        copier.files[rel] = hashlib.sha256(text.encode("utf-8")).hexdigest()
    from orchestrator.cosim.scenario import dump_scenario

    scenario_file = out_dir / SCENARIO_FILE
    files = dict(sorted(copier.files.items()))
    if write:
        for rel, text in texts.items():
            (out_dir / rel).parent.mkdir(parents=True, exist_ok=True)
            _write_text(out_dir / rel, text)
        _write_text(scenario_file, dump_scenario(doc))
        manifest = "".join(f"{sha}  {rel}\n" for rel, sha in files.items())
        _write_text(out_dir / MANIFEST, manifest)
    return Bundle(scenario_file=scenario_file, files=files, document=doc)


def _system_texts(
    scenario: object, system: SystemDescription, copier: _Copier, units: dict
) -> dict[str, str]:
    """The system's .ssd files as bundled (path in the folder -> text), every FMU copied
    into ``fmus/`` and each component's ``source`` rewritten to it; the top-level .ssd is
    ``SystemStructure.ssd``, the other files of the system (referenced .ssd and .ssp,
    .ssv, .ssm) keep their place relative to it. A unit's ``fmu`` swap is copied too,
    and a top-level component points at it."""
    top = system.source
    assert top is not None
    home = top.parent.resolve()
    layout = {top.resolve(): SYSTEM_FILE}
    for file in system.files[1:]:
        file = file.resolve()
        if file.suffix == ".fmu" or _in_unpacked_archive(file) or file in layout:
            continue  # an FMU is bundled as a component; an archive brings its own files
        try:
            rel = file.relative_to(home).as_posix()
        except ValueError:
            raise ScenarioError(
                scenario.file,  # type: ignore[attr-defined]
                "system",
                f"{file} is a file of the system outside its folder {home}: a run folder "
                "cannot hold it (move it beside the system's .ssd)",
            ) from None
        layout[file] = rel
    # each component declaration -> (the bundled FMUs its units want, its FMU, one unit)
    declared: dict[tuple[Path, int], tuple[set[str], Path, str]] = {}
    for name, fmu_path in system.components.items():
        file, position = system.declared_in[name]
        file = file.resolve()
        override = scenario.units.get(name)  # type: ignore[attr-defined]
        swapped = override is not None and override.fmu is not None
        if swapped:
            units[name]["fmu"] = copier.add(override.fmu, FMU_DIR, f"units.{name}.fmu")
        if file not in layout:
            continue  # inside an archive, which is copied as it is
        target = units[name]["fmu"] if swapped and file == top.resolve() else None
        if target is None:
            target = copier.add(fmu_path, FMU_DIR, f"{file}: Component {name}")
        declared.setdefault((file, position), (set(), fmu_path, name))[0].add(target)
    sources: dict[Path, dict[int, str]] = {}  # .ssd -> {component position: bundled FMU}
    for (file, position), (targets, fmu_path, name) in declared.items():
        if len(targets) > 1:  # one declaration, two units (an .ssd used twice): the original
            targets = {copier.add(fmu_path, FMU_DIR, f"{file}: Component {name}")}
        sources.setdefault(file, {})[position] = targets.pop()
    texts = {}
    for file, rel in layout.items():
        if file.suffix != ".ssd":
            copier.add_as(file, rel, "system")
            continue
        base = Path(rel).parent
        relative = {
            i: Path(os.path.relpath(target, base)).as_posix()
            for i, target in sources.get(file, {}).items()
        }
        texts[rel] = _rewrite_sources(file.read_text(encoding="utf-8"), relative)
    return texts


def _in_unpacked_archive(file: Path) -> bool:
    from orchestrator.cosim.ssp import UNPACKED_ROOT

    return UNPACKED_ROOT in file.parents


def _rewrite_sources(ssd_text: str, sources: dict[int, str]) -> str:
    """The .ssd text with the ``source`` of the components at the given positions (in
    document order, comments skipped) replaced; all else as it was."""
    comments = [(m.start(), m.end()) for m in _COMMENT.finditer(ssd_text)]
    position = -1

    def component(tag: re.Match) -> str:
        nonlocal position
        text = tag.group(0)
        if any(start <= tag.start() < end for start, end in comments):
            return text
        position += 1
        if position not in sources:
            return text
        new = sources[position]
        return _SOURCE_ATTRIBUTE.sub(lambda m: f"{m.group(1)}{m.group(2)}{new}{m.group(2)}", text)

    return _COMPONENT_TAG.sub(component, ssd_text)


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as stream:  # bytes as hashed
        stream.write(text)
    tmp.replace(path)


def read_manifest(folder: Path) -> dict[str, str] | None:
    """``SHA256SUMS`` of a folder as {relative path: sha256}, or None without one."""
    manifest = Path(folder) / MANIFEST
    if not manifest.exists():
        return None
    files = {}
    for number, line in enumerate(manifest.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        sha, sep, rel = line.partition("  ")
        if not sep or len(sha) != 64:
            raise ScenarioError(str(manifest), f"line {number}", f"not 'SHA256  PATH': {line!r}")
        files[rel] = sha
    return files


def verify_bundle(scenario_path: Path) -> dict[str, str] | None:
    """Check the files of the folder of ``scenario_path`` against its ``SHA256SUMS``.

    Returns the manifest (None when the folder has none: not a bundle).

    Raises
    ------
    ScenarioError
        Naming the first file that is missing or whose sha256 differs.
    """
    folder = Path(scenario_path).resolve().parent
    files = read_manifest(folder)
    if files is None:
        return None
    for rel, expected in files.items():
        path = folder / rel
        if not path.is_file():
            raise ScenarioError(str(path), "", f"missing (listed in {folder / MANIFEST})")
        actual = sha256_of(path)
        if actual != expected:
            raise ScenarioError(
                str(path),
                "",
                f"sha256 {actual[:12]}… differs from {expected[:12]}… in {folder / MANIFEST}"
                " (the file was changed after the run)",
            )
    return files


def describe_bundle(data: dict, source: Path | None) -> Bundle:
    """What a bundle of ``data`` holds (relative document, file digests), written nowhere:
    the same for every folder, so it describes a campaign's job before its store is used."""
    return bundle_scenario(data, source, Path(), write=False)

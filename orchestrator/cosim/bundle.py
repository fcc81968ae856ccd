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
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.errors import ScenarioError

MANIFEST = "SHA256SUMS"
SCENARIO_FILE = "scenario.toml"
SYSTEM_FILE = "SystemStructure.ssd"
FMU_DIR = "fmus"
DATA_DIR = "files"
#: a String parameter with this prefix is a path relative to the scenario file
RELATIVE_PREFIXES = ("./", "../")
#: a Python unit option with this suffix is a path relative to the scenario file
FILE_OPTION_SUFFIX = "_file"

_COMPONENT_TAG = re.compile(r"<(?:[\w.-]+:)?Component\b[^>]*>")
_SOURCE_ATTRIBUTE = re.compile(r"""(\bsource\s*=\s*)(["'])(.*?)\2""")
_NAME_ATTRIBUTE = re.compile(r"""(\bname\s*=\s*)(["'])(.*?)\2""")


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

    def add(self, source: Path, folder: str, key: str) -> str:
        """Copy ``source`` into ``folder``; return its path relative to the out folder."""
        source = source.resolve()
        if source in self._by_source:
            return self._by_source[source]
        if not source.is_file():
            raise ScenarioError(self.file, key, f"file not found: {source}")
        stem, suffix = source.stem, source.suffix
        relative = f"{folder}/{source.name}"
        n = 2
        while relative in self.files:
            relative = f"{folder}/{stem}-{n}{suffix}"
            n += 1
        copied = source
        if self.write:
            copied = self.out_dir / relative
            copied.parent.mkdir(parents=True, exist_ok=True)
            if copied.resolve() != source:
                tmp = copied.with_name(copied.name + ".tmp")
                shutil.copyfile(source, tmp)
                tmp.replace(copied)
        self.files[relative] = sha256_of(copied)
        self._by_source[source] = relative  # a file used twice is copied once
        return relative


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
    from orchestrator.cosim.scenario import parse_scenario
    from orchestrator.cosim.ssp import read_ssd

    out_dir = Path(out_dir)
    if write:
        out_dir.mkdir(parents=True, exist_ok=True)
    # parsed: checked, and every path in it resolved the one way scenario.py resolves them
    scenario = parse_scenario(data, Path(source).resolve() if source is not None else None)
    doc = copy.deepcopy(data)
    copier = _Copier(out_dir, scenario.file, write)
    system_path = scenario.system / SYSTEM_FILE if scenario.system.is_dir() else scenario.system
    system = read_ssd(system_path)
    units = doc.get("units", {})
    sources: dict[str, str] = {}  # component -> bundled path of its FMU
    for name, fmu_path in system.components.items():
        override = scenario.units.get(name)
        if override is not None and override.fmu is not None:
            sources[name] = units[name]["fmu"] = copier.add(
                override.fmu, FMU_DIR, f"units.{name}.fmu"
            )
        else:
            sources[name] = copier.add(fmu_path, FMU_DIR, f"{system_path}: Component {name}")
    for name, override in scenario.units.items():
        for key, value in override.parameters.items():
            # "./x" (resolved by the parser) or an absolute path: a file the FMU reads
            if isinstance(value, str) and Path(value).is_absolute():
                where = f"units.{name}.parameters.{key}"
                units[name]["parameters"][key] = "./" + copier.add(Path(value), DATA_DIR, where)
    for name, spec in scenario.python_units.items():
        for key, value in spec.options.items():
            if key.endswith(FILE_OPTION_SUFFIX) and isinstance(value, str):
                where = f"python_units.{name}.options.{key}"
                doc["python_units"][name]["options"][key] = copier.add(Path(value), DATA_DIR, where)
    ssd_text = system_path.read_text(encoding="utf-8")
    ssd_text = _rewrite_sources(ssd_text, sources)
    copier.files[SYSTEM_FILE] = hashlib.sha256(ssd_text.encode("utf-8")).hexdigest()
    doc["system"] = SYSTEM_FILE
    from orchestrator.cosim.scenario import dump_scenario

    scenario_file = out_dir / SCENARIO_FILE
    files = dict(sorted(copier.files.items()))
    if write:
        _write_text(out_dir / SYSTEM_FILE, ssd_text)
        _write_text(scenario_file, dump_scenario(doc))
        manifest = "".join(f"{sha}  {rel}\n" for rel, sha in files.items())
        _write_text(out_dir / MANIFEST, manifest)
    return Bundle(scenario_file=scenario_file, files=files, document=doc)


def _rewrite_sources(ssd_text: str, sources: dict[str, str]) -> str:
    """The .ssd text with each named Component's ``source`` replaced (all else as it was)."""

    def component(tag: re.Match) -> str:
        text = tag.group(0)
        name = _NAME_ATTRIBUTE.search(text)
        if name is None or name.group(3) not in sources:
            return text
        new = sources[name.group(3)]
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

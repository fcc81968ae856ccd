"""A campaign's files as bytes that travel with the job, rebuilt in a cache on each worker.

A worker needs only the installed package: the scenario, its system, FMUs and data files
come with the job. :func:`pack_job` reads them on the driver as a :class:`JobFiles`: each
file's bytes once, keyed by its sha256 (the digests of the run folder's ``SHA256SUMS``,
:mod:`orchestrator.cosim.bundle`), and the folder layout (relative path -> sha256). A
scenario that is not a run folder is bundled first, into a temporary folder that is gone
before any run starts: nothing on a worker refers to a path of the driver.

The driver sends the :class:`JobFiles` to the cluster once per client, as the result of a
task keyed by the job's digest (:func:`job_future`); Dask copies it to a worker with the
first run it gives that worker, and each worker process rebuilds the folder once
(:func:`materialise`) under its cache directory, named by the job's digest
(:attr:`JobFiles.digest`, the sha256 of the layout): ``$KITECOSIM_JOB_CACHE`` or
``<tmp>/kitecosim-jobs``. Every file written is
checked against its digest; a folder already complete (another worker process on the same
host, an earlier campaign) is used as it is.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import weakref
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.cosim.bundle import MANIFEST, SCENARIO_FILE, read_manifest, verify_bundle
from orchestrator.errors import CampaignError

#: environment variable naming a worker's cache of job folders
CACHE_VARIABLE = "KITECOSIM_JOB_CACHE"
#: the marker written last into a complete job folder
COMPLETE_MARKER = ".complete"


@dataclass(frozen=True)
class JobFiles:
    """A run folder as bytes: what a worker needs to run a campaign's scenario.

    Attributes
    ----------
    layout : dict
        Path relative to the folder -> sha256 (hex) of its bytes; holds ``scenario.toml``
        and ``SHA256SUMS``.
    blobs : dict
        sha256 -> bytes, each distinct content once.
    """

    layout: dict[str, str]
    blobs: dict[str, bytes] = field(repr=False)

    @property
    def digest(self) -> str:
        """The sha256 of the layout: names the job's folder on a worker."""
        text = "".join(f"{sha}  {rel}\n" for rel, sha in sorted(self.layout.items()))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @property
    def size(self) -> int:
        """Bytes that travel (each distinct content once) [B]."""
        return sum(len(b) for b in self.blobs.values())


def pack_job(scenario_file: Path) -> JobFiles:
    """The files of a campaign's scenario as a :class:`JobFiles`.

    A scenario beside a ``SHA256SUMS`` (a run folder or campaign store) travels as that
    folder: its files are checked against the manifest first. Any other scenario is
    bundled (:func:`~orchestrator.cosim.bundle.bundle_scenario`) into a temporary folder
    that is packed and removed.

    Raises
    ------
    ScenarioError
        A file of the folder is missing or differs from its digest; a file the scenario
        names does not exist.
    """
    scenario_file = Path(scenario_file).resolve()
    if scenario_file.name == SCENARIO_FILE and verify_bundle(scenario_file) is not None:
        return _pack_folder(scenario_file.parent)
    from orchestrator.cosim.bundle import bundle_scenario
    from orchestrator.cosim.scenario import read_scenario_document

    data, path = read_scenario_document(scenario_file)
    with tempfile.TemporaryDirectory(prefix="kitecosim-pack-") as tmp:
        bundle_scenario(data, path, Path(tmp))
        return _pack_folder(Path(tmp))


def _pack_folder(folder: Path) -> JobFiles:
    manifest = read_manifest(folder)
    assert manifest is not None  # a folder bundled or verified above
    layout: dict[str, str] = {}
    blobs: dict[str, bytes] = {}
    for rel in [*manifest, SCENARIO_FILE, MANIFEST]:
        content = (folder / rel).read_bytes()
        sha = hashlib.sha256(content).hexdigest()
        layout[rel] = sha
        blobs.setdefault(sha, content)
    return JobFiles(layout=layout, blobs=blobs)


#: the future of each job's JobFiles, per client, by job digest (a client's futures die with it)
_JOB_FUTURES: weakref.WeakKeyDictionary[object, dict[str, object]] = weakref.WeakKeyDictionary()


def job_future(client: object, job: JobFiles) -> object:
    """A Dask future of ``job`` on ``client``'s cluster, sent once per client and job.

    A task that returns ``job``, keyed by its digest: the scheduler keeps the task, one
    worker computes it, the others fetch the value from a peer with their first run of the
    job (Dask keeps it in their memory while the future lives): once per worker, also over
    the many calls of :func:`~orchestrator.cosim.campaign.run_campaign` of one search. A
    worker that dies with it does not lose it (scattered data would be): the scheduler
    runs the task again.
    """
    futures = _JOB_FUTURES.setdefault(client, {})
    future = futures.get(job.digest)
    if future is None or future.status in ("error", "cancelled", "lost"):  # type: ignore[attr-defined]
        future = client.submit(  # type: ignore[attr-defined]
            _job_value, job, key=f"kitecosim-job-{job.digest}", pure=True, retries=1
        )
        futures[job.digest] = future
    return future


def _job_value(job: JobFiles) -> JobFiles:
    """The value of a job's task (:func:`job_future`)."""
    return job


def cache_root() -> Path:
    """Where this process rebuilds job folders: ``$KITECOSIM_JOB_CACHE`` or
    ``<tmp>/kitecosim-jobs``."""
    configured = os.environ.get(CACHE_VARIABLE)
    return Path(configured) if configured else Path(tempfile.gettempdir()) / "kitecosim-jobs"


def materialise(job: JobFiles, root: Path | None = None) -> Path:
    """The job's folder under ``root`` (default :func:`cache_root`), written if not yet
    complete; returns its ``scenario.toml``.

    Files are written into a private folder, checked against their digests, and the folder
    renamed into place (another process that won the race leaves its folder, which is
    used).

    Raises
    ------
    CampaignError
        The cache folder cannot be written, or a blob does not match its digest.
    """
    root = Path(root) if root is not None else cache_root()
    folder = root / job.digest
    if (folder / COMPLETE_MARKER).exists():
        return folder / SCENARIO_FILE
    try:
        root.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=f".{job.digest[:12]}-", dir=root))
        try:
            _write_layout(job, work)
            try:
                work.rename(folder)
            except OSError:  # another process completed it first
                if not (folder / COMPLETE_MARKER).exists():
                    raise
        finally:
            shutil.rmtree(work, ignore_errors=True)
    except OSError as exc:
        raise CampaignError(f"{root}: cannot write the job's files ({exc})") from exc
    return folder / SCENARIO_FILE


def _write_layout(job: JobFiles, work: Path) -> None:
    for rel, sha in job.layout.items():
        content = job.blobs.get(sha)
        if content is None or hashlib.sha256(content).hexdigest() != sha:
            raise CampaignError(f"job {job.digest[:12]}: the bytes of {rel} do not match {sha}")
        target = work / rel
        if not target.resolve().is_relative_to(work.resolve()):
            raise CampaignError(f"job {job.digest[:12]}: {rel} leaves the job's folder")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(content)
    (work / COMPLETE_MARKER).write_text(job.digest + "\n")

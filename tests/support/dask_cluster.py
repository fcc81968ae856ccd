"""Local Dask clusters for the campaign tests: worker processes, quiet logs."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def local_client(
    n_workers: int,
    threads_per_worker: int = 1,
    silence_logs: int = logging.ERROR,
    env: dict[str, str] | None = None,
) -> Iterator[object]:
    """A client of a new local cluster of ``n_workers`` processes, closed on exit.

    Parameters
    ----------
    n_workers : int
        Worker processes.
    threads_per_worker : int
        Threads of each worker (each runs one task at a time).
    silence_logs : int
        The logging level below which the cluster's logs are dropped.
    env : dict of str to str, optional
        Environment variables set in the workers.
    """
    from dask.distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=threads_per_worker,
            processes=True,
            dashboard_address=":0",
            silence_logs=silence_logs,
            env=env,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def refuse_clients(monkeypatch: object, where: str) -> None:
    """Make ``where`` (a dotted ``start_client`` that a module imported) fail the test when
    called: the checks under test must come before any Dask client starts."""

    def refuse(*args: object, **kwargs: object) -> object:
        raise AssertionError("a Dask client was started")

    monkeypatch.setattr(where, refuse)  # type: ignore[attr-defined]

"""Run independent tasks on Dask: a local cluster by default, or any running scheduler.

Every task returns a plain dict; a task that raises, or a worker that dies,
is recorded against its item as ``{"error": ...}`` and the others go on.
Results come back in the order of the items, whatever the number of
workers.
"""

from __future__ import annotations

import logging
from contextlib import nullcontext
from pathlib import Path
from typing import Callable, Sequence

__all__ = ["run_tasks", "run_case_task"]


def _name(item: dict) -> str:
    """What a finished task's progress line calls it: its case's key, if it has one."""
    case = item.get("case")
    return getattr(case, "key", "") or str(item.get("index", ""))


def run_case_task(item: dict) -> dict:
    """One :func:`scenarios.runner.run_case` on a worker: the record as JSON data.

    ``item`` holds ``case``, ``experiment``, ``folder`` and ``fmus``, and
    optionally ``traces`` (write the CSV and ``.ssp``; default yes) and
    ``reuse`` (the FMUs extracted once per worker; default yes).
    """
    from .runner import run_case
    record, _ = run_case(item["case"], item["experiment"], Path(item["folder"]),
                         Path(item["fmus"]), item.get("traces", True), item.get("reuse", True))
    return record.to_json()


def run_tasks(function: Callable[[dict], dict], items: Sequence[dict], workers: int = 2,
              scheduler: str | None = None, progress: bool | None = None,
              label: str = "tasks", client=None) -> list[dict]:
    """``[function(item) for item in items]`` on Dask, failures recorded per item.

    Parameters
    ----------
    function : callable
        Importable (module-level) function of one dict.
    items : sequence of dict
    workers : int
        Worker processes of the local cluster (one thread each); ignored
        with ``scheduler``.
    scheduler : str, optional
        Address of a running Dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
    progress : bool, optional
        Progress on stderr (:class:`components.commands.Progress`: a bar on a
        terminal, a line per finished task otherwise); on by default.
    client : distributed.Client, optional
        An open client to use (and leave open), e.g. to time throughput
        without the cluster's start-up.
    """
    from dask.distributed import Client, LocalCluster, as_completed

    from components.commands import Progress
    cluster, owned = None, client is None
    if client is not None:
        pass
    elif scheduler is None:       # its workers' log lines only from errors up (-v: quiet())
        cluster = LocalCluster(n_workers=max(1, int(workers)), threads_per_worker=1,
                               processes=True, dashboard_address=None,
                               silence_logs=logging.getLogger("distributed").getEffectiveLevel())
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = client.map(function, list(items), pure=False)
        index = {future.key: k for k, future in enumerate(futures)}
        results: list[dict | None] = [None] * len(futures)
        with Progress(len(futures), label) if progress is not False else nullcontext() as shown:
            for future in as_completed(futures):
                k = index[future.key]
                try:
                    results[k] = future.result()
                except Exception as error:  # noqa: BLE001 - a dead worker, recorded per item
                    results[k] = {**items[k], "error": f"{type(error).__name__}: {error}"}
                if shown is not None:
                    shown.done(_name(items[k]))
        return results
    finally:
        if owned:
            client.close()
        if cluster is not None:
            cluster.close()

"""Run independent tasks on Dask: a local cluster by default, or any running scheduler.

Every task returns a plain dict; a task that raises, or a worker that dies,
is recorded against its item as ``{"error": ...}`` and the others go on.
Results come back in the order of the items, whatever the number of
workers. Many items go to the workers in batches (:func:`batch_size`): a
Dask task costs the scheduler, the client and the worker a few milliseconds,
about a tenth of a native Monte Carlo run's own time on two cores. A batch
whose worker dies is run again item by item, one at a time (its items that had
finished too: a task's results come back only with the whole batch), so the failure
is recorded against the item that caused it alone.
"""

from __future__ import annotations

import logging
import numbers
from contextlib import nullcontext
from pathlib import Path
from typing import Callable, Sequence

__all__ = ["run_tasks", "run_case_task", "batch_size"]

#: at most this many items per Dask task, and at least this many tasks per worker thread
MAX_BATCH, BATCHES_PER_THREAD = 16, 8


def _name(item: dict) -> str:
    """What a finished task's progress line calls it: its case's key, if it has one."""
    case = item.get("case")
    return getattr(case, "key", "") or str(item.get("index", ""))


def _failed(item: dict, error: BaseException) -> dict:
    """The record of an item whose task raised ``error`` (or whose worker died)."""
    return {**item, "error": f"{type(error).__name__}: {error}"}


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


def _run_batch(function: Callable[[dict], dict], batch: list[dict]) -> list[dict]:
    """``function`` on each item of ``batch`` in turn, a raising item recorded alone."""
    results = []
    for item in batch:
        try:
            results.append(function(item))
        except Exception as error:  # noqa: BLE001 - recorded against its item, as a task's
            results.append(_failed(item, error))
    return results


def batch_size(items: int, threads: int) -> int:
    """Items per Dask task.

    Parameters
    ----------
    items : int
        How many items the tasks run.
    threads : int
        Worker threads of the cluster (0 counts as 1).

    Returns
    -------
    int
        1 for few items, else enough batches to balance ``threads`` (at least
        :data:`BATCHES_PER_THREAD` a thread) and at most :data:`MAX_BATCH` items.
    """
    return max(1, min(MAX_BATCH, items // (BATCHES_PER_THREAD * max(1, threads))))


def run_tasks(function: Callable[[dict], dict], items: Sequence[dict], workers: int = 2,
              scheduler: str | None = None, progress: bool | None = None,
              label: str = "tasks", client=None, batch: int | None = None) -> list[dict]:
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
    batch : int, optional
        Items per Dask task; by default :func:`batch_size` of the items and the
        cluster's worker threads. No result depends on it.
    """
    from dask.distributed import Client, LocalCluster, as_completed

    from components.commands import Progress
    items = list(items)
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, numbers.Integral)
                              or batch < 1):
        raise ValueError(f"batch must be a whole number >= 1, got {batch!r}")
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
        size = int(batch) if batch is not None else \
            batch_size(len(items), sum(client.nthreads().values()))
        batches = [list(range(k, min(k + size, len(items)))) for k in range(0, len(items), size)]
        futures = client.map(_run_batch, [function] * len(batches),
                             [[items[k] for k in b] for b in batches], pure=False)
        members = {future.key: b for future, b in zip(futures, batches)}
        results: list[dict | None] = [None] * len(items)
        finished = as_completed(futures)
        rerun: dict[str, list[int]] = {}     # a dead batch's items still to run, one at a time

        def submit_alone(waiting: list[int]) -> None:
            future = client.submit(_run_batch, function, [items[waiting[0]]], pure=False)
            members[future.key], rerun[future.key] = waiting[:1], waiting[1:]
            finished.add(future)

        with Progress(len(items), label) if progress is not False else nullcontext() as shown:
            for future in finished:
                indices = members[future.key]
                try:
                    done = future.result()
                except Exception as error:  # noqa: BLE001 - a dead worker, recorded per item
                    if len(indices) > 1:      # again item by item: the failure is one item's
                        submit_alone(indices)
                        continue
                    done = [_failed(items[indices[0]], error)]
                for k, result in zip(indices, done):
                    results[k] = result
                    if shown is not None:
                        shown.done(_name(items[k]))
                if rerun.get(future.key):
                    submit_alone(rerun[future.key])
        return results
    finally:
        if owned:
            client.close()
        if cluster is not None:
            cluster.close()

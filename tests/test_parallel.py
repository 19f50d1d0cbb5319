"""Tasks on Dask in batches: results in the items' order and the same for any batch size;
a raising item, or one whose worker dies, is recorded against that item alone."""

from __future__ import annotations

import logging
import os

import pytest

from scenarios.parallel import MAX_BATCH, batch_size, run_tasks


@pytest.mark.parametrize("items, threads, size", [
    (0, 2, 1), (8, 2, 1), (31, 2, 1), (32, 2, 2), (400, 2, MAX_BATCH), (4000, 2, MAX_BATCH),
    (100, 1, 12), (100, 0, 12), (100, 16, 1)])
def test_batch_size_balances_the_threads_and_is_bounded(items, threads, size):
    assert batch_size(items, threads) == size


def test_batches_give_the_items_results_in_order_and_a_raising_item_alone(dask_scheduler):
    def square(item):
        if item["i"] == 3:
            raise ValueError("three is refused")
        return {"square": item["i"] ** 2}

    items = [{"i": i} for i in range(7)]
    expected = [{"square": i * i} for i in range(7)]
    expected[3] = {"i": 3, "error": "ValueError: three is refused"}
    for batch in (1, 2, 3, 7, None):
        assert run_tasks(square, items, scheduler=dask_scheduler, progress=False,
                         batch=batch) == expected


@pytest.mark.parametrize("batch", [0, -1, 1.5, True, "2", float("nan"), float("inf")])
def test_a_bad_batch_size_is_refused_before_anything_runs(batch):
    with pytest.raises((ValueError, TypeError), match="batch"):
        run_tasks(lambda item: item, [{}], scheduler="tcp://127.0.0.1:1", batch=batch)


@pytest.mark.slow
def test_a_dead_worker_fails_only_the_item_that_killed_it(tmp_path):
    """The batch of three is run again item by item after its worker died, so two of its
    items finish and the one that kills is recorded (Dask retries none: allowed-failures 0,
    so each run kills the worker once)."""
    import dask
    from dask.distributed import LocalCluster

    def crash_on_one(item):
        if item["i"] == 1:
            os._exit(3)
        return {"survived": item["i"]}

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                         dashboard_address=None, silence_logs=logging.CRITICAL) as cluster:
        results = run_tasks(crash_on_one, [{"i": i} for i in range(3)],
                            scheduler=cluster.scheduler_address, progress=False, batch=3)
    assert [r.get("survived") for r in results] == [0, None, 2]
    assert results[1]["i"] == 1 and "KilledWorker" in results[1]["error"]

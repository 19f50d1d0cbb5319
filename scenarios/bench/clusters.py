"""The Dask clusters of the benchmark's Monte Carlo cases (see :mod:`scenarios.bench.benchmark`).

``with clusters(workers) as cluster`` gives a running local cluster of
``workers`` processes (one thread each). The benchmark starts a fresh one for
each case and closes it after (:class:`Clusters`, the default); its smoke
(``--smoke``) keeps one cluster for all its Dask cases (``Clusters(shared=True)``):
started with the first case's workers, scaled up to each next case's, closed
when the smoke ends, so that it starts two worker processes instead of seven.
"""

from __future__ import annotations

from contextlib import contextmanager

__all__ = ["Clusters"]


def local_cluster(workers: int):
    """A new local cluster of ``workers`` processes, one thread each, no dashboard."""
    from dask.distributed import LocalCluster
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                        dashboard_address=None)


class Clusters:
    """Running local Dask clusters for the cases: ``with clusters(workers) as cluster``.

    Parameters
    ----------
    shared : bool
        False: a fresh cluster for each ``with``, closed at its end. True: one
        cluster for every ``with``, scaled up to the workers each asks for (never
        down: ``ValueError``), closed by :meth:`close` (or at the end of a
        ``with Clusters(shared=True)``).
    """

    def __init__(self, shared: bool = False):
        self.shared, self.cluster = shared, None

    @contextmanager
    def __call__(self, workers: int):
        if not self.shared:
            with local_cluster(workers) as cluster:
                yield cluster
            return
        if self.cluster is None:
            self.cluster = local_cluster(workers)
        running = len(self.cluster.worker_spec)
        if workers < running:
            raise ValueError(f"the shared cluster has {running} workers; "
                             f"a case asks for {workers}")
        if workers > running:
            self.cluster.scale(workers)
            self.cluster.wait_for_workers(workers, timeout=120)
        yield self.cluster

    def close(self) -> None:
        """Close the shared cluster (if one was started)."""
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def __enter__(self) -> "Clusters":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

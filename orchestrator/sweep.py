"""Fan-out of independent points (sweep frequencies, Monte Carlo samples, candidate fits) through Dask.

:func:`map_points` runs ``fn(point)`` for every point on a ``dask.distributed`` cluster: a LocalCluster of
worker processes (one thread each) by default, an existing scheduler when given its address or a
``distributed.Client``, or in-process with ``scheduler="serial"`` (debugging, tiny sweeps).

Fault tolerance: a task whose worker dies (crash, OOM, killed) is rescheduled by the Dask scheduler on
another worker and recomputed; a task is given up (``KilledWorker``) only after it has taken down
``allowed_failures`` workers (Dask setting ``distributed.scheduler.allowed-failures``, default 3), which
protects the cluster from a point that always crashes its worker. An exception raised by ``fn`` itself is
not retried (it is deterministic) and propagates to the caller, after the remaining tasks are cancelled.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from contextlib import contextmanager

import dask
from distributed import Client, LocalCluster, as_completed
from tqdm.auto import tqdm

__all__ = ["map_points"]


@contextmanager
def _client(scheduler, n_workers: int | None, allowed_failures: int):
    if isinstance(scheduler, Client):
        yield scheduler
        return
    if isinstance(scheduler, str):
        with Client(scheduler) as client:
            yield client
        return
    if scheduler is not None:
        raise TypeError(
            f"scheduler must be None, 'serial', an address or a distributed.Client; got {scheduler!r}"
        )
    n = n_workers or min(2, os.cpu_count() or 1)
    # The scheduler reads allowed-failures when it starts, so the setting must wrap the cluster creation.
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures}):
        with LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster:
            with Client(cluster) as client:
                yield client


def map_points(
    fn: Callable,
    points: Iterable,
    *,
    scheduler=None,
    progress: bool = True,
    n_workers: int | None = None,
    allowed_failures: int = 3,
    description: str = "points",
) -> list:
    """Evaluate ``fn(point)`` for every point, in parallel; results in the order of ``points``.

    Parameters
    ----------
    fn : callable
        Picklable (cloudpickle) function of one point.
    points : iterable
        Picklable points.
    scheduler : None, "serial", str or distributed.Client, keyword-only
        None: a temporary LocalCluster (processes, 1 thread each; in this process for a single point);
        "serial": run in this process;
        an address such as ``"tcp://10.0.0.5:8786"``: that scheduler; a Client: use it (not closed).
    progress : bool, keyword-only
        Show a tqdm progress bar over completed points.
    n_workers : int, keyword-only
        Workers of the temporary LocalCluster (default ``min(2, cpu_count)``).
    allowed_failures : int, keyword-only
        Worker deaths a task may cause before it is abandoned (temporary LocalCluster only; an external
        scheduler uses its own configuration).
    description : str, keyword-only
        Label of the progress bar.

    Returns
    -------
    list
        ``[fn(p) for p in points]``.
    """
    points = list(points)
    bar = tqdm(total=len(points), desc=description, disable=not progress, leave=False)
    try:
        # One point gains nothing from a temporary cluster but its start-up time.
        if scheduler == "serial" or (scheduler is None and len(points) <= 1):
            results = []
            for p in points:
                results.append(fn(p))
                bar.update()
            return results
        if not points:
            return []
        with _client(scheduler, n_workers, allowed_failures) as client:
            futures = client.map(fn, points, pure=False)
            where = {f.key: i for i, f in enumerate(futures)}
            results = [None] * len(points)
            try:
                for fut in as_completed(futures):
                    results[where[fut.key]] = fut.result()
                    bar.update()
            except BaseException:
                client.cancel(futures)
                raise
            return results
    finally:
        bar.close()

"""Fan-out of independent points (sweep frequencies, Monte Carlo samples, candidate fits) through Dask.

:func:`map_points` runs ``fn(point)`` for every point on a ``dask.distributed`` cluster: a LocalCluster of
worker processes (one thread each) by default, an existing scheduler when given its address or a
``distributed.Client``, or in-process with ``scheduler="serial"`` (debugging, tiny sweeps).

Workers elsewhere: tasks never rely on the client's working directory or file system. Folders a sweep
needs (a system's SSD, parameter sets and FMUs) go as ``bundles``: scattered to every worker once, unpacked
once per worker into a content-addressed cache, and found there through :func:`orchestrator.bundle.resolve`
(:mod:`orchestrator.bundle`). Every task also checks that its worker runs the client's rotorcosim version.
An external scheduler that does not answer within ``connect_timeout`` is a one-line error.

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
from distributed import Client, KilledWorker, LocalCluster, as_completed
from tqdm.auto import tqdm

from fmus.errors import RotorcosimError
from orchestrator.bundle import FolderBundle, WorkerPayload, install
from orchestrator.isolation import DEFAULT_STEP_TIMEOUT, sweep_guard

__all__ = ["map_points", "open_scheduler", "CONNECT_TIMEOUT_S"]

#: Seconds to wait for an external scheduler to answer before giving up.
CONNECT_TIMEOUT_S = 10.0


def _connect(address: str, timeout: float) -> Client:
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise RotorcosimError(
            f"Dask scheduler {address}: no answer within {timeout:g} s ({type(exc).__name__}); check the "
            "address and that `dask scheduler` runs there"
        ) from None


def _identity(x):
    return x


def _with_payload(point, fn, payload: WorkerPayload):
    """Worker side of a task: version check and bundles (unpacked once per worker), then ``fn(point)``."""
    install(payload)
    return fn(point)


@contextmanager
def _client(scheduler, n_workers: int | None, allowed_failures: int, connect_timeout: float = CONNECT_TIMEOUT_S):
    if isinstance(scheduler, Client):
        yield scheduler
        return
    if isinstance(scheduler, str):
        with _connect(scheduler, connect_timeout) as client:
            yield client
        return
    if scheduler is not None:
        raise TypeError(
            f"scheduler must be None, 'serial', an address or a distributed.Client; got {scheduler!r}"
        )
    n = n_workers or min(2, os.cpu_count() or 1)
    # The scheduler reads allowed-failures when it starts, so the setting must wrap the cluster creation.
    # worker-saturation 1.0: with one thread per worker, a worker that dies takes no queued (innocent)
    # point with it.
    with dask.config.set({"distributed.scheduler.allowed-failures": allowed_failures,
                          "distributed.scheduler.worker-saturation": 1.0}):
        with LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster:
            with Client(cluster) as client:
                yield client


@contextmanager
def open_scheduler(scheduler=None, n_points: int = 2, *, n_workers: int | None = None,
                   allowed_failures: int = 3, connect_timeout: float = CONNECT_TIMEOUT_S):
    """What :func:`map_points` would run ``n_points`` points on, opened ahead of the call.

    Yields ``"serial"`` (``scheduler="serial"``, or None with at most one point) or a
    ``distributed.Client`` (the given one, a connection to an address, or a temporary LocalCluster closed on
    exit). Lets a caller start the workers while it still prepares the points (their start-up is seconds
    of process creation and imports).
    """
    if scheduler == "serial" or (scheduler is None and n_points <= 1):
        yield "serial"
        return
    with _client(scheduler, n_workers, allowed_failures, connect_timeout) as client:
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
    bundles: Iterable[FolderBundle] | Callable[[], Iterable[FolderBundle]] = (),
    connect_timeout: float = CONNECT_TIMEOUT_S,
    on_lost: Callable | None = None,
    step_timeout: float = DEFAULT_STEP_TIMEOUT,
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
    bundles : iterable of FolderBundle, or a callable returning one, keyword-only
        Folders the tasks read (see :mod:`orchestrator.bundle`); sent to each worker once (a callable is
        called only when a cluster is used). Not needed in
        this process (``"serial"``), where the paths are the client's own.
    connect_timeout : float, keyword-only
        Seconds to wait for an external scheduler [s].
    on_lost : callable, keyword-only
        ``on_lost(point, reason) -> result`` for a point given up because it took its worker(s) down
        (crash, exit, step timeout); default: raise :class:`RotorcosimError` with the reason, which names
        the component, the call and the time when the breadcrumb knows them.
    step_timeout : float, keyword-only
        A point whose FMU call does not return within this many seconds ends its worker [s].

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
        with _client(scheduler, n_workers, allowed_failures, connect_timeout) as client:
            from orchestrator import __version__

            # One copy of the payload per worker, not one per task.
            packed = tuple(bundles() if callable(bundles) else bundles)
            # A computed future, not a scattered one: when every worker holding it dies, the scheduler
            # computes it again on a new worker instead of forgetting it.
            payload = client.submit(_identity, WorkerPayload(__version__, packed), pure=False)
            # Breadcrumbs name the component and call of a point that took its worker down (isolation.py).
            with sweep_guard(fn, points, step_timeout=step_timeout) as guard:
                futures = client.map(_with_payload, guard.points, fn=guard.fn, payload=payload, pure=False)
                where = {f.key: i for i, f in enumerate(futures)}
                results = [None] * len(points)
                try:
                    for fut in as_completed(futures):
                        i = where[fut.key]
                        try:
                            results[i] = fut.result()
                        except KilledWorker:
                            if on_lost is None:
                                raise RotorcosimError(f"{description} {i}: {guard.lost(i)}") from None
                            results[i] = on_lost(points[i], guard.lost(i))
                        bar.update()
                except BaseException:
                    client.cancel(futures)
                    raise
            return results
    finally:
        bar.close()

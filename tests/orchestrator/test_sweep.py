"""map_points: order, equality with a serial run, error propagation, recomputation after a worker dies."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest
from distributed import Client, LocalCluster

from orchestrator.sweep import map_points


def _square(x):
    return x * x


def _fail_on_three(x):
    if x == 3:
        raise ValueError("point 3 is bad")
    return x


def _slow_marked(args):
    """Sleep, leaving a 'started' marker per execution and a 'done' marker per completed point."""
    x, folder = args
    folder = Path(folder)
    (folder / f"start_{x}_{os.getpid()}_{time.monotonic_ns()}").touch()
    time.sleep(0.25)
    (folder / f"done_{x}_{os.getpid()}").touch()
    return x**3 - 2 * x


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as c:
            yield c


def test_serial_returns_results_in_point_order():
    assert map_points(_square, range(6), scheduler="serial", progress=False) == [0, 1, 4, 9, 16, 25]


def test_cluster_results_equal_serial_in_point_order(client):
    points = list(range(20))[::-1]
    assert map_points(_square, points, scheduler=client, progress=False) == [p * p for p in points]


def test_exception_in_a_point_propagates(client):
    with pytest.raises(ValueError, match="point 3 is bad"):
        map_points(_fail_on_three, range(6), scheduler=client, progress=False)


def test_default_scheduler_starts_and_stops_a_local_cluster():
    assert map_points(_square, [1, 2, 3], n_workers=1, progress=False) == [1, 4, 9]


def test_empty_points_give_empty_list():
    assert map_points(_square, [], progress=False) == []


def test_unknown_scheduler_type_refused():
    with pytest.raises(TypeError, match="scheduler must be"):
        map_points(_square, [1], scheduler=3.5, progress=False)


def test_sweep_completes_after_a_worker_is_killed(client, tmp_path):
    """SIGKILL one worker in the middle of a task: Dask reschedules that task and the sweep completes."""
    client.wait_for_workers(2)
    victim = list(client.run(os.getpid).values())[0]
    points = [(x, str(tmp_path)) for x in range(12)]
    killed = []

    def running_on_victim():
        """Point the victim started less than 0.1 s ago (so it is inside its 0.25 s sleep), or None."""
        now = time.monotonic_ns()
        for marker in tmp_path.glob(f"start_*_{victim}_*"):
            _, x, _, t_ns = marker.name.split("_")
            if now - int(t_ns) < 100_000_000 and not (tmp_path / f"done_{x}_{victim}").exists():
                return int(x)
        return None

    def killer():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if len(list(tmp_path.glob("done_*"))) >= 3:
                x = running_on_victim()
                if x is not None:
                    os.kill(victim, signal.SIGKILL)
                    killed.append(x)
                    return
            time.sleep(0.005)

    thread = threading.Thread(target=killer)
    thread.start()
    result = map_points(_slow_marked, points, scheduler=client, progress=False)
    thread.join()
    assert killed, "the worker was never killed"
    # Same as the serial evaluation of the (pure) point function.
    assert result == [x**3 - 2 * x for x, _ in points]
    # The point that was running on the killed worker was started again elsewhere.
    assert len(list(tmp_path.glob(f"start_{killed[0]}_*"))) >= 2
    assert not (tmp_path / f"done_{killed[0]}_{victim}").exists()

"""Sweeps on a real Dask cluster whose workers share neither the client's working directory nor its files.

A ``dask scheduler`` and two ``dask worker`` processes are started in another folder (loopback only, every
wait bounded). The system travels to them as a content-addressed bundle (orchestrator/bundle.py); one worker
is killed while the sweep runs; the dataset must equal the LocalCluster run's.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from orchestrator import bundle as bundle_mod
from orchestrator.bundle import FolderBundle, WorkerPayload, install, resolve
from orchestrator.errors import RotorcosimError
from orchestrator.sweep import map_points

DASK = Path(sys.executable).with_name("dask")

EXPERIMENT = """
[experiment]
kind = "stepped_sine"
system = "hmbtr"
inputs = ["exc_DE_x", "exc_NDE_x"]
outputs = ["y_DE_x", "y_NDE_x"]
amplitude = 0.05
units = "V/V"

[stepped_sine]
frequencies_hz = [30.0, 45.0, 70.0, 100.0, 150.0, 220.0, 330.0, 500.0]  # calibrate needs 8 points
settle_cycles = 20
settle_s = 0.3
measure_cycles = 10
settle_tolerance = 0.03
"""


def _wait(predicate, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


@pytest.fixture
def cluster(tmp_path):
    """(address, worker processes, bundle cache folder) of a scheduler + 2 workers started elsewhere."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cache = tmp_path / "worker_cache"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["ROTORCOSIM_BUNDLE_CACHE"] = str(cache)
    env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = "5"
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "cluster.log", "wb")  # noqa: SIM115 - closed in the finally below
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sched_file)], cwd=elsewhere, env=env, stdout=log,
                              stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)]
    try:
        _wait(sched_file.exists, 60, "the scheduler file")
        _wait(lambda: "address" in sched_file.read_text(), 10, "the scheduler address")
        address = json.loads(sched_file.read_text())["address"]
        workers = []
        for i in range(2):
            (elsewhere / f"w{i}").mkdir()
            workers.append(subprocess.Popen(
                [str(DASK), "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                 "--name", f"w{i}", "--local-directory", str(elsewhere / f"w{i}"), "--no-nanny"],
                cwd=elsewhere / f"w{i}", env=env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL))
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as client:
            _wait(lambda: len(client.scheduler_info()["workers"]) == 2, 90, "two workers")
        yield address, workers, cache
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        log.close()


def _experiment(tmp_path):
    from orchestrator.experiments import load_experiment

    path = tmp_path / "stepped.toml"
    path.write_text(EXPERIMENT)
    return load_experiment(path)


def test_identify_and_calibrate_on_an_external_cluster_equal_the_local_run(built_examples, tmp_path, cluster,
                                                                          monkeypatch):
    from orchestrator.cli import main
    from orchestrator.dataset import read_dataset
    from orchestrator.experiments.identify import identify
    from orchestrator.master import SystemSimulator

    address, workers, cache = cluster
    system = tmp_path / "hmbtr"
    shutil.copytree(built_examples / "hmbtr", system)
    exp = _experiment(tmp_path)
    # Ideal converters: the 16-bit ADC's quantization noise is larger than the response at some of these
    # points with a 0.05 V excitation, and this test is about the cluster, not the converters.
    ideal = (("controller.quantization", False),)
    local, _ = identify(exp, SystemSimulator(str(system), algorithm="gauss_seidel", overrides=ideal),
                        tmp_path / "local", scheduler=None, n_workers=2, progress=False)

    # A relative path, as a user types it: only the client's working directory resolves it.
    monkeypatch.chdir(tmp_path)
    sim = SystemSimulator("hmbtr", algorithm="gauss_seidel", overrides=ideal)
    out: dict = {}

    def remote():
        try:
            out["result"] = identify(exp, sim, tmp_path / "remote", scheduler=address, progress=False)[0]
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test thread
            out["error"] = exc

    thread = threading.Thread(target=remote)
    thread.start()
    # Kill one worker once the sweep is under way (the bundle is unpacked when the first task starts).
    _wait(lambda: cache.exists() and any(p.name != "tmp" for p in cache.iterdir()) or not thread.is_alive(), 120,
          "the first task on a worker")
    time.sleep(1.0)
    workers[0].kill()
    thread.join(timeout=600)
    assert not thread.is_alive(), "identify through the external scheduler did not finish"
    if "error" in out:
        raise out["error"]
    remote_est = out["result"]
    assert workers[0].poll() is not None
    np.testing.assert_allclose(remote_est.H, local.H, rtol=1e-12, atol=0)
    np.testing.assert_array_equal(remote_est.frequency_hz, local.frequency_hz)
    assert read_dataset(tmp_path / "remote").complete
    # Each bundle was unpacked once on the worker machine, under its digest.
    unpacked = [p for p in cache.iterdir() if (p / ".complete").exists()]
    assert len(unpacked) == 1 and len(unpacked[0].name) == 64

    # Calibration's candidate fits through the same (now one-worker) cluster give the serial result.
    def calibrate(scheduler, name):
        code = main(["calibrate", "hmbtr", "--data", str(tmp_path / "local"), "--out", str(tmp_path / name),
                     "--scheduler", scheduler, "--max-effects", "1", "--json"])
        assert code == 0
        return json.loads((tmp_path / name / "calibration.json").read_text())

    serial, remote_cal = calibrate("serial", "cal_serial"), calibrate(address, "cal_remote")
    assert remote_cal["effects"] == serial["effects"]
    assert remote_cal["error_after"] == pytest.approx(serial["error_after"], rel=1e-9)


def test_a_scheduler_that_does_not_answer_is_a_one_line_error_within_the_timeout():
    start = time.monotonic()
    with pytest.raises(RotorcosimError, match=r"tcp://127\.0\.0\.1:9: no answer within 2 s"):
        map_points(abs, [1, 2], scheduler="tcp://127.0.0.1:9", connect_timeout=2.0, progress=False)
    assert time.monotonic() - start < 15.0


def test_a_worker_with_another_version_is_refused_naming_both():
    from orchestrator import __version__

    with pytest.raises(RotorcosimError, match=rf"worker runs rotorcosim {__version__}, the client 0\.0\.0-other"):
        install(WorkerPayload("0.0.0-other"))


def test_bundle_is_content_addressed_and_resolves_paths_into_the_worker_copy(tmp_path, monkeypatch):
    folder = tmp_path / "system"
    (folder / "resources").mkdir(parents=True)
    (folder / "SystemStructure.ssd").write_text("<ssd/>")
    (folder / "resources" / "a.fmu").write_bytes(b"\x00fmu")
    (folder / "__pycache__").mkdir()
    (folder / "__pycache__" / "x.pyc").write_bytes(b"junk")
    one, two = FolderBundle.from_folder(folder), FolderBundle.from_folder(folder)
    assert one.digest == two.digest  # deterministic archive
    monkeypatch.setenv("ROTORCOSIM_BUNDLE_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(bundle_mod, "_INSTALLED", {})
    from orchestrator import __version__

    assert resolve(folder / "resources" / "a.fmu") == str(folder / "resources" / "a.fmu")
    install(WorkerPayload(__version__, (one,)))
    local = Path(resolve(folder / "resources" / "a.fmu"))
    assert local.parent.parent == tmp_path / "cache" / one.digest
    assert local.read_bytes() == b"\x00fmu"
    assert not (local.parent.parent / "__pycache__").exists()
    assert resolve(tmp_path / "elsewhere.txt") == str(tmp_path / "elsewhere.txt")
    (folder / "SystemStructure.ssd").write_text("<ssd changed/>")
    assert FolderBundle.from_folder(folder).digest != one.digest

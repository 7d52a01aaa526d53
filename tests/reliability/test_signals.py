"""SIGINT / SIGTERM / SIGKILL sent to a running ``rotorcosim run``: partial CSV of whole rows, marked incomplete.

The run is long (stop time 1e4 s = 1e6 steps of the hostile system's healthy ramp); the signal is sent once
rows have reached the file. Every row in the CSV must be a finished communication point: times 0.01 n
without a gap, ``y_ramp`` equal to time, and as many rows as the side-car says.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from _hostile import ROOT, record_case

from orchestrator.results import read_csv, read_status


def _start(system, out, *extra, env=None):
    return subprocess.Popen(
        [sys.executable, "-m", "orchestrator", "run", str(system), "--out", str(out), *map(str, extra)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )


def _wait_for_rows(out, proc, rows=20, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if out.exists() and out.read_text().count("\n") > rows:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError("no rows reached the file")


def _check_whole_rows(out, reason):
    result = read_csv(out)
    n = len(result.time)
    assert n > 0
    np.testing.assert_allclose(result.time, 0.01 * np.arange(n), rtol=0, atol=1e-9)
    np.testing.assert_allclose(result["y_ramp"], result.time, rtol=0, atol=1e-9)
    status = read_status(out)
    assert status["complete"] is False
    assert status["reason"] == reason
    if reason != "running":
        assert status["rows"] == n
        assert status["last_time_s"] == pytest.approx(result.time[-1], abs=1e-12)
    return n


CASES = {
    # name: (signal, --isolate?, hostile mode: 0 healthy, 3 hangs from t = 0.5 s, exit code)
    "SIGTERM-in-process": (signal.SIGTERM, False, 0, 143),
    "SIGINT-in-process": (signal.SIGINT, False, 0, 130),
    "SIGTERM-isolated": (signal.SIGTERM, True, 0, 143),
    "SIGINT-isolated": (signal.SIGINT, True, 0, 130),
    "SIGTERM-during-hang-in-process": (signal.SIGTERM, False, 3, 143),
    "SIGTERM-during-hang-isolated": (signal.SIGTERM, True, 3, 143),
}


@pytest.mark.parametrize("case", list(CASES))
def test_signal_ends_run_cleanly(case, hostile_system, tmp_path):
    sig, isolated, mode, code = CASES[case]
    out = tmp_path / "run.csv"
    extra = ["--stop-time", "10000", "--param", f"hostile.mode={mode}"] + (["--isolate"] if isolated else [])
    marker = tmp_path / "hanging"
    proc = _start(hostile_system, out, *extra, env={**os.environ, "HOSTILE_HANG_MARKER": str(marker)})
    if mode == 3:
        # The hang comes 51 rows in, maybe before the first flush (0.5 s of wall time): wait for the FMU.
        deadline = time.monotonic() + 60
        while not marker.exists() and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)
        time.sleep(0.3)
    else:
        _wait_for_rows(out, proc, rows=20)
    os.kill(proc.pid, sig)
    _, err = proc.communicate(timeout=60)
    err = err.strip()
    assert proc.returncode == code, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    name = signal.Signals(sig).name
    assert f"interrupted by {name}" in err and f"are in {out} (marked incomplete)" in err
    n = _check_whole_rows(out, f"interrupted by {name}")
    if mode == 3:
        assert n == 51  # every step finished before the hang, none after
    record_case("signal", case, clear_error=True, isolated=isolated, rows_kept=True, message=err)


def test_sigkill_leaves_whole_rows_and_an_incomplete_marker(hostile_system, tmp_path):
    """Nothing can handle SIGKILL: the CSV still parses as whole rows, and the marker says 'running'."""
    out = tmp_path / "run.csv"
    proc = _start(hostile_system, out, "--stop-time", "10000")
    _wait_for_rows(out, proc, rows=20)
    proc.kill()
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    _check_whole_rows(out, "running")
    record_case("signal", "SIGKILL-in-process", clear_error=True, rows_kept=True, message="(no process left)")

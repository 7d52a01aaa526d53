"""The command line's own streams: a closed stdout pipe (``rotorcosim ... | head``) and the progress bar of an
isolated run (the child reports its rows; the watching process draws the bar)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

from _hostile import ROOT, cli, record_case

from orchestrator.cli import EXIT_BROKEN_PIPE


def test_closed_stdout_pipe_exits_quietly():
    """stdout is a pipe whose reader is already gone (as after ``| head -1``): the first write fails with
    EPIPE; the command must end with 141 and say nothing on stderr (no BrokenPipeError traceback, no
    'Exception ignored' from the interpreter's final flush)."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # the reader went away before the command wrote anything
    try:
        proc = subprocess.run([sys.executable, "-m", "orchestrator", "cache", "--json"], stdout=write_end,
                              stderr=subprocess.PIPE, text=True, timeout=120, cwd=ROOT)
    finally:
        os.close(write_end)
    assert proc.returncode == EXIT_BROKEN_PIPE == 141, proc.stderr
    assert proc.stderr == ""
    record_case("other command option", "stdout pipe closed by its reader (| head)", clear_error=True,
                message=f"(exit {proc.returncode}, nothing on stderr)")


def test_progress_bar_with_isolate(hostile_system, tmp_path):
    """--progress with --isolate draws the bar in the watching process: it ends at 100/100 steps (1 s at
    0.01 s) and the run's rows are all there."""
    out = tmp_path / "run.csv"
    proc = cli("run", hostile_system, "--isolate", "--progress", "--out", out, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    counts = [(int(a), int(b)) for a, b in re.findall(r"(\d+)/(\d+) \[", proc.stderr)]
    assert counts and counts[-1] == (100, 100), proc.stderr
    assert len(out.read_text().splitlines()) == 1 + 101  # header + t = 0 .. 1 s

"""FMUs that segfault, exit, hang, return NaN, discard or raise: one clear line, and nothing finished lost.

Every case runs the real command line (``python -m orchestrator run``) in a child process, as a user would.
The hostile instance fails in its step from t = 0.5 s (step 0.01 s), so the finished communication points
are t = 0, 0.01, ..., 0.5: exactly 51 rows, whose ``y_ramp`` column must equal time (the ramp's output).
"""

from __future__ import annotations

import numpy as np
import pytest
from _hostile import cli, record_case

from orchestrator.results import read_csv, read_status

ROWS_BEFORE_FAILURE = 51  # t = 0 .. 0.5 s in steps of 0.01 s


def _check_partial(out, message):
    result = read_csv(out)
    assert len(result.time) == ROWS_BEFORE_FAILURE
    np.testing.assert_allclose(result.time, 0.01 * np.arange(ROWS_BEFORE_FAILURE), rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["y_ramp"], result.time, rtol=0, atol=1e-12)
    status = read_status(out)
    assert status["complete"] is False
    assert status["rows"] == ROWS_BEFORE_FAILURE
    assert status["last_time_s"] == pytest.approx(0.5, abs=1e-12)
    assert status["reason"] and status["reason"] in message
    return result


def _one_line(proc) -> str:
    err = proc.stderr.strip()
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    return err


#: mode -> (isolated?, words the error must contain, exit code)
CASES = {
    "segfault-isolated": (1, True, ("'hostile'", "fmi2DoStep", "t=0.5 s", "SIGSEGV"), 2),
    "exit-isolated": (2, True, ("'hostile'", "fmi2DoStep", "t=0.5 s", "exited with status 3"), 2),
    "hang-isolated": (3, True, ("'hostile'", "fmi2DoStep", "t=0.5 s", "did not return within 2 s"), 2),
    "discard-isolated": (5, True, ("'hostile'", "fmi2Discard", "t=0.5 s", "--allow-early-stop"), 3),
    "nan-in-process": (4, False, ("'hostile'", "connector 'y' is nan", "t=0.51 s"), 2),
    "discard-in-process": (5, False, ("'hostile'", "fmi2Discard", "t=0.5 s"), 3),
    "raise-in-process": (6, False, ("'hostile'", "fmi2DoStep", "t=0.5 s", "deliberate failure"), 2),
}


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_fmu(case, hostile_system, tmp_path):
    mode, isolated, words, code = CASES[case]
    out = tmp_path / "run.csv"
    args = ["run", hostile_system, "--param", f"hostile.mode={mode}", "--out", out]
    if isolated:
        args += ["--isolate", "--step-timeout", "2"]
    proc = cli(*args, timeout=90)
    err = _one_line(proc)
    assert proc.returncode == code, err
    for word in words:
        assert word in err
    assert "'ramp'" not in err  # the other instance of the same FMU is not blamed
    assert f"results up to t=0.5 s are in {out}" in err
    _check_partial(out, err)
    record_case("hostile FMU", case, clear_error=True, isolated=isolated, rows_kept=True, message=err)


def test_discard_allowed_exits_zero(hostile_system, tmp_path):
    out = tmp_path / "run.csv"
    proc = cli("run", hostile_system, "--param", "hostile.mode=5", "--out", out, "--allow-early-stop",
               "--json")
    assert proc.returncode == 0, proc.stderr
    assert "fmi2Discard" in proc.stdout
    _check_partial(out, read_status(out)["reason"])
    record_case("hostile FMU", "discard-allowed", clear_error=True, rows_kept=True)


def test_isolated_run_matches_in_process(hostile_system, tmp_path):
    """A healthy run gives the same CSV bit for bit isolated or not, and is marked complete."""
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert cli("run", hostile_system, "--out", a).returncode == 0
    proc = cli("run", hostile_system, "--out", b, "--isolate")
    assert proc.returncode == 0, proc.stderr
    assert a.read_bytes() == b.read_bytes()
    assert len(read_csv(b).time) == 101
    assert read_status(b)["complete"] is True and read_status(b)["reason"] is None


def test_crumb_names_each_component(hostile_fmu, tmp_path):
    """The breadcrumb decoding names the component at each position of the plan, and each call."""
    from orchestrator.isolation import describe_crumb

    order = ("ramp", "hostile")
    assert describe_crumb([3, 4, 0.25, 0], order) == "component 'hostile': fmi2DoStep at t=0.25 s"
    assert describe_crumb([3, 2, 0.25, 0], order) == "component 'ramp': fmi2Get* (its outputs) at t=0.25 s"
    assert describe_crumb([-1, -2 - 64 * 1 - 6, float("nan"), 0], order) == (
        "component 'hostile': fmi2EnterInitializationMode"
    )
    assert "loading the system" in describe_crumb([-1, -1, float("nan"), 0], order)

"""Settle periods of a multisine from the loop's poles (orchestrator/experiments/settling.settle_periods).

Checked against a brute-force simulation (scipy.signal.dlsim) of the run from rest: after the settle periods
the rule finds, the H1 of the analysed periods is within the requested fraction of python-control's FRF at
every excited bin and the run is periodic; one period fewer leaves an error or change above it (the search
is exact in whole periods). And the runner: the periods used per input in ``settling``, the refusal of a
fixed rule that does not settle recorded there, and identify's settling.csv.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import signal

from orchestrator.experiments import DiscreteLtiSimulator, ExperimentIncomplete, multisine, parse_experiment
from orchestrator.experiments.identify import identify
from orchestrator.experiments.runner import run_experiment
from orchestrator.experiments.settling import settle_periods, transient_model

H = 1e-4
PERIODS = 4


def _resonator(f_hz: float, zeta: float) -> control.StateSpace:
    w = 2 * np.pi * f_hz
    G = control.ss([[0.0, 1.0], [-w * w, -2 * zeta * w]], [[0.0], [w * w]], [[1.0, 0.0]], [[0.0]])
    return control.c2d(G, H, method="zoh")


def _experiment(settle: str = "auto", settle_periods: int = 0, tolerance: float = 0.008):
    # 20 Hz resolution: a 0.05 s period against the 0.53 s time constant of the 100 Hz, zeta 0.003 mode.
    return parse_experiment(f"""
[experiment]
kind = "multisine"
inputs = ["e"]
outputs = ["y"]
amplitude = 1.0
step_size = {H}

[multisine]
f_min_hz = 20.0
f_max_hz = 1000.0
frequency_resolution_hz = 20.0
settle_periods = {settle_periods}
periods = {PERIODS}
settle_tolerance = {tolerance}
settle = "{settle}"
""")


def _errors(sys, u, bins, P):
    """Brute force: simulate P + PERIODS periods from rest; (worst bin error of H1, period change)."""
    N = u.size
    _, y, _ = signal.dlsim((sys.A, sys.B, sys.C, sys.D, H), np.tile(u, P + PERIODS))
    Y = np.fft.fft(y[P * N:, 0].reshape(PERIODS, N), axis=1)[:, bins]
    U = np.fft.fft(u)[bins]
    exact = np.asarray(control.frequency_response(sys, 2 * np.pi * bins / (N * H)).complex).reshape(-1)
    bin_error = np.max(np.abs(Y.mean(axis=0) / U - exact) / np.abs(exact))
    change = np.linalg.norm(Y[-1] - Y[0]) / np.linalg.norm(exact * U)
    return bin_error, change


def test_the_settle_periods_found_leave_the_h1_within_the_fraction_and_no_fewer_do():
    sys = _resonator(100.0, 0.003)
    exp = _experiment()
    u, bins = multisine.one_period(exp, 0, H), multisine.lines(exp, H)
    frac = 0.002
    m = transient_model(sys.A, sys.B, sys.C, sys.D, 0, [0])
    P = settle_periods(m, u, bins, periods=PERIODS, fraction=frac, max_periods=1000)
    # The transient rings the mode at its own time constant tau = 0.53 s: a few tau of 0.05 s periods.
    tau = 1 / (0.003 * 2 * np.pi * 100.0)
    assert 2 * tau < P * 0.05 < 12 * tau
    bin_error, change = _errors(sys, u, bins, P)
    assert bin_error <= frac * 1.001 and change <= frac * 1.001
    fewer_error, fewer_change = _errors(sys, u, bins, P - 1)
    assert max(fewer_error, fewer_change) > frac


def test_an_unstable_loop_has_no_settle_periods():
    m = transient_model([[1.001]], [[1.0]], [[1.0]], [[0.0]], 0, [0])
    exp = _experiment()
    assert settle_periods(m, multisine.one_period(exp, 0, H), multisine.lines(exp, H), periods=PERIODS,
                          fraction=0.01, max_periods=100) is None


def test_runner_reports_the_settle_periods_and_a_fixed_rule_that_does_not_settle(tmp_path):
    sys = _resonator(100.0, 0.003)
    sim = DiscreteLtiSimulator.from_lti(sys, ["e"], ["y"])
    exp = _experiment("auto")
    est, _ = identify(exp, sim, tmp_path / "ds", scheduler="serial", progress=False)
    (row,) = est.settling
    m = transient_model(sys.A, sys.B, sys.C, sys.D, 0, [0])
    P = settle_periods(m, multisine.one_period(exp, 0, H), multisine.lines(exp, H), periods=PERIODS,
                       fraction=0.008 / 4, max_periods=10**4)
    assert row["settle_s"] == pytest.approx(P * 0.05, rel=1e-9) and row["settled"]
    ref = np.asarray(control.frequency_response(sys, 2 * np.pi * est.frequency_hz).complex).reshape(-1)
    assert np.max(np.abs(est.H[:, 0, 0] / ref - 1)) < 0.002 * 1.001
    csv = (tmp_path / "ds" / "settling.csv").read_text().splitlines()
    assert csv[0] == "input,frequency_hz,settle_s,extensions,settled,last_change"
    assert csv[1].startswith("e,,") and ",true," in csv[1]
    # No settle periods, fixed: the onset still rings the mode through the analysed periods.
    with pytest.raises(ExperimentIncomplete, match="not periodic") as info:
        run_experiment(_experiment("fixed"), sim, scheduler="serial", progress=False)
    (row,) = info.value.partial.settling
    assert row["settle_s"] == 0.0 and not row["settled"] and row["last_change"] > 0.008

"""Settle times of a stepped sine from the loop's poles (orchestrator/experiments/settling.py).

Checked against: the closed form of a first-order loop; a brute-force simulation of the windowed harmonic
fit (the settle length found must leave a change below the requested fraction); the physics that a lightly
damped pole sets a long settle time next to its frequency only; the exact binary powers of ``A`` (the
modal form must give the same lengths, delay lines included); and the runner's adaptive extension.
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy import signal

from orchestrator.experiments import DiscreteLtiSimulator, parse_experiment
from orchestrator.experiments.runner import run_experiment
from orchestrator.experiments.settling import settle_samples, transient_model
from orchestrator.frf import harmonic_fit

H = 1e-4


def _resonator(f_hz: float, zeta: float) -> control.StateSpace:
    w = 2 * np.pi * f_hz
    G = control.ss([[0.0, 1.0], [-w * w, -2 * zeta * w]], [[0.0], [w * w]], [[1.0, 0.0]], [[0.0]])
    return control.c2d(G, H, method="zoh")


def _model(sys):
    return transient_model(sys.A, sys.B, sys.C, sys.D, 0, [0])


def test_first_order_loop_matches_its_closed_form():
    # x' = a x + b u: every quantity of the rule is a scalar, so the settle length has a closed form.
    a, b, f, W, frac = 0.999, 0.5, 40.0, 250, 0.005
    m = transient_model([[a]], [[b]], [[1.0]], [[0.0]], 0, [0])
    S = settle_samples(m, f, H, window=W, fraction=frac, max_samples=10**7)
    w = 2 * np.pi * f * H
    X = b / (np.exp(1j * w) - a)
    z = -X.imag / (1 - a * np.exp(-1j * w))
    p = z * (1 - a**W * np.exp(-1j * w * W))
    q2 = np.exp(-1j * w * W) * a**W * p
    rest = max(a ** (W + j * (W // 8)) * abs(X.imag) for j in range(8)) * W / 2
    worst = max(abs(q2), abs(q2 - p), rest)
    expected = math.ceil(math.log(frac * abs(X) * W / 2 / worst) / math.log(a))
    assert expected <= S <= expected * 1.016 + 1  # the search stops within 1.5 %


@pytest.mark.parametrize("f_hz", [20.0, 90.0, 100.0, 400.0])
def test_the_settle_length_found_leaves_a_harmonic_change_below_the_fraction(f_hz):
    sys = _resonator(100.0, 0.005)
    W = max(round(10 / (f_hz * H)), 4)
    frac = 0.002
    S = settle_samples(_model(sys), f_hz, H, window=W, fraction=frac, max_samples=10**6)
    n = S + 2 * W
    k = np.arange(n)
    _, y, _ = signal.dlsim((sys.A, sys.B, sys.C, sys.D, H), np.sin(2 * np.pi * f_hz * H * k))
    y = y[:, 0]
    Y1, _ = harmonic_fit(y[S:S + W, None], f_hz, H, start_index=S, trend=True)
    Y2, _ = harmonic_fit(y[S + W:, None], f_hz, H, start_index=S + W, trend=True)
    Y_ss = complex(np.asarray(control.frequency_response(sys, 2 * np.pi * f_hz).complex).reshape(-1)[0])
    Y_ss *= -1j  # sin(wt) = Re(-j e^{jwt})
    assert abs(Y2[0] - Y1[0]) <= frac * abs(Y_ss)
    assert abs(Y2[0] - Y_ss) <= 1.05 * frac * abs(Y_ss)  # 5 %: W is rounded to whole samples
    # And the bound is not absurdly long: a settle of a quarter of it shows a larger change near the mode.
    if abs(f_hz - 100.0) < 15:
        s = S // 4
        Z1, _ = harmonic_fit(y[s:s + W, None], f_hz, H, start_index=s, trend=True)
        Z2, _ = harmonic_fit(y[s + W:s + 2 * W, None], f_hz, H, start_index=s + W, trend=True)
        assert abs(Z2[0] - Z1[0]) > frac * abs(Y2[0])


def test_the_settle_time_follows_the_time_constant_of_the_lightly_damped_pole():
    def seconds(zeta, f=99.0):
        W = max(round(10 / (f * H)), 4)
        return settle_samples(_model(_resonator(100.0, zeta)), f, H, window=W, fraction=0.0025,
                              max_samples=10**7) * H

    # tau = 1 / (zeta w): halving the damping doubles the settle time (the log of the excitation level
    # changes a little with zeta, hence the 20 %).
    assert seconds(0.002) / seconds(0.004) == pytest.approx(2.0, rel=0.2)
    tau = 1 / (0.002 * 2 * np.pi * 100.0)
    assert 3 * tau < seconds(0.002) < 12 * tau


def test_an_unstable_loop_has_no_settle_time():
    A = np.array([[1.001]])
    m = transient_model(A, [[1.0]], [[1.0]], [[0.0]], 0, [0])
    assert settle_samples(m, 10.0, H, window=1000, fraction=0.01, max_samples=10**5) is None


def _experiment(settle: str, settle_s: float, max_extensions: int = 2):
    return parse_experiment(f"""
[experiment]
kind = "stepped_sine"
inputs = ["e"]
outputs = ["y"]
amplitude = 1.0
step_size = {H}

[stepped_sine]
frequencies_hz = [30.0, 99.5, 400.0]
settle_cycles = 0
settle_s = {settle_s}
measure_cycles = 10
settle_tolerance = 0.01
settle = "{settle}"
max_extensions = {max_extensions}
""")


def test_runner_uses_the_poles_and_reports_the_settle_time_per_point():
    sys = _resonator(100.0, 0.003)
    sim = DiscreteLtiSimulator.from_lti(sys, ["e"], ["y"])
    est = run_experiment(_experiment("auto", 0.0), sim, scheduler="serial", progress=False)
    ref = np.asarray(control.frequency_response(sys, 2 * np.pi * est.frequency_hz).complex).reshape(-1)
    np.testing.assert_allclose(est.H[:, 0, 0], ref, rtol=0.01)
    assert all(r["settled"] and r["extensions"] == 0 for r in est.settling)
    # The onset of the sine rings the lightly damped mode (tau = 0.53 s) at every frequency (above the
    # mode the ringing is large against the steady response), so every point needs several tau.
    tau = 1 / (0.003 * 2 * np.pi * 100.0)
    assert all(3 * tau < r["settle_s"] < 12 * tau for r in est.settling)
    # The fixed rule with no settle time fails next to the mode: the point is dropped, the reason kept.
    with pytest.raises(Exception, match="not settled|drifts"):
        run_experiment(_experiment("fixed", 0.0), sim, scheduler="serial", progress=False)


def test_a_failed_settle_check_is_extended_and_recorded(monkeypatch):
    sys = _resonator(100.0, 0.003)
    sim = DiscreteLtiSimulator.from_lti(sys, ["e"], ["y"])
    # Hide the model: the auto rule then starts from settle_s only and must extend where that is too short.
    monkeypatch.delattr(DiscreteLtiSimulator, "linear_loop")
    est = run_experiment(_experiment("auto", 0.05, max_extensions=6), sim, scheduler="serial", progress=False)
    by_f = {r["frequency_hz"]: r for r in est.settling}
    assert by_f[99.5]["extensions"] >= 1 and by_f[99.5]["settled"]
    assert by_f[99.5]["settle_s"] == pytest.approx(0.05 * 2 ** by_f[99.5]["extensions"], rel=1e-6)
    k = list(est.frequency_hz).index(99.5)
    ref = complex(np.asarray(control.frequency_response(sys, 2 * np.pi * 99.5).complex).reshape(-1)[0])
    assert abs(est.H[k, 0, 0] / ref - 1) < 0.02
    # Without the poles, the settle check alone can be fooled far from the mode: its slow ringing leaks
    # into both windows alike. That is why the auto rule starts from the poles.


def test_delay_lines_of_a_sampled_loop_do_not_break_the_rule():
    # Three samples of input delay: a Jordan block at z = 0, which has no eigenvector basis.
    sys = _resonator(100.0, 0.005)
    delay = control.ss(np.eye(3, k=-1), [[1.0], [0.0], [0.0]], [[0.0, 0.0, 1.0]],
                       [[0.0]], H)
    delayed = sys * delay
    m = transient_model(delayed.A, delayed.B, delayed.C, delayed.D, 0, [0])
    W = max(round(10 / (90.0 * H)), 4)
    a = settle_samples(_model(sys), 90.0, H, window=W, fraction=0.002, max_samples=10**6)
    b = settle_samples(m, 90.0, H, window=W, fraction=0.002, max_samples=10**6)
    assert abs(a - b) <= 0.03 * a  # the delay only shifts the onset by 3 samples (search to 1.5 %)


def test_the_modal_form_gives_the_settle_lengths_of_exact_binary_powers():
    # The delayed resonator: a Jordan block at z = 0 (no eigenvector basis) beside the lightly damped mode.
    # The modal form must handle it (the fast part is gone after s0 samples) and agree with the exact
    # binary powers of A to the sample.
    from dataclasses import replace

    sys = _resonator(100.0, 0.005) * control.ss(np.eye(3, k=-1), [[1.0], [0.0], [0.0]], [[0.0, 0.0, 1.0]],
                                                 [[0.0]], H)
    m = transient_model(sys.A, sys.B, sys.C, sys.D, 0, [0])
    assert m.loop.s0 is not None and m.loop.s0 >= 4 and m.loop.n_slow == 2
    exact = replace(m, loop=replace(m.loop, s0=None, lam=None, ZV=None, M0=None, powers=[m.loop.Ab]))
    for f in (20.0, 90.0, 100.0, 400.0):
        W = max(round(10 / (f * H)), 4)
        kw = dict(window=W, fraction=0.002, max_samples=10**6)
        assert settle_samples(m, f, H, **kw) == settle_samples(exact, f, H, **kw)

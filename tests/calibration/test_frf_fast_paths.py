"""The two fast paths calibration stands on, against their references.

- The loop's FRF through :class:`orchestrator.linear_system.Resolvent` (sorted Schur form, the zero block of
  the controller's delay and hold registers decoupled and summed as a finite series) against the direct
  LAPACK solve: on examples/hmbtr at h = Ts/4 (4-periodic, against the 244-state time-invariant average),
  at h = Ts (time-invariant, delay registers in ``A`` itself) and on a matrix with a defective non-zero
  eigenvalue (the fallback).
- The fundamental-harmonic H1 estimate of a periodic loop
  (:func:`orchestrator.calibration.harmonic_h1.harmonic_h1`): equal to the ordinary H1
  (:func:`orchestrator.frf.h1_estimate`, scipy.signal) for a time-invariant loop (no smoothing of the
  coherence's noise term), and, on a hand-made
  2-periodic system (a first-order plant read through a sample-and-hold at every second step), close to
  the exact fundamental harmonic where the ordinary H1 is far off.
"""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.calibration.harmonic_h1 import harmonic_h1, segment_length
from orchestrator.frf import h1_estimate
from orchestrator.linear_providers import loop_from_system
from orchestrator.linear_system import PeriodicSystem, _frf_matrices, direct_frf, frequency_response
from orchestrator.master import load_system

FREQ = np.geomspace(5.0, 9000.0, 60)


def _rel_err(H, ref):
    """Largest error per channel relative to that channel's largest value (channels that are zero skipped)."""
    scale = np.abs(ref).max(axis=0)
    used = scale > 0
    return float(np.max(np.abs(H - ref).max(axis=0)[used] / scale[used]))


@pytest.fixture(scope="module")
def hmbtr_loops(built_examples):
    system = load_system(built_examples / "hmbtr")
    try:
        h = system.structure.step_size
        fast = loop_from_system(system, step_size=h, algorithm="gauss_seidel")
        lti = loop_from_system(system, step_size=2e-4, algorithm="gauss_seidel")
    finally:
        system.close()
    return fast, lti


def test_periodic_loop_frf_equals_direct_solve_of_its_average(hmbtr_loops):
    psys = hmbtr_loops[0].periodic_system()
    assert psys.period == 4
    lam = np.linalg.eigvals(psys.monodromy())
    assert np.count_nonzero(np.abs(lam) < 1e-12) >= 20  # the defective zero block this path exists for
    avg = psys.averaged()
    ref = direct_frf(avg.A, avg.B, avg.C, avg.D, np.exp(2j * np.pi * FREQ * psys.dt))
    assert _rel_err(psys.frequency_response(FREQ), ref) < 1e-10
    assert _rel_err(psys.frequency_response(FREQ, direct=True), ref) < 1e-10


def test_time_invariant_loop_with_delay_registers_equals_direct_solve(hmbtr_loops):
    ss = hmbtr_loops[1].state_space()
    assert ss.A.shape[0] > 0 and np.count_nonzero(np.abs(np.linalg.eigvals(ss.A)) < 1e-12) >= 4
    ref = direct_frf(ss.A, ss.B, ss.C, ss.D, np.exp(2j * np.pi * FREQ[FREQ < 2400] * ss.dt))
    assert _rel_err(frequency_response(ss, FREQ[FREQ < 2400]), ref) < 1e-10


def test_defective_nonzero_eigenvalue_is_still_exact():
    # A Jordan block at 0.5 (no eigenvector basis) next to a zero chain and a simple pole.
    A = np.zeros((6, 6))
    A[0, 0] = A[1, 1] = 0.5
    A[0, 1] = 1.0
    A[2, 3] = A[3, 4] = 1.0
    A[5, 5] = -0.3
    rng = np.random.default_rng(0)
    T = rng.normal(size=(6, 6)) + 3 * np.eye(6)
    A = T @ A @ np.linalg.inv(T)
    B, C, D = rng.normal(size=(6, 2)), rng.normal(size=(3, 6)), rng.normal(size=(3, 2))
    z = np.exp(1j * np.linspace(0.01, 3.1, 40))
    assert _rel_err(_frf_matrices(A, B, C, D, z), direct_frf(A, B, C, D, z)) < 1e-10


def test_harmonic_h1_of_a_time_invariant_loop_is_the_ordinary_h1():
    rng = np.random.default_rng(1)
    u = rng.normal(size=2 ** 13)
    y = np.convolve(u, [0.5, 0.3, -0.2])[: len(u)] + 0.1 * rng.normal(size=len(u))
    f_ref, H_ref, g_ref = h1_estimate(u, y, fs=1000.0, nperseg=1024)
    f, H, g = harmonic_h1(u, y, fs=1000.0, nperseg=1024, period=1, smoothing=0)
    inner = slice(1, 512)  # harmonic_h1 returns the lines strictly between 0 and Nyquist
    np.testing.assert_allclose(f, f_ref[inner], rtol=1e-12)
    np.testing.assert_allclose(H, H_ref[inner], rtol=1e-10)
    np.testing.assert_allclose(g, g_ref[inner], rtol=1e-10, atol=1e-12)


def _sample_and_hold_plant(N=2, a=0.9):
    """``x_{n+1} = a x_n + (1 - a) v_n`` with ``v`` the input sampled at phase 0 and held for N steps; the
    output is ``x``. States ``[x, held v]``; N-periodic."""
    phases = []
    for j in range(N):
        if j == 0:  # sample: v_n = e_n, held in state 2 for the next phases
            A = np.array([[a, 0.0], [0.0, 0.0]])
            B = np.array([[1 - a], [1.0]])
        else:
            A = np.array([[a, 1 - a], [0.0, 1.0]])
            B = np.zeros((2, 1))
        phases.append((A, B, np.array([[1.0, 0.0]]), np.zeros((1, 1))))
    return PeriodicSystem(tuple(phases), 1e-3, ("e",), ("x",))


def test_harmonic_h1_recovers_the_fundamental_of_a_periodic_loop():
    psys = _sample_and_hold_plant()
    rng = np.random.default_rng(2)
    u = rng.normal(size=2 ** 15)
    y = psys.simulate(u[None, :])[0]
    nper = segment_length(len(u), 8, 2)
    f, H, g = harmonic_h1(u, y, fs=1000.0, nperseg=nper, period=2)
    exact = psys.frequency_response(f, direct=True)[:, 0, 0]
    _, H_ord, g_ord = h1_estimate(u, y, fs=1000.0, nperseg=nper)
    band = f < 200.0  # below the hold's folding, where the plant passes most of its response
    err = np.abs(H[band] / exact[band] - 1.0)
    err_ord = np.abs(H_ord[1: nper // 2][band] / exact[band] - 1.0)
    assert np.median(err) < 2e-3          # noise-free: only the window's leakage remains
    assert np.median(err_ord) > 10 * np.median(err)  # the folded response is "noise" to the ordinary H1
    assert np.median(g[band]) > 0.999 and np.median(g_ord[1: nper // 2][band]) < 0.99


def test_periodic_input_is_taken_over_whole_periods_exactly():
    """A multisine repeating every P samples (as `identify --time-series` records it): in steady state the
    DFT over whole periods gives the fundamental exactly on the excited lines below the folding frequency."""
    from orchestrator.calibration.harmonic_h1 import input_period, periodic_h1

    psys = _sample_and_hold_plant(a=0.5)  # fast plant: settled within the first period
    P, fs = 200, 1000.0
    rng = np.random.default_rng(3)
    n = np.arange(12 * P)
    lines = np.arange(2, 40, 3)  # below fs / (2 N) = 250 Hz: their folded partners carry no input
    u = sum(np.cos(2 * np.pi * k * n / P + rng.uniform(0, 2 * np.pi)) for k in lines)
    y = psys.simulate(u[None, :])[0]
    assert input_period(u, 2) == P and input_period(rng.normal(size=len(u)), 2) is None
    f, H, g, K = periodic_h1(u, y, fs=fs, input_period=P, period=2)
    np.testing.assert_allclose(f, lines * fs / P)
    assert K == 9
    exact = psys.frequency_response(f, direct=True)[:, 0, 0]
    assert np.max(np.abs(H / exact - 1.0)) < 1e-10
    assert np.all(g > 1 - 1e-12)

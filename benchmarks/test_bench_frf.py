"""Speed of the analytic loop's FRF, the inner loop of calibration: the deflated resolvent against the direct solve.

The loop is examples/hmbtr (Gauss-Seidel at h = 50 us = Ts/4: 4-periodic, a 61-state monodromy with 32
exactly zero eigenvalues from the controller's delay and hold registers), 90 lines 5-1000 Hz, 2 inputs x 2
outputs, as `rotorcosim calibrate` evaluates it thousands of times. pytest-benchmark times
``PeriodicSystem.frequency_response`` (:class:`orchestrator.linear_system.Resolvent`: sorted Schur form,
the zero block decoupled and summed as a finite series); the peers, timed in the same run: the same lifted
formula with one LAPACK solve of the 61-state resolvent per line (``direct=True``) and the textbook direct
solve of the 244-state time-invariant average. Ratios > 1: the deflated form is faster. Figures are
printed and stored in ``benchmark.extra_info``, not asserted; the values must agree (1e-10).
"""

from __future__ import annotations  # noqa: I001 (orchestrator first: it sets one BLAS thread before numpy starts)

import orchestrator  # noqa: F401
import timeit

import numpy as np
import pytest

from orchestrator.linear_providers import loop_from_system
from orchestrator.linear_system import direct_frf
from orchestrator.master import load_system

FREQ = np.geomspace(5.0, 1000.0, 90)


@pytest.fixture(scope="module")
def loop(hmbtr):
    system = load_system(hmbtr)
    try:
        return loop_from_system(system, step_size=system.structure.step_size, algorithm="gauss_seidel")
    finally:
        system.close()


def _best(fn, repeat=7):
    return min(timeit.repeat(fn, number=1, repeat=repeat))


def test_bench_frf_deflated_resolvent(benchmark, loop):
    psys = loop.periodic_system()
    avg = psys.averaged()
    z = np.exp(2j * np.pi * FREQ * psys.dt)
    H = benchmark(lambda: psys.frequency_response(FREQ))
    H_lifted = psys.frequency_response(FREQ, direct=True)
    H_direct = direct_frf(avg.A, avg.B, avg.C, avg.D, z)
    scale = np.abs(H_direct).max(axis=0)
    used = scale > 0
    assert np.max(np.abs(H - H_direct).max(axis=0)[used] / scale[used]) < 1e-10
    assert np.max(np.abs(H_lifted - H_direct).max(axis=0)[used] / scale[used]) < 1e-10
    t_new = _best(lambda: psys.frequency_response(FREQ))
    t_lifted = _best(lambda: psys.frequency_response(FREQ, direct=True))
    t_direct = _best(lambda: direct_frf(avg.A, avg.B, avg.C, avg.D, z), repeat=3)
    info = {
        "deflated_ms": 1e3 * t_new,
        "direct_lifted_ms": 1e3 * t_lifted,
        "direct_averaged_ms": 1e3 * t_direct,
        "ratio_direct_lifted": t_lifted / t_new,
        "ratio_direct_averaged": t_direct / t_new,
        "monodromy_states": int(psys.phases[0][0].shape[0]),
        "averaged_states": int(avg.A.shape[0]),
    }
    benchmark.extra_info.update(info)
    print(f"\nHMBTR loop FRF, 90 lines: deflated {info['deflated_ms']:.2f} ms, direct on the "
          f"{info['monodromy_states']}-state lifted resolvent {info['direct_lifted_ms']:.2f} ms "
          f"(x{info['ratio_direct_lifted']:.1f}), direct on the {info['averaged_states']}-state average "
          f"{info['direct_averaged_ms']:.1f} ms (x{info['ratio_direct_averaged']:.0f})")

"""Periodic chirp: a swept sine (:func:`scipy.signal.chirp`) of ``sweep_s`` seconds, repeated.

Repeating the sweep makes the excitation periodic, so the H1 estimate on one-period segments is exact at
every bin in the swept band (see :mod:`orchestrator.experiments.periodic`). The amplitude of the
experiment is the peak of the sweep.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

from orchestrator.experiments import periodic

__all__ = [
    "result_frequencies_hz",
    "max_frequency_hz",
    "period_samples",
    "plan",
    "excite",
    "reduce",
    "combine",
]


def max_frequency_hz(exp) -> float:
    """End frequency of the sweep [Hz]."""
    return exp.settings.f_stop_hz


def period_samples(exp, step_size: float) -> int:
    """Samples per sweep, ``round(sweep_s / step_size)``."""
    return max(round(exp.settings.sweep_s / step_size), 4)


def one_period(exp, j: int, step_size: float) -> np.ndarray:
    """One sweep for input ``j``, shape ``(N,)``."""
    s = exp.settings
    N = period_samples(exp, step_size)
    t = np.arange(N) * step_size
    # phi=-90 deg gives a sine: the sweep starts at zero, no step at t = 0.
    return exp.amplitude[j] * signal.chirp(
        t, s.f_start_hz, N * step_size, s.f_stop_hz, method=s.method, phi=-90.0
    )


def _bins(exp, step_size):
    s = exp.settings
    return periodic.band_bins(s.f_start_hz, s.f_stop_hz, period_samples(exp, step_size), step_size)


def plan(exp, step_size: float):
    """One run per input."""
    return periodic.plan(exp, period_samples(exp, step_size))


def excite(exp, run, step_size: float) -> dict[str, np.ndarray]:
    """The sweep repeated over the run."""
    u = one_period(exp, exp.inputs.index(run.input), step_size)
    return {run.input: np.tile(u, (run.n_steps + 1) // u.size)}


def reduce(exp, run, series, step_size: float):
    """H1 at every bin of the swept band."""
    u = one_period(exp, exp.inputs.index(run.input), step_size)
    return periodic.reduce(exp, run, series, u, _bins(exp, step_size), step_size)


def combine(exp, runs, parts, step_size: float):
    """FRF matrix over the swept band."""
    f = _bins(exp, step_size) / (period_samples(exp, step_size) * step_size)
    return periodic.combine(exp, runs, parts, f)


def result_frequencies_hz(exp, step_size: float) -> np.ndarray:
    """Frequencies [Hz] of the bins in the swept band."""
    return _bins(exp, step_size) / (period_samples(exp, step_size) * step_size)

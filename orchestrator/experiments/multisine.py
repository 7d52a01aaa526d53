"""Schroeder-phase periodic multisine on exact frequency bins.

Lines ``i = 1..K`` at bins ``k_i`` of the period ``N`` samples get equal amplitude and Schroeder's phases
``phi_i = -pi i (i - 1) / K`` (low crest factor); the amplitude of the experiment is the RMS of the sum, so
each line has peak ``rms * sqrt(2 / K)``. Analysis: :mod:`orchestrator.experiments.periodic`.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.rotor._threads import single_thread_blas
from orchestrator.experiments import periodic
from orchestrator.experiments.settling import settle_periods, transient_model

__all__ = [
    "result_frequencies_hz",
    "max_frequency_hz",
    "period_samples",
    "lines",
    "plan",
    "excite",
    "reduce",
    "combine",
]


def max_frequency_hz(exp) -> float:
    """Highest excited line [Hz] (upper band edge)."""
    return exp.settings.f_max_hz


def period_samples(exp, step_size: float) -> int:
    """Samples per period, ``round(1 / (frequency_resolution_hz * step_size))``."""
    return max(round(1.0 / (exp.settings.frequency_resolution_hz * step_size)), 4)


def lines(exp, step_size: float) -> np.ndarray:
    """Excited bins ``k`` (frequency ``k / (N step_size)``)."""
    s = exp.settings
    N = period_samples(exp, step_size)
    bins = periodic.band_bins(s.f_min_hz, s.f_max_hz, N, step_size)
    if s.lines is not None and s.lines < bins.size:
        pick = np.geomspace if s.spacing == "log" else np.linspace
        bins = np.unique(np.round(pick(bins[0], bins[-1], s.lines)).astype(int))
    return bins


def one_period(exp, j: int, step_size: float) -> np.ndarray:
    """One period of the multisine for input ``j``, shape ``(N,)``."""
    N = period_samples(exp, step_size)
    bins = lines(exp, step_size)
    K = bins.size
    i = np.arange(1, K + 1)
    phases = -np.pi * i * (i - 1) / K
    peak = exp.amplitude[j] * np.sqrt(2.0 / K)
    spectrum = np.zeros(N // 2 + 1, complex)
    # irfft of (a N / 2) e^{j phi} at bin k is a cos(2 pi k n / N + phi).
    spectrum[bins] = 0.5 * peak * N * np.exp(1j * phases)
    return np.fft.irfft(spectrum, n=N)


def plan(exp, step_size: float, *, loop=None):
    """One run per input.

    ``loop``: the system's discrete linear model at ``step_size`` (``control.StateSpace`` with named inputs
    and outputs) for ``settle = "auto"``: each input's run then settles at least as many periods as the
    loop's poles need (:func:`orchestrator.experiments.settling.settle_periods`, a quarter of
    ``settle_tolerance``), ``settle_periods`` being the floor and ``max_settle_s`` the ceiling.
    """
    s = exp.settings
    N = period_samples(exp, step_size)
    settle = [s.settle_periods] * len(exp.inputs)
    if loop is not None and s.settle == "auto":
        cap = max(math.ceil(s.max_settle_s / (N * step_size)), 1)
        model = None
        with single_thread_blas():
            for j, inp in enumerate(exp.inputs):
                model = transient_model(loop.A, loop.B, loop.C, loop.D, list(loop.input_labels).index(inp),
                                        [list(loop.output_labels).index(o) for o in exp.outputs], like=model)
                need = settle_periods(model, one_period(exp, j, step_size), lines(exp, step_size),
                                      periods=s.periods, fraction=s.settle_tolerance / 4.0, max_periods=cap)
                if need is not None:  # None: an unstable loop, which the run itself will report
                    settle[j] = max(settle[j], need)
    return periodic.plan(exp, N, settle_periods=settle)


def excite(exp, run, step_size: float) -> dict[str, np.ndarray]:
    """The multisine repeated over the run."""
    u = one_period(exp, exp.inputs.index(run.input), step_size)
    return {run.input: np.tile(u, (run.n_steps + 1) // u.size)}


def reduce(exp, run, series, step_size: float):
    """H1 at the excited lines; see :func:`orchestrator.experiments.periodic.reduce`."""
    u = one_period(exp, exp.inputs.index(run.input), step_size)
    return periodic.reduce(exp, run, series, u, lines(exp, step_size), step_size)


def combine(exp, runs, parts, step_size: float):
    """FRF matrix at the excited lines."""
    f = lines(exp, step_size) / (period_samples(exp, step_size) * step_size)
    return periodic.combine(exp, runs, parts, f)


def result_frequencies_hz(exp, step_size: float) -> np.ndarray:
    """Frequencies [Hz] of the excited lines."""
    return lines(exp, step_size) / (period_samples(exp, step_size) * step_size)

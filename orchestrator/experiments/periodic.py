"""Periodic broadband excitation in steady state, shared by multisine and chirp.

A period of ``N`` samples is repeated ``settle_periods + periods`` times; the last ``periods`` periods are
analysed with the H1 estimator on segments of exactly one period and a rectangular window
(:func:`orchestrator.frf.h1_estimate`), so every bin ``k / (N step_size)`` is exact for a linear system
(no leakage). The first and last analysed periods are compared: a response that still changes (transient
not decayed, or growing) fails the run.
"""

from __future__ import annotations

import numpy as np

from orchestrator.errors import ExperimentError
from orchestrator.experiments.runs import NotSettled, Run, RunFailure, check_level_drift, check_series
from orchestrator.frf import FrfEstimate, h1_estimate

__all__ = ["plan", "reduce", "combine", "band_bins"]


def band_bins(f_lo: float, f_hi: float, period_samples: int, step_size: float) -> np.ndarray:
    """Integer bins ``k`` with ``f_lo <= k / (N h) <= f_hi`` and ``0 < k < N / 2``."""
    T = period_samples * step_size
    k0 = max(int(np.ceil(f_lo * T - 1e-9)), 1)
    k1 = min(int(np.floor(f_hi * T + 1e-9)), (period_samples - 1) // 2)
    if k1 < k0:
        raise ExperimentError(f"no frequency bin of resolution {1 / T:.6g} Hz lies in {f_lo:g}..{f_hi:g} Hz")
    return np.arange(k0, k1 + 1)


def plan(exp, period_samples: int, *, settle_periods=None) -> tuple[Run, ...]:
    """One run per excited input covering ``settle_periods + periods`` periods.

    ``settle_periods``: one count per input (default: the experiment's ``settle_periods`` for all).
    """
    s = exp.settings
    settle = [s.settle_periods] * len(exp.inputs) if settle_periods is None else list(settle_periods)
    return tuple(Run(j, inp, (p + s.periods) * period_samples - 1, settle_steps=p * period_samples)
                 for j, (inp, p) in enumerate(zip(exp.inputs, settle, strict=True)))


def reduce(exp, run: Run, series: dict, u_period: np.ndarray, bins: np.ndarray, step_size: float):
    """H1 and coherence at ``bins`` for the run's input: ``(H, coh)``, each ``(n_bins, n_out)``."""
    s = exp.settings
    N = u_period.size
    n = run.n_steps + 1
    check_series(series, exp.outputs, n, run.label)
    u = np.asarray(series.get(run.input, np.tile(u_period, n // N)), float)
    start = n - s.periods * N
    Y = np.column_stack([np.asarray(series[o], float)[start:] for o in exp.outputs])
    first = np.fft.rfft(Y[:N], axis=0)[bins]
    last = np.fft.rfft(Y[-N:], axis=0)[bins]
    norm = np.linalg.norm(last)
    change = np.linalg.norm(last - first) / norm if norm > 0 else float(np.linalg.norm(first) > 0)
    if change > s.settle_tolerance:
        raise NotSettled(
            f"{run.label}: response not periodic, it changes by {100 * change:.3g} % between the first and "
            f"last analysed periods (limit {100 * s.settle_tolerance:.3g} %): unstable loop, or increase "
            "settle_periods",
            change,
        )
    # In periodic steady state the last period minus the first is noise only: its spread sets what
    # a change of the mean level may be without meaning a drift.
    diff = Y[-N:] - Y[:N]
    m_last = Y[-N:].mean(axis=0)
    scale = max(np.linalg.norm(Y[-N:].std(axis=0)), np.linalg.norm(m_last))
    check_level_drift(
        Y[:N].mean(axis=0),
        m_last,
        allowance=4.0 * diff.std(axis=0) / np.sqrt(N),
        scale=scale,
        tolerance=s.settle_tolerance,
        label=run.label,
    )
    _, H, coh = h1_estimate(u[start:], Y, fs=1.0 / step_size, nperseg=N, window="boxcar", noverlap=0)
    return H[bins], coh[bins]


def combine(exp, runs, parts, frequency_hz: np.ndarray) -> FrfEstimate:
    """FRF matrix; the columns of failed inputs are dropped and the result marked incomplete."""
    cols, cohs, names, failures = [], [], [], []
    for run, part in zip(runs, parts, strict=True):
        if isinstance(part, RunFailure):
            failures.append(part.reason)
            continue
        cols.append(part[0])
        cohs.append(part[1])
        names.append(run.input)
    shape = (frequency_hz.size, len(exp.outputs), 0)
    H = np.stack(cols, axis=-1) if cols else np.zeros(shape, complex)
    coh = np.stack(cohs, axis=-1) if cohs else np.zeros(shape)
    reason = f"{len(failures)} of {len(runs)} runs failed; first: {failures[0]}" if failures else ""
    return FrfEstimate(
        frequency_hz,
        H,
        coh,
        tuple(names),
        exp.outputs,
        units=exp.units,
        kind=exp.kind,
        complete=not failures,
        reason=reason,
    )

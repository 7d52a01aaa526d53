"""Stepped sine: one frequency per run, correlation over an integer number of periods.

This is the closed-loop identification of Gähler et al. used on the HMBTR: a sine is added at one input, the
loop settles, and the response at every output is correlated with cos/sin at the excitation frequency. The
input is correlated over the same window, so ``H = Y / U`` holds whatever the excitation phase. Two
successive windows are fitted; if the response changes between them by more than ``settle_tolerance`` the
point is refused (not settled, or a growing response: unstable loop); the part of the change that noise
explains (from the fit residual) does not count.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from fmus.rotor._threads import single_thread_blas
from orchestrator.errors import ExperimentError
from orchestrator.experiments.runs import NotSettled, Run, RunFailure, check_level_drift, check_series
from orchestrator.experiments.settling import settle_samples, transient_model
from orchestrator.frf import FrfEstimate, harmonic_fit

__all__ = ["result_frequencies_hz", "max_frequency_hz", "plan", "extended", "excite", "reduce", "combine"]


def max_frequency_hz(exp) -> float:
    """Highest excitation frequency [Hz]."""
    return float(exp.settings.frequencies_hz[-1])


def _window(exp, f: float, h: float) -> tuple[int, int]:
    """(settling samples, samples of one measurement window) for frequency ``f`` [Hz], step ``h`` [s]."""
    s = exp.settings
    settle = math.ceil(max(s.settle_cycles / f, s.settle_s) / h)
    # An integer number of periods, rounded to whole samples; least squares absorbs the sub-sample rest.
    window = max(round(_cycles(exp, f) / (f * h)), 4)
    return settle, window


def _cycles(exp, f: float) -> int:
    """Periods per measurement window: ``measure_cycles``, or more to last at least ``measure_s``."""
    s = exp.settings
    return max(s.measure_cycles, math.ceil(s.measure_s * f))


def plan(exp, step_size: float, *, loop=None) -> tuple[Run, ...]:
    """One run per (input, frequency), inputs outermost.

    ``loop``: the system's discrete linear model at ``step_size`` (``control.StateSpace`` with named inputs
    and outputs) for ``settle = "auto"``: each run then settles at least as long as the loop's poles need
    (:func:`orchestrator.experiments.settling.settle_samples`, a quarter of ``settle_tolerance``), capped
    at ``max_settle_s``.
    """
    s = exp.settings
    runs = []
    model = None
    # Small dense products, many of them: BLAS threads would only wait for each other (and for the
    # other processes of a shared machine).
    with single_thread_blas():
        for inp in exp.inputs:
            if loop is not None and s.settle == "auto":
                model = transient_model(loop.A, loop.B, loop.C, loop.D, list(loop.input_labels).index(inp),
                                        [list(loop.output_labels).index(o) for o in exp.outputs], like=model)
            for f in s.frequencies_hz:
                settle, window = _window(exp, float(f), step_size)
                if model is not None:
                    cap = math.ceil(s.max_settle_s / step_size)
                    need = settle_samples(model, float(f), step_size, window=window,
                                          fraction=s.settle_tolerance / 4.0, max_samples=cap)
                    if need is not None:  # None: an unstable loop, which the run itself will report
                        settle = max(settle, need)
                runs.append(Run(len(runs), inp, settle + 2 * window - 1, float(f), settle))
    return tuple(runs)


def extended(exp, run: Run, step_size: float) -> Run | None:
    """The run with its settle time doubled, or None when that would pass ``max_settle_s``."""
    s = exp.settings
    settle = max(run.settle_steps, 1)
    if s.settle != "auto" or (2 * settle) * step_size > s.max_settle_s * (1.0 + 1e-9):
        return None
    return replace(run, n_steps=run.n_steps + settle, settle_steps=2 * settle)


def excite(exp, run: Run, step_size: float) -> dict[str, np.ndarray]:
    """``A sin(2 pi f t_k)`` at the run's input (starting at zero: no step at t = 0)."""
    amp = exp.amplitude[exp.inputs.index(run.input)]
    k = np.arange(run.n_steps + 1)
    return {run.input: amp * np.sin(2.0 * np.pi * run.frequency_hz * step_size * k)}


def reduce(exp, run: Run, series: dict, step_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Fit the last two windows; return ``(H (n_out,), coherence (n_out,))`` of the run's input column.

    Raises
    ------
    ExperimentError
        Non-finite output, or a response that changes between the two windows (not settled / unstable).
    """
    n = run.n_steps + 1
    check_series(series, exp.outputs, n, run.label)
    u = np.asarray(series.get(run.input, excite(exp, run, step_size)[run.input]), float)
    Y = np.column_stack([np.asarray(series[o], float) for o in exp.outputs])
    _, w = _window(exp, run.frequency_hz, step_size)
    f, h = run.frequency_hz, step_size
    Y1, coherence1 = harmonic_fit(Y[n - 2 * w : n - w], f, h, start_index=n - 2 * w, trend=True)
    Y2, coherence = harmonic_fit(Y[n - w :], f, h, start_index=n - w, trend=True)
    U2, _ = harmonic_fit(u[n - w :], f, h, start_index=n - w)
    if abs(U2) == 0.0:
        raise ExperimentError(f"{run.label}: the input {run.input!r} carries no excitation")
    tol = exp.settings.settle_tolerance
    # What is not the harmonic (noise, transient, growth) must be stationary: its rms may differ between the
    # windows only by the scatter of an rms over w samples (relative std 1 / sqrt(2 w)), unless it is too
    # small to matter (below tol times the harmonic).
    res1 = np.sqrt((1.0 - coherence1) * Y[n - 2 * w : n - w].var(axis=0))
    res2 = np.sqrt((1.0 - coherence) * Y[n - w :].var(axis=0))
    r1, r2, norm = np.linalg.norm(res1), np.linalg.norm(res2), np.linalg.norm(Y2)
    if r2 > tol * norm and (r1 == 0 or abs(r2 / r1 - 1.0) > max(tol, 3.0 / np.sqrt(w))):
        raise NotSettled(
            f"{run.label}: response not settled, the non-harmonic part changes from {r1:.3g} to {r2:.3g} rms "
            f"between two successive windows of {_cycles(exp, f)} periods: unstable loop, or "
            "increase settle_cycles / settle_s",
            abs(r2 / r1 - 1.0) if r1 else np.inf,
            growing=r2 > r1,
        )
    m1, m2 = Y[n - 2 * w : n - w].mean(axis=0), Y[n - w :].mean(axis=0)
    check_level_drift(
        m1,
        m2,
        # White noise moves a window mean by ~ rms / sqrt(w); coloured noise (quantization limit cycles of
        # a sampled loop) by up to its rms: the mean of a window never exceeds the rms of what is in it.
        allowance=np.maximum(6.0 * res2 / np.sqrt(w), 2.0 * res2),
        scale=max(norm, np.linalg.norm(m2)),
        tolerance=tol,
        label=run.label,
    )
    # Noise alone makes the two harmonic fits differ: each amplitude component has a standard deviation of
    # sigma_e sqrt(2 / w) (sigma_e: residual rms), their difference about 2 sigma_e / sqrt(w); only a
    # change beyond tolerance *and* beyond 4 such deviations counts.
    excess = np.maximum(np.abs(Y2 - Y1) - 8.0 * res2 / np.sqrt(w), 0.0)
    change = np.linalg.norm(excess) / norm if norm > 0 else float(np.linalg.norm(excess) > 0)
    if change > tol:
        raise NotSettled(
            f"{run.label}: response not settled, it changes by {100 * change:.3g} % between two successive "
            f"windows of {_cycles(exp, f)} periods (limit {100 * tol:.3g} %, beyond noise): "
            "unstable loop, or increase settle_cycles / settle_s / max_settle_s",
            change,
        )
    return Y2 / U2, coherence


def combine(exp, runs, parts, step_size: float) -> FrfEstimate:
    """Assemble the FRF matrix; frequencies where a run failed are dropped (result marked incomplete)."""
    freqs = exp.settings.frequencies_hz
    n_f, n_out, n_in = freqs.size, len(exp.outputs), len(exp.inputs)
    H = np.full((n_f, n_out, n_in), np.nan, complex)
    coh = np.zeros((n_f, n_out, n_in))
    ok = np.ones(n_f, bool)
    failures = []
    for run, part in zip(runs, parts, strict=True):
        k = int(np.searchsorted(freqs, run.frequency_hz))
        j = exp.inputs.index(run.input)
        if isinstance(part, RunFailure):
            ok[k] = False
            failures.append(part.reason)
            continue
        H[k, :, j], coh[k, :, j] = part
    reason = ""
    if failures:
        reason = f"{len(failures)} of {len(runs)} runs failed; first: {failures[0]}"
    return FrfEstimate(
        freqs[ok],
        H[ok],
        coh[ok],
        exp.inputs,
        exp.outputs,
        units=exp.units,
        kind=exp.kind,
        complete=not failures,
        reason=reason,
    )


def result_frequencies_hz(exp, step_size: float) -> np.ndarray:
    """The experiment's frequencies [Hz]."""
    return exp.settings.frequencies_hz

"""Impact test: half-sine force pulses, one per record, H1 averaged over the hits.

Each hit is ``peak * sin(pi t / width_s)`` for ``0 <= t < width_s`` at the start of a record of
``record_s``; the records follow each other in one run. The response must have decayed by the end of each
record (otherwise the next hit sees the previous one and the DFT of the record is not the transient's
spectrum). H1 and coherence come from :func:`orchestrator.frf.h1_estimate` with one record per segment and a
rectangular window; noise between hits lowers the coherence.
"""

from __future__ import annotations

import numpy as np

from orchestrator.errors import ExperimentError
from orchestrator.experiments import periodic
from orchestrator.experiments.runs import Run, check_series
from orchestrator.frf import FrfEstimate, h1_estimate

__all__ = [
    "result_frequencies_hz",
    "max_frequency_hz",
    "record_samples",
    "plan",
    "excite",
    "reduce",
    "combine",
]


def max_frequency_hz(exp) -> float:
    """Upper end of the analysed band [Hz] (``f_max_hz``, default ``1 / width_s``)."""
    s = exp.settings
    return s.f_max_hz if s.f_max_hz is not None else 1.0 / s.width_s


def record_samples(exp, step_size: float) -> int:
    """Samples per record."""
    return round(exp.settings.record_s / step_size)


def plan(exp, step_size: float) -> tuple[Run, ...]:
    """One run of ``hits`` records per input."""
    if exp.settings.width_s < 2 * step_size:
        raise ExperimentError(
            f"impact.width_s = {exp.settings.width_s} s is shorter than two steps "
            f"({2 * step_size} s): the pulse cannot be represented"
        )
    n = exp.settings.hits * record_samples(exp, step_size)
    return tuple(Run(j, inp, n - 1) for j, inp in enumerate(exp.inputs))


def _record_pulse(exp, j: int, step_size: float) -> np.ndarray:
    t = np.arange(record_samples(exp, step_size)) * step_size
    w = exp.settings.width_s
    return np.where(t < w, exp.amplitude[j] * np.sin(np.pi * t / w), 0.0)


def excite(exp, run: Run, step_size: float) -> dict[str, np.ndarray]:
    """The pulse train at the run's input."""
    pulse = _record_pulse(exp, exp.inputs.index(run.input), step_size)
    return {run.input: np.tile(pulse, exp.settings.hits)}


def _bins(exp, step_size):
    R = record_samples(exp, step_size)
    f = np.fft.rfftfreq(R, step_size)
    return np.nonzero((f > 0) & (f <= max_frequency_hz(exp) * (1 + 1e-12)))[0], f


def reduce(exp, run: Run, series: dict, step_size: float):
    """H1 and coherence in the analysed band: ``(H (n_bins, n_out), coh (n_bins, n_out))``."""
    s = exp.settings
    n = run.n_steps + 1
    R = record_samples(exp, step_size)
    check_series(series, exp.outputs, n, run.label)
    u = np.asarray(series.get(run.input, excite(exp, run, step_size)[run.input]), float)
    Y = np.column_stack([np.asarray(series[o], float) for o in exp.outputs])
    rec = Y.reshape(s.hits, R, -1)
    peak = np.abs(rec).max(axis=1)
    tail = np.abs(rec[:, -max(R // 20, 1) :]).max(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(peak > 0, tail / peak, 0.0)
    if ratio.max() > s.decay_tolerance:
        hit, out = np.unravel_index(np.argmax(ratio), ratio.shape)
        raise ExperimentError(
            f"{run.label}: response at {exp.outputs[out]!r} has not decayed by the end of record {hit + 1} "
            f"({100 * ratio.max():.3g} % of its peak, limit {100 * s.decay_tolerance:.3g} %): lengthen "
            "record_s, or the loop is unstable"
        )
    _, H, coh = h1_estimate(u, Y, fs=1.0 / step_size, nperseg=R, window="boxcar", noverlap=0)
    bins, _ = _bins(exp, step_size)
    return H[bins], coh[bins]


def combine(exp, runs, parts, step_size: float) -> FrfEstimate:
    """FRF matrix over the analysed band; failed inputs dropped (incomplete)."""
    bins, f = _bins(exp, step_size)
    return periodic.combine(exp, runs, parts, f[bins])


def result_frequencies_hz(exp, step_size: float) -> np.ndarray:
    """Frequencies [Hz] of the analysed bins."""
    bins, f = _bins(exp, step_size)
    return f[bins]

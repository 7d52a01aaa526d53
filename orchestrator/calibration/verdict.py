"""Is the residual at the noise floor, and where is it not: the one-line verdict of a calibration.

Under the hypothesis "the residual is noise", ``ln R / sqrt(variance)`` (:class:`.noise.NoiseFloor`) has
independent standard normal real and imaginary parts, so a set of ``m`` complex lines gives
``chi2 / (2 m)`` distributed as ``F(2 m, dof)`` where ``dof`` is that of the floor estimate (chi-square over
``2 m`` when the floor is declared, ``dof = inf``). Two tests at level :data:`ALPHA`:

- the whole dataset (a broad misfit);
- half-overlapping blocks of lines on each channel, Bonferroni-corrected for their number (a local misfit:
  an unmodelled mode, a notch in the wrong place).

The residual is *at the floor* when neither rejects. Flagged blocks are merged into bands (adjacent or
overlapping, across channels), each reported with its error (the report's metric on those lines) and how
many times the floor's it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from orchestrator.calibration.noise import MAX_RELATIVE_ERROR, NoiseFloor
from orchestrator.calibration.residual import Residual

ALPHA = 1e-3
EXPLAINED = "explained to the noise floor"
NO_EFFECT = "no effect found"
PARTLY = "partly explained"


@dataclass(frozen=True)
class Band:
    """A band where the residual exceeds the floor."""

    f_lo: float
    f_hi: float
    channels: tuple[str, ...]
    error: float        # the error metric on these lines
    floor_error: float  # the metric pure noise would give on them
    peak_hz: float = float("nan")  # centre of the block with the largest excess

    def describe(self) -> str:
        peak = f", largest near {self.peak_hz:.4g} Hz" if np.isfinite(self.peak_hz) else ""
        return (f"residual {self.error:.3g} ({self.error / self.floor_error:.1f} x the noise floor) remains at "
                f"{self.f_lo:.4g}-{self.f_hi:.4g} Hz{peak} on channels {', '.join(self.channels)}")


@dataclass(frozen=True)
class Verdict:
    """The conclusion: ``kind`` is :data:`EXPLAINED`, :data:`PARTLY` or :data:`NO_EFFECT`; ``text`` the line."""

    kind: str
    text: str
    at_floor: bool
    bands: tuple[Band, ...]
    error: float
    floor_error: float
    chi2_per_dof: float
    p_value: float

    def json(self) -> dict:
        return {"verdict": self.kind, "text": self.text, "at_noise_floor": self.at_floor,
                "error": self.error, "noise_floor_error": self.floor_error,
                "chi2_per_dof": self.chi2_per_dof, "p_value": self.p_value,
                "bands": [{"f_lo_hz": b.f_lo, "f_hi_hz": b.f_hi, "peak_hz": b.peak_hz, "channels": list(b.channels),
                           "error": b.error, "noise_floor_error": b.floor_error} for b in self.bands]}


def p_excess(chi2: float, dof_data: int, floor: NoiseFloor) -> float:
    """P(a noise-only residual has a chi-square >= ``chi2`` on ``dof_data`` real residuals)."""
    if not np.isfinite(floor.dof):
        return float(stats.chi2.sf(chi2, dof_data))
    return float(stats.f.sf(chi2 / dof_data, dof_data, floor.dof))


def _label(ch) -> str:
    return f"{ch[0]}->{ch[1]}"


def _block_starts(n_f: int, size: int) -> list[int]:
    step = max(1, size // 2)
    starts = list(range(0, max(n_f - size, 0) + 1, step))
    if starts[-1] + size < n_f:
        starts.append(n_f - size)
    return starts


def unexplained_bands(res: Residual, floor: NoiseFloor, *, alpha: float = ALPHA) -> tuple[Band, ...]:
    """Bands where the residual exceeds the floor (block test, see the module docstring)."""
    n_f, n_ch = res.log_ratio.shape
    size = min(n_f, max(4, n_f // 15))
    starts = _block_starts(n_f, size)
    level = alpha / (len(starts) * n_ch)
    spans: list[tuple[int, int, set]] = []
    for c in range(n_ch):
        for s in starts:
            mask = np.zeros(res.log_ratio.shape, bool)
            mask[s:s + size, c] = True
            m = floor.data_dof(mask)
            q = floor.chi2(res.log_ratio, mask)
            if m and p_excess(q, m, floor) < level:
                spans.append((s, s + size - 1, {c}, q / m))
    spans.sort(key=lambda t: t[0])
    merged: list[list] = []
    for lo, hi, chans, excess in spans:
        if merged and lo <= merged[-1][1] + 1:
            merged[-1][1] = max(merged[-1][1], hi)
            merged[-1][2] |= chans
            if excess > merged[-1][4]:
                merged[-1][3:5] = [(lo, hi), excess]
        else:
            merged.append([lo, hi, set(chans), (lo, hi), excess])
    f = res.frequency_hz
    bands = []
    for lo, hi, chans, (plo, phi), _ in merged:
        cols = sorted(chans)
        lr, w, var = (a[lo:hi + 1][:, cols] for a in (res.log_ratio, res.weights, floor.variance))
        bands.append(Band(float(f[lo]), float(f[hi]), tuple(_label(res.channels[c]) for c in cols),
                          float(np.sqrt(np.mean(w * np.abs(lr) ** 2))), float(np.sqrt(np.mean(w * 2 * var))),
                          float(np.sqrt(f[plo] * f[phi]))))
    return tuple(bands)


def assess(res: Residual, floor: NoiseFloor, *, n_effects: int, alpha: float = ALPHA) -> Verdict:
    """The verdict on ``res`` after ``n_effects`` accepted effects."""
    n_real = max(floor.data_dof(), 1)
    chi2 = floor.chi2(res.log_ratio)
    p = p_excess(chi2, n_real, floor)
    bands = unexplained_bands(res, floor, alpha=alpha)
    # The metric on the lines the data resolve (all of them unless some are drowned in noise).
    use = floor.resolved if floor.resolved.any() else np.ones(res.log_ratio.shape, bool)
    error = float(np.sqrt(np.mean(res.weights[use] * np.abs(res.log_ratio[use]) ** 2)))
    floor_error = float(np.sqrt(np.mean(res.weights[use] * 2 * floor.variance[use])))
    if not use.all():
        lines = (f" on the {int(use.sum())} of {use.size} lines the data resolve (RMS relative error <= "
                 f"{MAX_RELATIVE_ERROR:g})")
    else:
        lines = ""
    if not bands and p < alpha:
        # A misfit spread thinly over everything: report the whole band on the channels that exceed alone.
        n_f, n_ch = res.log_ratio.shape
        cols = []
        for c in range(n_ch):
            mask = np.zeros(res.log_ratio.shape, bool)
            mask[:, c] = True
            m = floor.data_dof(mask)
            if m and p_excess(floor.chi2(res.log_ratio, mask), m, floor) < alpha / n_ch:
                cols.append(c)
        cols = cols or list(range(res.log_ratio.shape[1]))
        f = res.frequency_hz
        lr, w, var = (a[:, cols] for a in (res.log_ratio, res.weights, floor.variance))
        bands = (Band(float(f[0]), float(f[-1]), tuple(_label(res.channels[c]) for c in cols),
                      float(np.sqrt(np.mean(w * np.abs(lr) ** 2))), float(np.sqrt(np.mean(w * 2 * var)))),)
    at_floor = not bands
    if at_floor:
        kind = EXPLAINED if n_effects else NO_EFFECT
        text = (f"{kind}: error {error:.4g} against a noise floor of {floor_error:.4g}{lines}" if n_effects else
                f"{NO_EFFECT}: the model explains the data to the noise floor (error {error:.4g}, floor "
                f"{floor_error:.4g}{lines})")
    else:
        kind = PARTLY
        text = f"{PARTLY}: " + "; ".join(b.describe() for b in bands)
        if not n_effects:
            text += " (no effect of the library explains it)"
    return Verdict(kind, text, at_floor, bands, error, floor_error, chi2 / n_real, p)

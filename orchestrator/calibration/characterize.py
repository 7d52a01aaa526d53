"""What a residual looks like: gain offset, delay (phase slope), extra resonances.

These features serve twice: as evidence in the report ("the phase error falls linearly, 38 us of delay")
and as starting points for the candidate fits (a housing mode is started at a pole of the residual).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.calibration.residual import Residual


@dataclass(frozen=True)
class ResidualFeatures:
    """Features of a residual, per channel where it applies.

    Attributes
    ----------
    gain_offset_db : (n_ch,) ndarray
        Weighted mean log-magnitude error [dB].
    delay_s : (n_ch,) ndarray
        Delay that best explains the phase error as ``-omega tau`` [s] (positive = data lags model).
    delay_fraction : (n_ch,) ndarray
        Fraction of the phase-error energy that the delay explains (0..1).
    resonances_hz : tuple of float
        Frequencies [Hz] of lightly damped poles of a rational fit of the multiplicative residual.
    resonance_damping : tuple of float
        Their damping ratios.
    peak_hz : tuple of float
        Frequencies of the largest |ln R| peaks, most prominent first.
    """

    gain_offset_db: np.ndarray
    delay_s: np.ndarray
    delay_fraction: np.ndarray
    resonances_hz: tuple[float, ...]
    resonance_damping: tuple[float, ...]
    peak_hz: tuple[float, ...]

    def describe(self) -> str:
        parts = [f"mean gain offset {np.mean(self.gain_offset_db):+.2f} dB",
                 f"phase slope equivalent to {1e6 * np.median(self.delay_s):.1f} us delay "
                 f"({100 * np.median(self.delay_fraction):.0f} % of the phase error)"]
        if self.resonances_hz:
            parts.append("residual poles at " + ", ".join(f"{f:.1f} Hz (zeta {z:.3f})" for f, z in
                                                          zip(self.resonances_hz, self.resonance_damping, strict=True)))
        if self.peak_hz:
            parts.append("largest residual peaks at " + ", ".join(f"{f:.1f}" for f in self.peak_hz) + " Hz")
        return "; ".join(parts)


def _rational_fit_poles(w: np.ndarray, R: np.ndarray, weight: np.ndarray, order: int,
                        iterations: int = 8) -> np.ndarray:
    """Poles of ``R(jw) ~ N(s)/D(s)`` (both of degree ``order``, D monic) by Sanathanan-Koerner iteration.

    Hand-written: no maintained Python library offers a weighted SISO rational fit of sampled FRF data
    (scipy.signal has none, python-control neither). Frequencies are scaled to the band for conditioning.
    Returns the poles [rad/s].
    """
    scale = w.max()
    s = 1j * w / scale
    den_prev = np.ones_like(s)
    a = np.zeros(order)
    for _ in range(iterations):
        # Unknowns: b_0..b_order (numerator), a_0..a_{order-1} (denominator, monic s^order).
        cols = [s ** k for k in range(order + 1)] + [-R * s ** k for k in range(order)]
        M = np.stack(cols, axis=1) / den_prev[:, None]
        rhs = R * s ** order / den_prev
        sw = np.sqrt(weight)
        Mr = np.vstack([(M * sw[:, None]).real, (M * sw[:, None]).imag])
        rr = np.concatenate([(rhs * sw).real, (rhs * sw).imag])
        x, *_ = np.linalg.lstsq(Mr, rr, rcond=None)
        a = x[order + 1:]
        den_prev = s ** order + sum(a[k] * s ** k for k in range(order))
    poles = np.roots(np.concatenate([[1.0], a[::-1]]))
    return poles * scale


def characterize(res: Residual, *, max_order: int = 4) -> ResidualFeatures:
    """Summarize ``res``: gain offset, delay, residual poles, peaks."""
    f = res.frequency_hz
    w = 2 * np.pi * f
    lr, wt = res.log_ratio, res.weights
    n_ch = lr.shape[1]
    gain = np.array([np.average(lr[:, c].real, weights=wt[:, c]) for c in range(n_ch)]) * 20 / np.log(10)
    delay, frac = np.zeros(n_ch), np.zeros(n_ch)
    for c in range(n_ch):
        ph = np.unwrap(lr[:, c].imag)
        tau = -np.sum(wt[:, c] * w * ph) / np.sum(wt[:, c] * w * w)
        delay[c] = tau
        total = np.sum(wt[:, c] * ph ** 2)
        frac[c] = 0.0 if total == 0 else max(0.0, 1.0 - np.sum(wt[:, c] * (ph + w * tau) ** 2) / total)

    res_f, res_z = [], []
    band = (f.min(), f.max())
    for c in range(n_ch):
        R = np.exp(lr[:, c])
        for order in (2, max_order):
            try:
                poles = _rational_fit_poles(w, R, wt[:, c], order)
            except np.linalg.LinAlgError:
                continue
            for p in poles:
                if p.imag <= 0:
                    continue
                fn = abs(p) / (2 * np.pi)
                zeta = -p.real / abs(p)
                if band[0] <= fn <= band[1] and 0 < zeta < 0.3:
                    res_f.append(fn)
                    res_z.append(zeta)
    # Merge poles found on several channels/orders (within 3 %).
    merged: list[tuple[float, float]] = []
    for fn, z in sorted(zip(res_f, res_z, strict=True)):
        if merged and fn < merged[-1][0] * 1.03:
            continue
        merged.append((fn, z))

    mag = np.sqrt(np.sum(wt * np.abs(lr) ** 2, axis=1))
    peaks = [i for i in range(1, len(f) - 1) if mag[i] >= mag[i - 1] and mag[i] >= mag[i + 1]]
    peaks.sort(key=lambda i: -mag[i])
    return ResidualFeatures(gain, delay, frac, tuple(m[0] for m in merged), tuple(m[1] for m in merged),
                            tuple(float(f[i]) for i in peaks[:5]))


def frequency_shift(spec, data, *, span: float = 0.25, points: int = 51) -> tuple[float, float]:
    """Uniform frequency ratio data/model that best explains the data, and the error share it removes.

    Compares ``ln|H_measured(f)|`` with ``ln|H_model(f / r)|`` (coherence-weighted) for ``r`` in
    ``[1/(1+span), 1+span]``: a stiffness error common to the whole machine shows as one ratio ``r`` (the data's
    resonances at ``r`` times the model's) that explains most of the magnitude error.
    Returns ``(r, fraction of the log-magnitude error removed)``.
    """
    w = data.weights()
    f = data.frequency_hz
    channels = list(data.channels)
    meas = np.log(np.abs(data.H))
    nyq = 0.5 / getattr(spec, "step_size", np.inf) if getattr(spec, "step_size", None) else np.inf

    def err(alpha):
        fa = f * alpha
        if fa.max() >= nyq:
            return np.inf
        return float(np.sum(w * (meas - np.log(np.abs(spec.frf(fa, channels)))) ** 2))

    alphas = np.geomspace(1.0 / (1.0 + span), 1.0 + span, points)
    errors = np.array([err(a) for a in alphas])
    base = err(1.0)
    best = int(np.argmin(errors))
    return float(1.0 / alphas[best]), (0.0 if base == 0 else max(0.0, 1.0 - errors[best] / base))

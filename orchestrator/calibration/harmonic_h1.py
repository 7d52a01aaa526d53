"""H1 estimate of the fundamental-harmonic FRF of a loop that is periodic at the record's sample rate.

A sampled controller stepped at ``h = Ts / N`` makes the co-simulated loop *N-periodic* at the record
rate ``1/h`` (:mod:`orchestrator.linear_system`). Its response to an input ``u`` is, in the frequency
domain, ::

    Y(f) = G_0(f) U(f) + sum_{k=1}^{N-1} G_k(f) U(f - k / Ts) + noise

(harmonic transfer functions; Wereley & Hall 1990): besides the fundamental ``G_0`` -- the FRF the analytic
model computes, :meth:`~orchestrator.linear_system.PeriodicSystem.frequency_response` -- each output line
receives the input at the ``N - 1`` frequencies the controller's sampling folds onto it. A broadband
excitation excites all of them, and the ordinary H1 estimator ``S_uy / S_uu`` treats their contribution as
noise: unbiased but with a coherence of ~0.3 on the HMBTR rig (white excitation at h = Ts/4), i.e. a
variance that hides a housing mode.

Here the shifted inputs are regressors of a multiple-input H1 estimate (Bendat & Piersol, Random Data,
ch. 7): per Welch segment ``s`` and line ``b``, ``Y_s(b) = sum_k G_k(b) U_s(b - k L)`` with ``L = nperseg /
N`` lines (the segment length a multiple of ``2 N`` so that every segment starts at the same phase of the
period, which keeps ``G_k`` the same in all segments), solved in the least-squares sense over the
segments. Shifted inputs without power at a line (a band-limited excitation) contribute nothing and are
left out there. ``N = 1`` is the ordinary H1 estimate with the ordinary coherence.

The coherence returned is the *equivalent coherence of the fundamental*: the ``g^2`` for which the
ordinary H1 variance formula ``(1 - g^2) / (n g^2)`` gives the variance of ``G_0`` from the residual power
of the multiple regression, ``(1 - g^2) / g^2 = R [S_xx^-1]_00 / |G_0|^2 * (S - 1) / (S - q)`` (``R`` the
residual power summed over the ``S`` segments, ``q`` regressors used): it measures the measurement noise
only, not the folded response. The noise term ``R [S_xx^-1]_00`` (noise power over conditioned input power,
smooth in frequency for broadband noise and excitation) is taken as the larger of its own value and its
average over ``2 NOISE_SMOOTHING + 1`` neighbouring lines; ``|G_0|^2`` is not averaged. Estimated from one
line's ~20 degrees of freedom, the variance scatters by ~30 % from line to line, which gives ``|ln R|^2 /
variance`` a heavy F tail and, at the edge of the band the data resolve, selects the lines whose variance
came out too small (measured on the HMBTR records: chi-square per degree of freedom 4-18 above 1.1 kHz);
a line's own larger value is kept because there the regression misfits (leakage next to a sharp resonance
or anti-resonance), which the average would spread away. With ``smoothing = 0`` and ``N = 1`` the
coherence is the ordinary one.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

#: A shifted input with less power than this fraction of the fundamental's at a line is left out there.
MIN_REGRESSOR_POWER = 1e-10
#: Lines each side over which the noise term of the variance is averaged (module docstring).
NOISE_SMOOTHING = 4


def segment_length(n_samples: int, segments: int, period: int) -> int:
    """Welch segment length [samples] for ``segments`` (non-overlapping equivalent) segments of a record of
    ``n_samples``: ``n_samples // segments`` rounded down to a multiple of ``2 period`` (at least ``2 period``
    and 16), so that half-overlapping segments all start at phase 0 of the period."""
    q = 2 * max(int(period), 1)
    return max(16, q, (n_samples // segments) // q * q)


def harmonic_h1(u: np.ndarray, y: np.ndarray, *, fs: float, nperseg: int, period: int = 1,
                smoothing: int = NOISE_SMOOTHING):
    """Fundamental-harmonic H1 of ``u -> y`` and its equivalent coherence (module docstring).

    Parameters
    ----------
    u : (n,) ndarray
        Excitation samples [input unit].
    y : (n,) ndarray
        Output samples [output unit], same sample instants.
    fs : float
        Sample rate [Hz] (the communication step's).
    nperseg : int
        Hann segment length [samples], half-overlapping (a multiple of ``2 period``: :func:`segment_length`).
    period : int, optional
        ``N``: the loop's period in samples (``Ts / h``; 1 for a time-invariant loop).
    smoothing : int, optional
        Lines each side over which the noise term of the coherence is averaged (0: none).

    Returns
    -------
    frequency_hz : (nperseg // 2 - 1,) ndarray
        Lines strictly between 0 and ``fs / 2``.
    H : (n_lines,) complex ndarray
        ``G_0`` [output unit / input unit].
    coherence : (n_lines,) ndarray
        Equivalent coherence of ``G_0`` (0..1).

    Raises
    ------
    ValueError
        ``nperseg`` not a multiple of ``2 period``, or fewer than ``period + 1`` segments.
    """
    N = max(int(period), 1)
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if nperseg % (2 * N):
        raise ValueError(f"segment length {nperseg} is not a multiple of 2 x the period {N}")
    hop = nperseg // 2
    starts = np.arange(0, len(u) - nperseg + 1, hop)
    S = len(starts)
    if S < N + 1:
        raise ValueError(f"{S} segments of {nperseg} samples cannot resolve {N} harmonic regressors")
    win = signal.get_window("hann", nperseg)
    idx = starts[:, None] + np.arange(nperseg)[None, :]
    U = np.fft.fft(win * u[idx], axis=1)  # (S, nperseg), two-sided: the shifted lines wrap around
    Y = np.fft.fft(win * y[idx], axis=1)
    lines = np.arange(1, nperseg // 2)
    L = nperseg // N
    X = np.stack([U[:, (lines - k * L) % nperseg] for k in range(N)], axis=-1)  # (S, n_lines, N)
    Yb = Y[:, lines]                                                              # (S, n_lines)
    Sxx = np.einsum("sbk,sbl->bkl", X.conj(), X)
    Sxy = np.einsum("sbk,sb->bk", X.conj(), Yb)
    Syy = np.einsum("sb,sb->b", Yb.conj(), Yb).real
    p = np.real(np.einsum("bkk->bk", Sxx))
    active = p >= MIN_REGRESSOR_POWER * p[:, :1]
    active[:, 0] = True
    H = np.full(len(lines), np.nan + 0j)
    noise = np.full(len(lines), np.nan)  # R [S_xx^-1]_00 (S - 1) / (S - q): the variance's numerator
    # Lines share their pattern of active regressors in blocks; solve each pattern at once.
    patterns, inverse = np.unique(active, axis=0, return_inverse=True)
    for j, pat in enumerate(patterns):
        sel = np.flatnonzero(inverse.ravel() == j)
        if p[sel, 0].max(initial=0.0) <= 0.0:
            continue
        ks = np.flatnonzero(pat)
        A = Sxx[np.ix_(sel, ks, ks)]
        # pinv, not solve: a periodic input repeats in its segments, so the shifted regressors can be
        # linearly dependent (singular S_xx); such lines get the minimum-norm estimate.
        Ainv = np.linalg.pinv(A, rcond=1e-12, hermitian=True)
        g = (Ainv @ Sxy[sel][:, ks][..., None])[..., 0]  # (n_sel, q)
        R = np.maximum(Syy[sel] - np.einsum("bk,bk->b", Sxy[sel][:, ks].conj(), g).real, 0.0)
        inv00 = Ainv[:, 0, 0].real
        q = len(ks)
        H[sel] = g[:, 0]
        noise[sel] = R * inv00 * (S - 1) / (S - q)
    if smoothing > 0:
        ok = np.isfinite(noise)
        kernel = np.ones(2 * smoothing + 1)
        total = np.convolve(np.where(ok, noise, 0.0), kernel, mode="same")
        count = np.convolve(ok.astype(float), kernel, mode="same")
        with np.errstate(divide="ignore", invalid="ignore"):
            # Not below the line's own value: where it stands out, the regression itself misfits there (the
            # window's leakage next to a sharp resonance or anti-resonance), and that line must keep it.
            noise = np.where(ok, np.maximum(noise, total / count), np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = noise / np.abs(H) ** 2
    coh = np.where(np.isfinite(rho), 1.0 / (1.0 + rho), 0.0)
    return lines * fs / nperseg, H, coh


def input_period(u: np.ndarray, multiple: int = 1, *, rtol: float = 1e-9) -> int | None:
    """The smallest period ``P`` [samples], a multiple of ``multiple``, with ``u[n + P] = u[n]`` over the whole
    record (to ``rtol`` of its peak) and at least 3 periods in it; None when the input is not periodic (a
    random excitation)."""
    u = np.asarray(u, dtype=float)
    tol = rtol * max(float(np.abs(u).max(initial=0.0)), 1e-300)
    head = min(64, len(u) // 3)
    for P in range(max(multiple, 2), len(u) // 3 + 1, max(multiple, 1)):
        # the first samples decide almost every candidate; the whole record only the likely ones
        if np.abs(u[P:P + head] - u[:head]).max() <= tol and np.abs(u[P:] - u[:-P]).max() <= tol:
            return P
    return None


def periodic_h1(u: np.ndarray, y: np.ndarray, *, fs: float, input_period: int, period: int = 1):
    """FRF of the lines a periodic input excites, exact in steady state: the DFT over whole periods.

    The first quarter of the periods (at least one) is left to the transient; the rest is averaged period by
    period. For a loop ``period``-periodic at the record rate the line ``k`` also receives the input at
    ``k - j P / period``; a line is kept only where those lines carry no input (a multisine below the
    controller's Nyquist frequency), so that ``Y(k) / U(k)`` is the fundamental harmonic. The coherence is
    the equivalent one from the scatter of ``Y(k)`` across the periods (``1 / (1 + var / |Y|^2)``; 1 for
    noise-free records).

    Returns
    -------
    frequency_hz, H, coherence : (n_lines,) ndarrays, and the number of periods averaged.
    """
    P = int(input_period)
    n_per = len(u) // P
    skip = max(1, n_per // 4)
    K = n_per - skip
    if K < 2:
        raise ValueError(f"{n_per} periods of {P} samples leave fewer than 2 after the transient")
    seg = slice(skip * P, n_per * P)
    U = np.fft.fft(np.asarray(u, float)[seg].reshape(K, P), axis=1)
    Y = np.fft.fft(np.asarray(y, float)[seg].reshape(K, P), axis=1)
    Um, Ym = U.mean(axis=0), Y.mean(axis=0)
    lines = np.arange(1, (P + 1) // 2)
    mag = np.abs(Um)
    excited = mag[lines] > 1e-6 * mag.max()
    N = max(int(period), 1)
    if N > 1 and P % N == 0:
        L = P // N
        for k in range(1, N):
            excited &= mag[(lines - k * L) % P] <= 1e-6 * mag.max()
    lines = lines[excited]
    H = Ym[lines] / Um[lines]
    var = np.sum(np.abs(Y[:, lines] - Ym[lines]) ** 2, axis=0) / (K - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = var / np.abs(Ym[lines]) ** 2
    coh = np.where(np.isfinite(rho), 1.0 / (1.0 + rho), 0.0)
    return lines * fs / P, H, coh, K

"""Impact-test FRFs of an FE rotor: reading the channels and extracting the modes they show.

A modal dataset may give, instead of ``[[modes]]``, ``[[frf]]`` channels: the response at a station to a force
at a station (both in ``x``), as displacement, velocity or acceleration per force (docs/data-formats.md,
"Modal datasets"). The updater compares modes, so the modes are extracted from the FRFs first, with their
uncertainty from the FRF noise:

1. Every channel is converted to receptance ``H = X / F`` [m/N] (velocity ``/ (i w)``, acceleration
   ``/ (-w^2)``). Line noise (1-sigma, complex): ``noise_relative |H|``, or from the coherence ``g^2`` and the
   number of averages ``n`` of an H1 estimate, ``|H| sqrt((1 - g^2) / (n g^2))`` (Bendat & Piersol, *Random
   Data*, eq. 9.73).
2. Peaks: local maxima of the mode indicator ``sum_c |H_c|^2 / max|H_c|^2`` with a prominence of at least a
   factor ``PEAK_PROMINENCE`` and a line signal-to-noise above ``MIN_SNR`` in some channel.
3. Each peak is fitted in its band (``BAND_WIDTHS`` half-power bandwidths either side, not beyond the middle
   to the neighbouring peaks) by one mode common to all channels plus a residual per channel:
   ``H_c(w) = A_c / (w_n^2 - w^2 + 2 i zeta w_n w) + R_c + S_c (w - w_p)`` (complex ``A_c``, ``R_c``,
   ``S_c`` by linear least squares for given ``w_n``, ``zeta``; those two by nonlinear least squares on the
   noise-weighted residual). The frequency's 1-sigma uncertainty is from the fit's covariance, scaled by the
   reduced chi-square when the one-mode model leaves more than the noise.
4. Shapes: when every channel shares the force station (roving accelerometer) or the response station
   (roving hammer), ``A_c`` is proportional to the mode's component at the other station; its real part
   along the largest component's phase is the shape component (sign kept). With fewer than two stations no
   shape is given and the modes are paired by order.

Frequency given: the natural frequency ``w_n / (2 pi)`` (the pole's modulus), not the damped one: the FE
rotor carries no structural damping, so its modes are at ``w_n`` of the test article (a 1 % damping would
otherwise shift them by 5e-5, several of the fit's sigmas). The extracted damping ratios are reported but not
compared (``damping_ratio`` stays unset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import find_peaks

from fmus.errors import DefinitionError

QUANTITIES = {"displacement": 0, "velocity": 1, "acceleration": 2}  # power of (i w) in the measured FRF
PEAK_PROMINENCE = 2.0  # the indicator falls by at least this factor on both sides of a peak
MIN_SNR = 10.0  # |H| / sigma at the peak line in the best channel
BAND_WIDTHS = 3.0  # half-power bandwidths either side of a peak in its fit band
MAX_FIT_ZETA = 0.2  # a fitted "mode" more damped than this is not a resonance of a lightly damped rotor


@dataclass(frozen=True)
class FrfChannel:
    """One measured FRF: receptance ``H`` [m/N] at ``frequency_hz`` with line noise ``sigma`` [m/N]."""

    force: str
    response: str
    quantity: str
    file: str
    frequency_hz: np.ndarray
    H: np.ndarray
    sigma: np.ndarray


@dataclass(frozen=True)
class ExtractedMode:
    """A mode extracted from the FRFs (``shape``: station -> real component, empty when not resolved)."""

    frequency_hz: float
    uncertainty_hz: float
    damping_ratio: float
    shape: dict
    band_hz: tuple[float, float]
    reduced_chi2: float


def _read_csv(path: Path, where: str):
    if not path.is_file():
        raise DefinitionError(str(path), None, f"file not found (named in {where}.file)")
    rows = []
    for lineno, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = [p.strip() for p in s.split(",")]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            if not rows and parts[0].lower().startswith("frequency"):
                if [p.lower() for p in parts[1:3]] != ["real", "imag"]:
                    raise DefinitionError(str(path), f"line {lineno}", "columns must be frequency_hz, real, imag"
                                          "[, coherence]") from None
                continue
            raise DefinitionError(str(path), f"line {lineno}", f"not a number in {s!r}") from None
        if len(vals) not in (3, 4):
            raise DefinitionError(str(path), f"line {lineno}", f"expected 3 or 4 columns (frequency_hz, real, imag"
                                  f"[, coherence]), got {len(vals)}")
        if not all(math.isfinite(v) for v in vals):
            raise DefinitionError(str(path), f"line {lineno}", "non-finite value")
        rows.append(vals)
    if len(rows) < 16:
        raise DefinitionError(str(path), None, f"{len(rows)} lines: too few for an FRF (at least 16)")
    if len({len(r) for r in rows}) > 1:
        raise DefinitionError(str(path), None, "every line must have the same number of columns")
    a = np.array(rows)
    if np.any(a[:, 0] <= 0) or np.any(np.diff(a[:, 0]) <= 0):
        raise DefinitionError(str(path), "frequency_hz", "frequencies must be positive and increasing")
    if a.shape[1] == 4 and (np.any(a[:, 3] <= 0) or np.any(a[:, 3] > 1)):
        raise DefinitionError(str(path), "coherence", "coherence must be in (0, 1]")
    return a


def read_channels(file: str, base: Path, raw) -> tuple[FrfChannel, ...]:
    """The ``[[frf]]`` tables of a dataset (``file``: the dataset file, ``base``: its folder)."""
    if not isinstance(raw, list) or not raw:
        raise DefinitionError(file, "frf", "must be a list of [[frf]] tables")
    keys = {"force", "response", "quantity", "file", "noise_relative", "averages"}
    out = []
    for i, c in enumerate(raw):
        w = f"frf[{i}]"
        if not isinstance(c, dict):
            raise DefinitionError(file, w, "must be a table")
        for k in c:
            if k not in keys:
                raise DefinitionError(file, f"{w}.{k}", f"unknown key (allowed: {', '.join(sorted(keys))})")
        for k in ("force", "response", "quantity", "file"):
            if not isinstance(c.get(k), str) or not c[k]:
                raise DefinitionError(file, f"{w}.{k}", "missing required field (a string)")
        if c["quantity"] not in QUANTITIES:
            raise DefinitionError(file, f"{w}.quantity", f"must be one of {', '.join(QUANTITIES)}, got "
                                  f"{c['quantity']!r}")
        a = _read_csv(base / c["file"], w)
        f = a[:, 0]
        iw = 2j * np.pi * f
        H = (a[:, 1] + 1j * a[:, 2]) / iw ** QUANTITIES[c["quantity"]]
        nr, n_avg = c.get("noise_relative"), c.get("averages")
        if n_avg is not None:
            if isinstance(n_avg, bool) or not isinstance(n_avg, int) or n_avg < 1:
                raise DefinitionError(file, f"{w}.averages", f"must be an integer >= 1, got {n_avg!r}")
            if a.shape[1] < 4:
                raise DefinitionError(file, f"{w}.averages", f"needs a coherence column in {c['file']}")
            g2 = np.minimum(a[:, 3], 0.9999)
            rel = np.sqrt((1 - g2) / (n_avg * g2))
        elif nr is not None:
            if isinstance(nr, bool) or not isinstance(nr, (int, float)) or not 0 < nr < 1:
                raise DefinitionError(file, f"{w}.noise_relative", f"must be a number in (0, 1), got {nr!r}")
            rel = np.full(f.size, float(nr))
        else:
            raise DefinitionError(file, f"{w}.noise_relative", "missing: give noise_relative, or averages with a "
                                  "coherence column (the extracted frequencies' uncertainty comes from it)")
        out.append(FrfChannel(c["force"], c["response"], c["quantity"], str(base / c["file"]), f, H,
                              rel * np.abs(H)))
    f0 = out[0].frequency_hz
    for i, ch in enumerate(out[1:], 1):
        if ch.frequency_hz.shape != f0.shape or not np.allclose(ch.frequency_hz, f0, rtol=1e-9, atol=0):
            raise DefinitionError(file, f"frf[{i}].file", "every channel must be on the same frequency grid")
    return tuple(out)


def _shape_station(channels):
    """Per channel the station whose component its residue measures, or None (no common station)."""
    forces = {c.force for c in channels}
    responses = {c.response for c in channels}
    if len(forces) == 1:
        st = [c.response for c in channels]
    elif len(responses) == 1:
        st = [c.force for c in channels]
    else:
        return None
    return st if len(set(st)) >= 2 else None


def _fit_peak(w, Hs, rel, wp, zeta0):
    """One mode common to the channels plus per-channel residual terms, on the band ``w`` (rad/s); ``rel``:
    relative line noise. Weighted first by the measured ``|H|``, then once more by the fitted one (noise that
    raises a line would otherwise lower its weight: a bias of the order of the frequency's sigma)."""
    n_ch = Hs.shape[0]
    sig = rel * np.maximum(np.abs(Hs), 1e-300)

    def design(p):
        wn, z = np.exp(p)
        x = (w - wp) / wp
        b = np.column_stack([1.0 / (wn**2 - w**2 + 2j * z * wn * w), np.ones_like(w), x, x * x])
        return b

    def solve(p):
        B = design(p)
        coef, res = [], []
        for c in range(n_ch):
            Bw = B / sig[c][:, None]
            yw = Hs[c] / sig[c]
            x = np.linalg.lstsq(Bw, yw, rcond=None)[0]
            coef.append(x)
            r = yw - Bw @ x
            res.append(np.concatenate([r.real, r.imag]) * math.sqrt(2))  # sigma is the complex (|.|) one
        return np.concatenate(res), np.array(coef)

    p0 = np.log([wp, max(zeta0, 1e-4)])
    sol = least_squares(lambda p: solve(p)[0], p0, x_scale=[1e-3, 0.3], method="lm")
    _, coef = solve(sol.x)
    sig = rel * np.maximum(np.abs(coef @ design(sol.x).T), 1e-300)
    sol = least_squares(lambda p: solve(p)[0], sol.x, x_scale=[1e-3, 0.3], method="lm")
    r, coef = solve(sol.x)
    dof = max(r.size - 2 - 8 * n_ch, 1)
    red = float(r @ r) / dof
    J = sol.jac
    try:
        cov = np.linalg.inv(J.T @ J) * max(red, 1.0)
    except np.linalg.LinAlgError:
        return None
    wn, z = np.exp(sol.x)
    return wn, z, math.sqrt(max(cov[0, 0], 0.0)) * wn, coef[:, 0], red


def extract_modes(channels: tuple[FrfChannel, ...]) -> tuple[ExtractedMode, ...]:
    """Modes shown by the FRFs (module docstring); sorted by frequency."""
    f = channels[0].frequency_hz
    w = 2 * np.pi * f
    Hs = np.array([c.H for c in channels])
    sig = np.array([np.maximum(c.sigma, 1e-300) for c in channels])
    rel = sig / np.maximum(np.abs(Hs), 1e-300)
    ind = np.sum(np.abs(Hs) ** 2 / np.max(np.abs(Hs) ** 2, axis=1, keepdims=True), axis=0)
    logi = np.log(ind)
    peaks, _ = find_peaks(logi, prominence=2 * math.log(PEAK_PROMINENCE))
    snr = np.max(np.abs(Hs) / sig, axis=0)
    peaks = [p for p in peaks if snr[p] >= MIN_SNR and 0 < p < f.size - 1]
    stations = _shape_station(channels)
    out = []
    for k, p in enumerate(peaks):
        half = ind[p] / 2
        lo = p
        while lo > 0 and ind[lo] > half:
            lo -= 1
        hi = p
        while hi < f.size - 1 and ind[hi] > half:
            hi += 1
        bw = max(f[hi] - f[lo], 2 * (f[1] - f[0]))
        zeta0 = bw / (2 * f[p])
        a = f[p] - BAND_WIDTHS * bw
        b = f[p] + BAND_WIDTHS * bw
        if k > 0:
            a = max(a, 0.5 * (f[peaks[k - 1]] + f[p]))
        if k + 1 < len(peaks):
            b = min(b, 0.5 * (f[peaks[k + 1]] + f[p]))
        band = (f >= a) & (f <= b)
        if band.sum() < 8:
            continue
        fit = _fit_peak(w[band], Hs[:, band], rel[:, band], w[p], zeta0)
        if fit is None:
            continue
        wn, z, s_wn, A, red = fit
        fn = wn / (2 * np.pi)
        if not (f[band][0] < fn < f[band][-1]) or not 0 < z < MAX_FIT_ZETA:
            continue
        shape = {}
        if stations is not None:
            ref = A[np.argmax(np.abs(A))]
            comp = (A * np.exp(-1j * np.angle(ref))).real
            shape = {s: float(v / np.abs(comp).max()) for s, v in zip(stations, comp, strict=True)}
        out.append(ExtractedMode(float(fn), float(s_wn / (2 * np.pi)), float(z), shape,
                                 (float(f[band][0]), float(f[band][-1])), red))
    return tuple(out)

"""Frequency-response estimation and closed-loop algebra.

Conventions (used by every experiment and analysis of rotorcosim):

- An FRF matrix ``H`` has shape ``(n_f, n_out, n_in)``: ``H[k, i, j]`` is output ``i`` per unit of input ``j``
  at ``frequency_hz[k]``.
- A time series sampled at the communication points ``t_k = k * step_size`` responds to
  ``u_k = Re(U exp(j w t_k))`` with ``y_k = Re(Y exp(j w t_k))`` in steady state; ``H = Y / U``. For a
  discrete (sampled) system this is the transfer function evaluated at ``z = exp(j w step_size)``.
- Closed loop, "excitation added to the controller output" (the set-up of Gähler et al. and the HMBTR
  thesis): the actuator command is ``u = -K y + e`` with the plant ``y = G u``. ``G`` is ``(n_out, n_in)``,
  the controller FRF ``K`` is ``(n_in, n_out)`` and maps measured outputs to actuator commands with the
  minus sign of negative feedback *outside* ``K``. Then

  ``T_ye = (I + G K)^-1 G = G (I + K G)^-1``       (measured: response per excitation)
  ``G    = (I - T_ye K)^-1 T_ye``                  (plant recovered from closed-loop data)
  ``S_i  = (I + K G)^-1 = I - K T_ye``              (input sensitivity, seen from the injection point)
  ``S_o  = (I + G K)^-1 = I - T_ye K``              (output sensitivity, disturbance at the sensor)

  Both sensitivities are obtained from the measured ``T_ye`` and the known ``K`` without ``G``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

__all__ = [
    "FrfEstimate",
    "harmonic_fit",
    "h1_estimate",
    "discrete_frf",
    "closed_loop_from_plant",
    "plant_from_closed_loop",
    "input_sensitivity_from_closed_loop",
    "output_sensitivity_from_closed_loop",
    "magnitude_db",
    "phase_deg",
    "peak_magnitude",
    "model_frf",
    "FrfComparison",
    "compare_frf",
]


def _frozen(a, dtype=None) -> np.ndarray:
    a = np.array(a, dtype=dtype, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FrfEstimate:
    """A measured or computed FRF matrix.

    Attributes
    ----------
    frequency_hz : (n_f,) ndarray
        Strictly increasing frequencies [Hz].
    H : (n_f, n_out, n_in) complex ndarray
        Output per unit input, in ``units``.
    coherence : (n_f, n_out, n_in) ndarray
        Coherence (0..1) of each estimate; 1 for a noise-free steady state.
    inputs, outputs : tuple of str
        Connector names of the excited inputs (columns) and measured outputs (rows).
    units : str
        Units of ``H`` (e.g. ``"m/N"``, ``"V/V"``); informational.
    kind : str
        Experiment kind that produced the estimate (``stepped_sine``, ``multisine``, ``model``, ...).
    complete : bool
        False when the experiment failed midway; ``reason`` then says why, and only the points that
        succeeded are held.
    reason : str
        Why the estimate is incomplete ('' when complete).
    settling : tuple of dict
        Stepped sine: per run ``{input, frequency_hz, settle_s, extensions, settled, last_change}`` (the
        settle time used, how often it was doubled, whether the point settled); empty otherwise.
    """

    frequency_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: str = ""
    kind: str = ""
    complete: bool = True
    reason: str = ""
    settling: tuple = ()

    def __post_init__(self):
        f = _frozen(self.frequency_hz, float).reshape(-1)
        H = _frozen(self.H, complex)
        coh = _frozen(self.coherence, float)
        object.__setattr__(self, "frequency_hz", f)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "coherence", coh)
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        shape = (f.size, len(self.outputs), len(self.inputs))
        if H.shape != shape or coh.shape != shape:
            raise ValueError(f"FrfEstimate: H {H.shape} and coherence {coh.shape} must both be {shape}")

    def channel(self, output: str, input: str) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(H, coherence)`` of one (output, input) pair, each of shape ``(n_f,)``."""
        i, j = self.outputs.index(output), self.inputs.index(input)
        return self.H[:, i, j], self.coherence[:, i, j]


def harmonic_fit(
    x: np.ndarray, frequency_hz: float, step_size: float, *, start_index: int = 0, trend: bool = False
):
    """Least-squares fit of ``x_k = Re(X exp(j w t_k)) + c [+ d k]`` over a window.

    Over an integer number of periods this is the classical correlation with sin and cos (the two
    regressors are then orthogonal); least squares keeps it exact when the window is an integer number of
    periods only to within one sample.

    Parameters
    ----------
    x : (n,) or (n, m) ndarray
        Samples at ``t_k = (start_index + k) * step_size`` [s].
    frequency_hz : float
        Frequency of the harmonic [Hz].
    step_size : float
        Sample interval [s].
    start_index : int, keyword-only
        Global index of ``x[0]`` so that the phase refers to ``t = 0``.
    trend : bool, keyword-only
        Also fit a straight line, so that a slow drift of the level does not leak into ``X`` (a ramp is
        not orthogonal to sin over whole periods).

    Returns
    -------
    amplitude : complex or (m,) complex ndarray
        ``X``, the complex amplitude (peak value, phase relative to ``cos(w t)``).
    fraction : float or (m,) ndarray
        Share of the signal power (level and trend removed) explained by the harmonic, 0..1: the
        "harmonic coherence" of a stepped-sine point; a transient, noise or distortion lowers it.
    """
    x = np.asarray(x, dtype=float)
    squeeze = x.ndim == 1
    X2 = x.reshape(x.shape[0], -1)
    k = start_index + np.arange(X2.shape[0])
    wt = 2.0 * np.pi * frequency_hz * step_size * k
    columns = [np.cos(wt), np.sin(wt), np.ones_like(wt)]
    if trend:
        columns.append(np.linspace(-1.0, 1.0, wt.size))
    R = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(R, X2, rcond=None)
    amplitude = coef[0] - 1j * coef[1]
    fitted = R[:, :2] @ coef[:2]
    # The share is of the power left once the level (and the trend) are removed.
    ac = X2 - R[:, 2:] @ coef[2:]
    power = np.sum(ac**2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        fraction = np.where(power > 0, np.sum(fitted**2, axis=0) / power, 0.0)
    fraction = np.clip(fraction, 0.0, 1.0)
    if squeeze:
        return complex(amplitude[0]), float(fraction[0])
    return amplitude, fraction


def h1_estimate(
    u: np.ndarray, y: np.ndarray, *, fs: float, nperseg: int, window="hann", noverlap: int | None = None
):
    """H1 estimator ``Suy / Suu`` and the ordinary coherence (Welch averaging, scipy.signal).

    With ``window="boxcar"``, ``noverlap=0`` and ``nperseg`` equal to the period of a periodic excitation
    in steady state, every bin is exact (no leakage).

    Parameters
    ----------
    u : (n,) ndarray
        Input samples.
    y : (n,) or (n, n_out) ndarray
        Output samples.
    fs : float, keyword-only
        Sample rate [Hz].
    nperseg : int, keyword-only
        Segment length [samples].
    window, noverlap : keyword-only
        As in :func:`scipy.signal.csd`.

    Returns
    -------
    frequency_hz : (n_bins,) ndarray
    H : (n_bins,) or (n_bins, n_out) complex ndarray
    coherence : same shape as ``H``
    """
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    kw = dict(fs=fs, window=window, nperseg=nperseg, noverlap=noverlap, detrend=False)
    f, Suu = signal.welch(u, **kw)
    Y = y if y.ndim == 2 else y[:, None]
    H = np.empty((f.size, Y.shape[1]), complex)
    coh = np.empty((f.size, Y.shape[1]))
    for i in range(Y.shape[1]):
        # csd(x, y) is E[conj(X) Y]: the cross spectrum from input to output.
        _, Suy = signal.csd(u, Y[:, i], **kw)
        _, Syy = signal.welch(Y[:, i], **kw)
        with np.errstate(invalid="ignore", divide="ignore"):
            H[:, i] = Suy / Suu
            coh[:, i] = np.abs(Suy) ** 2 / (Suu * Syy)
    coh = np.nan_to_num(np.clip(coh, 0.0, 1.0))
    if y.ndim == 1:
        return f, H[:, 0], coh[:, 0]
    return f, H, coh


def discrete_frf(system, frequency_hz, step_size: float) -> np.ndarray:
    """FRF of a discrete-time LTI system at ``z = exp(j 2 pi f step_size)``.

    Parameters
    ----------
    system : control.LTI or tuple (A, B, C, D)
        Discrete-time system with sample time ``step_size``.
    frequency_hz : (n_f,) array_like
        Frequencies [Hz].
    step_size : float
        Sample time [s].

    Returns
    -------
    H : (n_f, n_out, n_in) complex ndarray
    """
    f = np.atleast_1d(np.asarray(frequency_hz, float))
    z = np.exp(2j * np.pi * f * step_size)
    if isinstance(system, tuple):
        A, B, C, D = (np.atleast_2d(np.asarray(m, float)) for m in system)
        eye = np.eye(A.shape[0])
        return np.stack([C @ np.linalg.solve(zk * eye - A, B) + D for zk in z])
    import control

    resp = control.frequency_response(system, 2 * np.pi * f, squeeze=False)
    return np.moveaxis(np.asarray(resp.complex), -1, 0)


def _eye_like(M: np.ndarray, n: int) -> np.ndarray:
    return np.broadcast_to(np.eye(n), (M.shape[0], n, n))


def closed_loop_from_plant(G: np.ndarray, K: np.ndarray) -> np.ndarray:
    """``T_ye = (I + G K)^-1 G`` for ``u = -K y + e`` (see module docstring). Shapes as there."""
    G, K = np.asarray(G, complex), np.asarray(K, complex)
    return np.linalg.solve(_eye_like(G, G.shape[1]) + G @ K, G)


def plant_from_closed_loop(T_ye: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Plant FRF ``G = (I - T_ye K)^-1 T_ye`` from the closed-loop FRF and the known controller FRF.

    Parameters
    ----------
    T_ye : (n_f, n_out, n_in) complex ndarray
        Measured response at the sensors per excitation added to the controller output.
    K : (n_f, n_in, n_out) complex ndarray
        Controller FRF (sensor signal to actuator command, negative feedback outside ``K``).

    Returns
    -------
    G : (n_f, n_out, n_in) complex ndarray
    """
    T, K = np.asarray(T_ye, complex), np.asarray(K, complex)
    _check_loop_shapes(T, K)
    return np.linalg.solve(_eye_like(T, T.shape[1]) - T @ K, T)


def input_sensitivity_from_closed_loop(T_ye: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Input sensitivity ``S_i = (I + K G)^-1 = I - K T_ye``, shape ``(n_f, n_in, n_in)``.

    ``S_i[k, j, j]`` is the ISO 14839-3 sensitivity of channel ``j``: actuator command per disturbance
    injected at that channel's controller output, all loops closed.
    """
    T, K = np.asarray(T_ye, complex), np.asarray(K, complex)
    _check_loop_shapes(T, K)
    return _eye_like(T, T.shape[2]) - K @ T


def output_sensitivity_from_closed_loop(T_ye: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Output sensitivity ``S_o = (I + G K)^-1 = I - T_ye K``, shape ``(n_f, n_out, n_out)``."""
    T, K = np.asarray(T_ye, complex), np.asarray(K, complex)
    _check_loop_shapes(T, K)
    return _eye_like(T, T.shape[1]) - T @ K


def _check_loop_shapes(T: np.ndarray, K: np.ndarray) -> None:
    if T.ndim != 3 or K.ndim != 3 or K.shape != (T.shape[0], T.shape[2], T.shape[1]):
        raise ValueError(
            f"T_ye must be (n_f, n_out, n_in) and K (n_f, n_in, n_out); got {T.shape}, {K.shape}"
        )


def magnitude_db(H) -> np.ndarray:
    """``20 log10 |H|`` [dB]."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(H))


def phase_deg(H, *, unwrap: bool = True) -> np.ndarray:
    """Phase of ``H`` [deg], unwrapped along the first (frequency) axis by default."""
    ph = np.angle(H)
    return np.degrees(np.unwrap(ph, axis=0) if unwrap else ph)


def peak_magnitude(frequency_hz, H) -> tuple[np.ndarray, np.ndarray]:
    """Peak of ``|H|`` over frequency, per channel.

    Parameters
    ----------
    frequency_hz : (n_f,) ndarray
    H : (n_f, ...) ndarray

    Returns
    -------
    peak : (...) ndarray
        ``max |H|`` in the units of ``H`` (e.g. peak compliance [m/N]).
    frequency_of_peak_hz : (...) ndarray
    """
    mag = np.abs(np.asarray(H))
    idx = np.argmax(mag, axis=0)
    peak = np.take_along_axis(mag, idx[None], axis=0)[0]
    return peak, np.asarray(frequency_hz)[idx]


def model_frf(system, frequency_hz, *, inputs, outputs, units: str = "") -> FrfEstimate:
    """FRF of a python-control LTI model (continuous: at ``s = j w``; discrete: at ``z = exp(j w dt)``).

    Parameters
    ----------
    system : control.LTI
        ``len(outputs) x len(inputs)`` model.
    frequency_hz : (n_f,) array_like
    inputs, outputs : sequence of str, keyword-only
        Connector names of the model's inputs and outputs, in order.
    units : str, keyword-only

    Returns
    -------
    FrfEstimate
        ``kind = "model"``, coherence 1.
    """
    import control

    f = np.asarray(frequency_hz, float)
    resp = control.frequency_response(system, 2 * np.pi * f, squeeze=False)
    H = np.moveaxis(np.asarray(resp.complex), -1, 0)
    return FrfEstimate(f, H, np.ones(H.shape), tuple(inputs), tuple(outputs), units=units, kind="model")


@dataclass(frozen=True, eq=False)
class FrfComparison:
    """Agreement of a measured FRF with a reference on the measured points.

    Attributes
    ----------
    error_db : (n_f, n_out, n_in) ndarray
        ``20 log10 |H / H_ref|`` [dB].
    error_deg : (n_f, n_out, n_in) ndarray
        ``angle(H / H_ref)`` wrapped to (-180, 180] [deg].
    mask : (n_f, n_out, n_in) bool ndarray
        Points counted: coherence above ``coherence_min`` or unknown (NaN).
    max_error_db, max_error_deg : float
        Worst absolute errors over the counted points (NaN if none).
    coherent_share : float
        Share of the points counted.
    """

    error_db: np.ndarray
    error_deg: np.ndarray
    mask: np.ndarray
    max_error_db: float
    max_error_deg: float
    coherent_share: float

    def within(self, *, db: float = 0.5, deg: float = 3.0) -> bool:
        """True when every counted point is within ``db`` and ``deg`` (and at least one is counted)."""
        return bool(self.mask.any() and self.max_error_db <= db and self.max_error_deg <= deg)


def compare_frf(
    measured: FrfEstimate, reference: FrfEstimate, *, coherence_min: float = 0.95
) -> FrfComparison:
    """Compare two FRFs pair by pair (matched by connector names) on the measured frequencies.

    The reference must hold every (output, input) pair of ``measured`` on the same frequency grid
    (evaluate the model with :func:`model_frf` at ``measured.frequency_hz``).
    """
    if measured.frequency_hz.shape != reference.frequency_hz.shape or not np.allclose(
        measured.frequency_hz, reference.frequency_hz, rtol=1e-9, atol=0.0
    ):
        raise ValueError("compare_frf: the reference must be evaluated at the measured frequencies")
    try:
        rows = [reference.outputs.index(o) for o in measured.outputs]
        cols = [reference.inputs.index(i) for i in measured.inputs]
    except ValueError as exc:
        raise ValueError(f"compare_frf: the reference lacks a measured connector ({exc})") from None
    ref = reference.H[:, rows][:, :, cols]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = measured.H / ref
    e_db, e_deg = magnitude_db(ratio), np.degrees(np.angle(ratio))
    # A point without a coherence (NaN: a dataset without that column) counts.
    coh = measured.coherence
    mask = ((coh > coherence_min) | np.isnan(coh)) & np.isfinite(e_db)
    worst = (lambda e: float(np.abs(e[mask]).max())) if mask.any() else (lambda e: float("nan"))
    return FrfComparison(
        e_db, e_deg, mask, worst(e_db), worst(e_deg), float(mask.mean()) if mask.size else 0.0
    )

"""Run-up: a speed ramp with a rotating unbalance force, 1X tracking of the response.

The unbalance ``m e`` [kg m] at the station of ``force_inputs`` gives ``F = m e Omega^2`` [N] with
``Fx = F cos(theta)``, ``Fy = F sin(theta)`` (forward whirl), ``theta = sum Omega h`` integrated from the step
counter. The HMBTR's standard unbalance is 0.03 oz in = 2.16e-5 kg m (``unbalance_oz_in = 0.03``).

Tracking: each output, divided by the force amplitude, is demodulated by ``exp(-j theta)`` and low-passed
with a zero-phase Butterworth filter (4th order, ``tracking_bandwidth_hz``, default half the start speed,
so the 2X image at ``2 Omega`` is suppressed by about 48 dB); twice the result times the force is the
complex 1X amplitude ``A`` with
``y ~ |A| cos(theta + angle(A))``. ``phase_deg`` is therefore the phase of the response relative to the
unbalance force on the first force input, positive when the response leads. The speed is held at its start
and end values for ``settle_s`` so that the start transient and the filter's edges stay out of the ramp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from orchestrator.experiments.runs import Run, RunFailure, check_series

__all__ = [
    "result_frequencies_hz",
    "UnbalanceResponse",
    "max_frequency_hz",
    "plan",
    "excite",
    "reduce",
    "combine",
    "speed_profile",
]


@dataclass(frozen=True, eq=False)
class UnbalanceResponse:
    """1X response vs speed.

    Attributes
    ----------
    speed_hz : (n,) ndarray
        Rotor speed [Hz] (rev/s), increasing.
    response : (n, n_out) complex ndarray
        1X complex amplitude of each output (peak, output units, e.g. m).
    outputs : tuple of str
        Output connector names.
    unbalance_kg_m : float
        Unbalance ``m e`` [kg m] that produced the response.
    complete, reason
        As in :class:`orchestrator.frf.FrfEstimate`.
    """

    speed_hz: np.ndarray
    response: np.ndarray
    outputs: tuple[str, ...]
    unbalance_kg_m: float
    complete: bool = True
    reason: str = ""

    def __post_init__(self):
        for name, dtype in (("speed_hz", float), ("response", complex)):
            a = np.array(getattr(self, name), dtype=dtype, copy=True)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "outputs", tuple(self.outputs))
        if self.response.shape != (self.speed_hz.size, len(self.outputs)):
            raise ValueError(
                f"response must be ({self.speed_hz.size}, {len(self.outputs)}), got {self.response.shape}"
            )

    @property
    def amplitude_m(self) -> np.ndarray:
        """``|response|`` (n, n_out) [m for displacement outputs]."""
        return np.abs(self.response)

    @property
    def phase_deg(self) -> np.ndarray:
        """Unwrapped phase relative to the unbalance force (n, n_out) [deg]."""
        return np.degrees(np.unwrap(np.angle(self.response), axis=0))

    @property
    def force_amplitude_n(self) -> np.ndarray:
        """Unbalance force ``m e (2 pi speed)^2`` (n,) [N]."""
        return self.unbalance_kg_m * (2 * np.pi * self.speed_hz) ** 2


def max_frequency_hz(exp) -> float:
    """Highest 1X frequency, the end speed [Hz]."""
    return exp.settings.speed_stop_hz


def _n_samples(exp, step_size):
    s = exp.settings
    return round((2 * s.settle_s + s.ramp_s) / step_size) + 1


def speed_profile(exp, step_size: float) -> tuple[np.ndarray, np.ndarray]:
    """Speed ``Omega_k`` [rad/s] and angle ``theta_k`` [rad] at every communication point."""
    s = exp.settings
    t = np.arange(_n_samples(exp, step_size)) * step_size
    frac = np.clip((t - s.settle_s) / s.ramp_s, 0.0, 1.0)
    omega = 2 * np.pi * (s.speed_start_hz + frac * (s.speed_stop_hz - s.speed_start_hz))
    theta = np.concatenate([[0.0], np.cumsum(omega[:-1]) * step_size])
    return omega, theta


def plan(exp, step_size: float) -> tuple[Run, ...]:
    """A single run."""
    return (Run(0, "", _n_samples(exp, step_size) - 1),)


def excite(exp, run: Run, step_size: float) -> dict[str, np.ndarray]:
    """Speed connector and unbalance force components."""
    s = exp.settings
    omega, theta = speed_profile(exp, step_size)
    force = s.unbalance_kg_m * omega**2
    scale = {"rad/s": 1.0, "rpm": 60 / (2 * np.pi), "hz": 1 / (2 * np.pi)}[s.speed_units]
    out = {s.speed_input: omega * scale, s.force_inputs[0]: force * np.cos(theta)}
    if len(s.force_inputs) == 2:
        out[s.force_inputs[1]] = force * np.sin(theta)
    return out


def reduce(exp, run: Run, series: dict, step_size: float):
    """Track the 1X component; return ``(speed_hz (points,), response (points, n_out))``."""
    s = exp.settings
    n = run.n_steps + 1
    check_series(series, exp.outputs, n, "run-up")
    omega, theta = speed_profile(exp, step_size)
    bw = s.tracking_bandwidth_hz or s.speed_start_hz / 2
    sos = signal.butter(4, bw, fs=1.0 / step_size, output="sos")
    Y = np.column_stack([np.asarray(series[o], float) for o in exp.outputs])
    # Demodulate the response per unit force: y / F varies slowly (it is the receptance at the current
    # speed), while y itself grows as Omega^2 and a low-pass would bias it where that growth is steep.
    force = s.unbalance_kg_m * omega**2
    z = Y * (np.exp(-1j * theta) / force)[:, None]
    pad = min(n - 1, round(2.0 / (bw * step_size)))
    A = 2 * (
        signal.sosfiltfilt(sos, z.real, axis=0, padlen=pad)
        + 1j * signal.sosfiltfilt(sos, z.imag, axis=0, padlen=pad)
    )
    speeds = np.linspace(s.speed_start_hz, s.speed_stop_hz, s.points)
    t = np.arange(n) * step_size
    t_at = s.settle_s + (speeds - s.speed_start_hz) / (s.speed_stop_hz - s.speed_start_hz) * s.ramp_s
    receptance = np.column_stack(
        [np.interp(t_at, t, A[:, i].real) + 1j * np.interp(t_at, t, A[:, i].imag) for i in range(Y.shape[1])]
    )
    return speeds, receptance * (s.unbalance_kg_m * (2 * np.pi * speeds) ** 2)[:, None]


def combine(exp, runs, parts, step_size: float) -> UnbalanceResponse:
    """The unbalance response (empty and incomplete if the run failed)."""
    part = parts[0]
    if isinstance(part, RunFailure):
        return UnbalanceResponse(
            np.zeros(0),
            np.zeros((0, len(exp.outputs))),
            exp.outputs,
            exp.settings.unbalance_kg_m,
            complete=False,
            reason=part.reason,
        )
    return UnbalanceResponse(part[0], part[1], exp.outputs, exp.settings.unbalance_kg_m)


def result_frequencies_hz(exp, step_size: float) -> np.ndarray:
    """Speeds [Hz] at which the 1X response is reported."""
    s = exp.settings
    return np.linspace(s.speed_start_hz, s.speed_stop_hz, s.points)

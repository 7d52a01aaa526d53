"""Residual between measured FRFs and the model's, and the error metric reported before and after.

The residual of a channel is the *multiplicative* one, ``R = H_meas / H_model``; its complex logarithm
``ln R = ln|H_meas/H_model| + j (phase_meas - phase_model)`` splits into the log-magnitude error [Np]
and the phase error [rad]. The error metric is the coherence-weighted RMS of ``|ln R|`` over all channels
and frequencies: dimensionless, symmetric in over- and under-prediction, and equal to the relative error
for small errors (0.1 means about 10 % / 0.1 rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ERROR_METRIC = "coherence-weighted RMS of |ln(H_measured / H_model)| over channels and frequencies"


@dataclass(frozen=True)
class FrfData:
    """Measured FRFs of several channels on one frequency grid.

    Attributes
    ----------
    frequency_hz : (n_f,) ndarray
    H : (n_f, n_ch) complex ndarray
    coherence : (n_f, n_ch) ndarray
        Ones where the data gave none.
    channels : tuple of (input, output)
        System connector names per column.
    """

    frequency_hz: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    channels: tuple[tuple[str, str], ...]

    def weights(self) -> np.ndarray:
        """Per-point weights ~ 1/variance of an H1 estimate: gamma^2 / (1 - gamma^2), capped at 100 (n_f, n_ch).

        Normalized to mean 1 so that the metric stays an RMS.
        """
        g2 = np.clip(self.coherence, 0.0, 0.99)
        w = g2 / (1.0 - g2)
        return w / w.mean()


@dataclass(frozen=True)
class Residual:
    """Model vs data on the data's grid."""

    frequency_hz: np.ndarray
    log_ratio: np.ndarray  # (n_f, n_ch) complex: ln(H_meas / H_model)
    weights: np.ndarray
    channels: tuple[tuple[str, str], ...]

    @property
    def log_magnitude_error_db(self) -> np.ndarray:
        return 20.0 / np.log(10.0) * self.log_ratio.real

    @property
    def phase_error_deg(self) -> np.ndarray:
        return np.degrees(self.log_ratio.imag)

    @property
    def error(self) -> float:
        return float(np.sqrt(np.sum(self.weights * np.abs(self.log_ratio) ** 2) / self.weights.size))


def log_ratio(measured: np.ndarray, model: np.ndarray) -> np.ndarray:
    """``ln(measured / model)`` with the phase wrapped to (-pi, pi]. Same shape as the inputs."""
    ratio = measured / model
    return np.log(np.abs(ratio)) + 1j * np.angle(ratio)


def residual(data: FrfData, model_H: np.ndarray) -> Residual:
    """Residual of the model's FRFs ``model_H`` (n_f, n_ch) against ``data``."""
    return Residual(data.frequency_hz, log_ratio(data.H, model_H), data.weights(), data.channels)

"""ISO 14839-3 stability margin of AMB systems, and the unbalance / load limits of the design checks.

Sensitivity (the definition used throughout rotorcosim): with the excitation added to the controller output,
``u = -K y + e``, the *input sensitivity* ``S_i = (I + K G)^-1 = I - K T_ye``; its diagonal element
``S_i[j, j]`` is the sensitivity of channel ``j`` seen from its injection point with every loop closed — what
is measured by injecting at one channel's controller output and reading that channel's total command, and
the number ISO 14839-3 grades. (The *output sensitivity* ``(I + G K)^-1``, disturbance at the sensor as in
the HMBTR thesis, eq. 29, is also available; for a SISO loop the two are the same.)

Zones on the peak of ``|S|`` over frequency: A below 3 (9.5 dB), B below 4 (12 dB), C below 5 (14 dB), D
otherwise. A peak exactly at a limit belongs to the worse zone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orchestrator.frf import (
    FrfEstimate,
    closed_loop_from_plant,
    input_sensitivity_from_closed_loop,
    output_sensitivity_from_closed_loop,
    peak_magnitude,
)

__all__ = [
    "ZONE_LIMITS",
    "sensitivity_zone",
    "SensitivityReport",
    "sensitivity_report",
    "sensitivity_from_closed_loop",
    "sensitivity_from_plant",
    "LimitCheck",
    "unbalance_force",
    "unbalance_response_check",
    "actuator_load_check",
]

#: Upper (exclusive) peak-sensitivity limit of each zone; above the last one the zone is D.
ZONE_LIMITS = (("A", 3.0), ("B", 4.0), ("C", 5.0))


def sensitivity_zone(peak: float) -> str:
    """ISO 14839-3 zone of a peak sensitivity (linear, not dB): 'A', 'B', 'C' or 'D'."""
    peak = float(peak)
    if not np.isfinite(peak) or peak < 0:
        raise ValueError(f"peak sensitivity must be a finite number >= 0, got {peak!r}")
    for zone, limit in ZONE_LIMITS:
        if peak < limit:
            return zone
    return "D"


@dataclass(frozen=True, eq=False)
class SensitivityReport:
    """Per-channel sensitivity functions and their ISO 14839-3 grading.

    Attributes
    ----------
    frequency_hz : (n_f,) ndarray
    S : (n_f, n_ch) complex ndarray
        Diagonal sensitivity of each channel.
    channels : tuple of str
    peak : (n_ch,) ndarray
        ``max |S|`` (linear).
    peak_frequency_hz : (n_ch,) ndarray
    zones : tuple of str
    """

    frequency_hz: np.ndarray
    S: np.ndarray
    channels: tuple[str, ...]
    peak: np.ndarray
    peak_frequency_hz: np.ndarray
    zones: tuple[str, ...]

    @property
    def zone(self) -> str:
        """The worst zone over all channels."""
        return max(self.zones)

    def as_dict(self) -> dict:
        """Plain values for JSON output."""
        return {
            "zone": self.zone,
            "channels": [
                {
                    "channel": c,
                    "peak_sensitivity": float(p),
                    "peak_db": float(20 * np.log10(p)),
                    "frequency_hz": float(f),
                    "zone": z,
                }
                for c, p, f, z in zip(
                    self.channels, self.peak, self.peak_frequency_hz, self.zones, strict=True
                )
            ],
        }


def sensitivity_report(frequency_hz, S, channels) -> SensitivityReport:
    """Grade sensitivity functions.

    Parameters
    ----------
    frequency_hz : (n_f,) array_like
    S : (n_f, n_ch, n_ch) or (n_f, n_ch) complex array_like
        Sensitivity matrix (its diagonal is used) or the per-channel functions.
    channels : sequence of str
    """
    S = np.asarray(S, complex)
    if S.ndim == 3:
        S = np.diagonal(S, axis1=1, axis2=2)
    peak, f_peak = peak_magnitude(frequency_hz, S)
    return SensitivityReport(
        np.asarray(frequency_hz, float),
        S,
        tuple(channels),
        peak,
        f_peak,
        tuple(sensitivity_zone(p) for p in peak),
    )


def sensitivity_from_closed_loop(estimate: FrfEstimate, K, *, side: str = "input") -> SensitivityReport:
    """Sensitivity per channel from a closed-loop FRF ``T_ye`` and the known controller FRF.

    Parameters
    ----------
    estimate : FrfEstimate
        ``T_ye``: sensor outputs per excitation added to the controller outputs.
    K : (n_f, n_in, n_out) complex array_like
        Controller FRF at ``estimate.frequency_hz``.
    side : "input" or "output", keyword-only
        Input sensitivity (channels = excited inputs, the ISO number) or output sensitivity (channels =
        sensors).
    """
    if side == "input":
        S = input_sensitivity_from_closed_loop(estimate.H, K)
        channels = estimate.inputs
    elif side == "output":
        S = output_sensitivity_from_closed_loop(estimate.H, K)
        channels = estimate.outputs
    else:
        raise ValueError(f"side must be 'input' or 'output', got {side!r}")
    return sensitivity_report(estimate.frequency_hz, S, channels)


def sensitivity_from_plant(frequency_hz, G, K, *, inputs, outputs, side: str = "input") -> SensitivityReport:
    """Sensitivity per channel from plant and controller FRFs (a model, no measurement).

    Parameters
    ----------
    frequency_hz : (n_f,) array_like
    G : (n_f, n_out, n_in) complex array_like
        Plant: actuator commands to sensor outputs.
    K : (n_f, n_in, n_out) complex array_like
        Controller (negative feedback outside ``K``: ``u = -K y + e``).
    inputs, outputs : sequence of str, keyword-only
        Channel names of the commands and of the sensors.
    side : "input" or "output", keyword-only
    """
    T = closed_loop_from_plant(G, K)
    est = FrfEstimate(frequency_hz, T, np.ones(T.shape), inputs, outputs, kind="model")
    return sensitivity_from_closed_loop(est, K, side=side)


@dataclass(frozen=True, eq=False)
class LimitCheck:
    """Peak of a quantity over speed against a limit.

    Attributes
    ----------
    quantity : str
    limit : float
        In the quantity's units (m, N, ...).
    peak : (n_ch,) ndarray
        Maximum over the speed range per channel.
    peak_speed_hz : (n_ch,) ndarray
    margin : (n_ch,) ndarray
        ``1 - peak / limit`` (negative when the limit is exceeded).
    channels : tuple of str
    """

    quantity: str
    limit: float
    peak: np.ndarray
    peak_speed_hz: np.ndarray
    margin: np.ndarray
    channels: tuple[str, ...]

    @property
    def passed(self) -> bool:
        """True when every channel stays at or below the limit."""
        return bool(np.all(self.peak <= self.limit))


def unbalance_force(speed_hz, *, unbalance_kg_m: float) -> np.ndarray:
    """Rotating unbalance force amplitude ``m e Omega^2`` [N] at ``speed_hz`` [Hz] (rev/s)."""
    return unbalance_kg_m * (2 * np.pi * np.asarray(speed_hz, float)) ** 2


def _check(quantity, speed_hz, values, limit, channels, speed_range_hz) -> LimitCheck:
    speed = np.asarray(speed_hz, float)
    v = np.abs(np.asarray(values))
    v = v.reshape(speed.size, -1)
    if speed_range_hz is not None:
        keep = (speed >= speed_range_hz[0]) & (speed <= speed_range_hz[1])
        if not keep.any():
            raise ValueError(f"no speed in the range {speed_range_hz} Hz")
        speed, v = speed[keep], v[keep]
    if not (np.isfinite(limit) and limit > 0):
        raise ValueError(f"the limit must be a positive number, got {limit!r}")
    names = tuple(channels) if channels is not None else tuple(f"channel {i}" for i in range(v.shape[1]))
    peak, at = peak_magnitude(speed, v)
    return LimitCheck(quantity, float(limit), peak, at, 1.0 - peak / limit, names)


def unbalance_response_check(
    speed_hz,
    amplitude_m,
    *,
    clearance_min_m: float,
    fraction: float = 0.3,
    channels=None,
    speed_range_hz=None,
) -> LimitCheck:
    """Unbalance response against ``fraction * C_min`` (ISO 14839 / API style, the thesis's eq. 28).

    Parameters
    ----------
    speed_hz : (n,) array_like
    amplitude_m : (n,) or (n, n_ch) array_like
        1X amplitude [m] (complex accepted: its modulus is used).
    clearance_min_m : float, keyword-only
        Minimum rotor-stator clearance ``C_min`` [m] (e.g. backup bearing clearance).
    fraction : float, keyword-only
        Allowed share of ``C_min`` (0.3).
    speed_range_hz : (lo, hi), keyword-only
        Operating range to check (default: all speeds given).
    """
    return _check(
        "unbalance response [m]", speed_hz, amplitude_m, fraction * clearance_min_m, channels, speed_range_hz
    )


def actuator_load_check(
    speed_hz, force_n, *, peak_capacity_n: float, channels=None, speed_range_hz=None
) -> LimitCheck:
    """Actuator force amplitude [N] (e.g. the load reacting the unbalance) against the peak load capacity."""
    return _check("actuator load [N]", speed_hz, force_n, peak_capacity_n, channels, speed_range_hz)

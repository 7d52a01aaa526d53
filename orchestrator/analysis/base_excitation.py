"""Rotor on a moving base: harmonic frame translations plus unbalance, co-simulated and monolithic.

The Briend et al. (seed 003) test: the on-board rotor at 1700 rpm with its frame translated harmonically,
``X0 = 15 um cos(2 pi 42.5 t + 57 deg)`` along x and ``Z0 = 15 um cos(2 pi 56.7 t + 91 deg)`` along the
other lateral axis (1.5X and 2X), plus its node-21 unbalance (2.37 g at 57 mm) at 1X. The frame
accelerations ``-w^2 X0`` drive the rotor FMU's ``base.a*`` inputs; the orbit spectra at the probes show the
three lines. The same linear model, discretized exactly at the same step and stepped in numpy, is the
monolithic reference the co-simulation must equal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RPM = 2 * np.pi / 60


@dataclass(frozen=True)
class BaseExcitation:
    """Harmonic frame translations [m] and a rotating unbalance [kg m] at spin ``speed`` [rad/s]."""

    speed: float
    x_amplitude: float = 15e-6
    x_frequency_hz: float = 42.5
    x_phase_deg: float = 57.0
    y_amplitude: float = 15e-6
    y_frequency_hz: float = 56.7
    y_phase_deg: float = 91.0
    unbalance_kg_m: float = 2.37e-3 * 0.057

    def inputs(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """System input arrays at times ``t`` [s]: frame accelerations [m/s^2], unbalance forces [N], speed."""
        wx, wy = 2 * np.pi * self.x_frequency_hz, 2 * np.pi * self.y_frequency_hz
        f = self.unbalance_kg_m * self.speed ** 2
        return {
            "base_ax": -wx ** 2 * self.x_amplitude * np.cos(wx * t + np.radians(self.x_phase_deg)),
            "base_ay": -wy ** 2 * self.y_amplitude * np.cos(wy * t + np.radians(self.y_phase_deg)),
            "unbalance_Fx": f * np.cos(self.speed * t),
            "unbalance_Fy": f * np.sin(self.speed * t),
            "speed": np.full_like(t, self.speed),
        }


def monolithic(model, exc: BaseExcitation, t: np.ndarray, outputs: dict[str, str]) -> dict[str, np.ndarray]:
    """The linear rotor model stepped exactly (ZOH at the step of ``t``) with the inputs held per step.

    ``outputs`` maps result names to model outputs (e.g. ``{"probe15_x": "probe15.x"}``). Row k holds the
    outputs at ``t[k]``, the inputs of ``t[k]`` applied over the following step, as the master does.
    """
    from fmus.rotor.linear import zoh_discretize

    h = float(t[1] - t[0])
    Ad, Bd = zoh_discretize(model.A(exc.speed), model.B, h)
    u_sys = exc.inputs(t)
    names = {"disk2.Fx": "unbalance_Fx", "disk2.Fy": "unbalance_Fy", "base.ax": "base_ax", "base.ay": "base_ay"}
    U = np.zeros((len(t), len(model.inputs)))
    for model_name, sys_name in names.items():
        U[:, model.input_index(model_name)] = u_sys[sys_name]
    X = np.zeros((len(t), model.n_states))
    for k in range(len(t) - 1):
        X[k + 1] = Ad @ X[k] + Bd @ U[k]
    Y = X @ np.asarray(model.C).T
    return {name: Y[:, model.output_index(o)] for name, o in outputs.items()}


def line_amplitudes(t: np.ndarray, y: np.ndarray, frequencies_hz, *, settle_s: float) -> np.ndarray:
    """Amplitudes [same unit as y] of the spectral lines at ``frequencies_hz`` after ``settle_s`` [s].

    Least-squares fit of cos/sin at every line together (exact for lines that are not on FFT bins).
    """
    keep = t >= settle_s
    tt, yy = t[keep], y[keep]
    cols = [np.ones_like(tt)]
    for f in frequencies_hz:
        cols += [np.cos(2 * np.pi * f * tt), np.sin(2 * np.pi * f * tt)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), yy, rcond=None)
    return np.hypot(coef[1::2], coef[2::2])

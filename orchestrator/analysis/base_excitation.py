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


def line_amplitudes(t: np.ndarray, y: np.ndarray, frequencies_hz, *, settle_s: float,
                    trend_order: int = 0) -> np.ndarray:
    """Amplitudes [same unit as y] of the spectral lines at ``frequencies_hz`` after ``settle_s`` [s].

    Least-squares fit of cos/sin at every line together (exact for lines that are not on FFT bins), with a
    polynomial trend of ``trend_order`` in t (0: a constant) taking out a slow motion under the lines.
    """
    keep = t >= settle_s
    tt, yy = t[keep], y[keep]
    tc = tt - tt.mean()
    cols = [tc**k for k in range(trend_order + 1)]
    for f in frequencies_hz:
        cols += [np.cos(2 * np.pi * f * tt), np.sin(2 * np.pi * f * tt)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), yy, rcond=None)
    lines = coef[trend_order + 1:]
    return np.hypot(lines[0::2], lines[1::2])


@dataclass(frozen=True)
class ChirpRoll:
    """Briend et al. Section 3.4: roll of the base about the shaft axis, an exponential chirp.

    ``alpha3(t) = A(t) sin(2 pi phi(t))`` with the instantaneous frequency ``f(t) = f_i k^t``,
    ``k = (f_f/f_i)^(1/T)``, ``phi = f_i (k^t - 1)/ln k`` and the amplitude ``A(t) = A0/(2 pi f(t))^2`` that keeps
    the angular acceleration near ``A0`` [rad/s^2] (1200 deg/s^2). Rates are analytic.
    """

    speed: float
    f_start_hz: float = 10.0
    f_end_hz: float = 125.0
    duration_s: float = 16.0
    a0: float = float(np.radians(1200.0))

    def frequency_hz(self, t):
        """Instantaneous frequency f(t) [Hz]."""
        return self.f_start_hz * (self.f_end_hz / self.f_start_hz) ** (np.asarray(t) / self.duration_s)

    def motion(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll angle [rad], rate [rad/s], acceleration [rad/s^2] at times ``t`` (arrays like ``t``)."""
        t = np.asarray(t, float)
        lk = np.log(self.f_end_hz / self.f_start_hz) / self.duration_s
        f = self.frequency_hz(t)
        A = self.a0 / (2 * np.pi * f) ** 2
        phase = 2 * np.pi * self.f_start_hz * np.expm1(lk * t) / lk
        dA, ddA = -2 * lk * A, 4 * lk**2 * A
        dP, ddP = 2 * np.pi * f, 2 * np.pi * f * lk
        s, c = np.sin(phase), np.cos(phase)
        return (A * s, dA * s + A * dP * c, ddA * s + 2 * dA * dP * c + A * ddP * c - A * dP**2 * s)

    def inputs(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """System inputs for the co-simulation, sampled at the step midpoints (``t + h/2``: the held inputs are then
        second-order accurate) under the names of examples/onboard_rotor."""
        h = float(t[1] - t[0])
        _, w, a = self.motion(t + 0.5 * h)
        return {"base_wz": w, "base_alphaz": a, "speed": np.full_like(t, self.speed)}


def chirp_roll_monolithic(model, chirp: ChirpRoll, t: np.ndarray, outputs: dict[str, str]) -> dict[str, np.ndarray]:
    """The same linear model under the continuous roll, solved by scipy (Radau, rtol 1e-8), at times ``t``.

    The state equation is the FMU's: ``x' = (A(speed) + dA(w_z, alpha_z)) x + B_alphaz alpha_z``, with the
    time-varying roll terms of :mod:`fmus.rotor.moving_base` (independent of the FMU's ETDRK2 stepping).
    """
    from scipy.integrate import solve_ivp

    from fmus.rotor.moving_base import coefficients

    A = model.A(chirp.speed)
    b_alpha = model.B[:, model.input_index("base.alphaz")]

    def rhs(tt, x):
        _, w, a = chirp.motion(tt)
        c, _ = coefficients((0.0, 0.0, w), (0.0, 0.0, a), chirp.speed)
        dA = model.base.state_matrix(c)
        return (A + dA) @ x + b_alpha * a if dA is not None else A @ x + b_alpha * a

    sol = solve_ivp(rhs, (t[0], t[-1]), np.zeros(model.n_states), method="Radau", t_eval=t, rtol=1e-8, atol=1e-14,
                    jac=lambda tt, x: A)
    Y = np.asarray(model.C) @ sol.y
    return {name: Y[model.output_index(o)] for name, o in outputs.items()}

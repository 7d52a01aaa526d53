"""Current-loop dynamics of the power amplifier and the linear amplifier-actuator model.

Each coil current follows the commanded current through a first-order loop of bandwidth
``omega_a = 2 pi f_a`` (thesis eq. 21), with the coil voltage bounded by the supply:

    di/dt = clip(omega_a (i* - i),  (-V_s - R i) / L,  (V_s - R i) / L),
    i*_1 = clip(i_b + k_a u, i_min, i_max),    i*_2 = clip(i_b - k_a u, i_min, i_max).

Over a step with ``i*`` held, the unsaturated solution is the exact exponential
``i(h) = i* + (i0 - i*) exp(-omega_a h)``. Its slope magnitude decreases monotonically, so the exact
solution is used whenever the slope at the start respects the voltage bound over the whole range of
currents crossed; otherwise (slew-rate limited) the ODE is integrated with classical RK4 sub-steps no
longer than ``0.05 / omega_a`` (never forward Euler at the macro step).

:meth:`CurrentLoop.step_with_means` also returns the averages of ``i`` and ``i^2`` over the step (closed form
on the exponential, two extra RK4 states on the sub-steps): the exact mean force over the step.
"""

from __future__ import annotations

import math

import control
import numpy as np

from fmus.amplifier.actuator import coil_inductance, linear_gains
from fmus.amplifier.parameters import AmplifierParameters


def commanded_currents(p: AmplifierParameters, u) -> tuple[np.ndarray, np.ndarray]:
    """Coil current commands ``(i*_1, i*_2)`` [A] for control voltage(s) ``u`` [V], limits applied."""
    ic = p.amplifier_gain * np.asarray(u, dtype=float)
    lo, hi = p.coil_current_min, p.coil_current_max
    # minimum/maximum rather than np.clip: the same result, several times faster on small arrays
    return np.minimum(np.maximum(p.bias_current + ic, lo), hi), np.minimum(
        np.maximum(p.bias_current - ic, lo), hi
    )


class CurrentLoop:
    """The coil-current dynamics of one parameter set, with its constants precomputed (hot loop).

    Parameters
    ----------
    params : AmplifierParameters
    """

    def __init__(self, params: AmplifierParameters):
        self.params = params
        self.omega = 2.0 * math.pi * params.bandwidth_hz  # rad/s
        self.inductance = coil_inductance(params)  # H
        self._v_over_l = params.supply_voltage / self.inductance  # A/s
        self._r_over_l = params.coil_resistance / self.inductance  # 1/s
        self._decay: dict[float, float] = {}
        self._weights: dict[float, tuple[float, float]] = {}

    def _slope(self, i: np.ndarray, target: np.ndarray) -> np.ndarray:
        lo = -self._v_over_l - self._r_over_l * i
        hi = self._v_over_l - self._r_over_l * i
        return np.clip(self.omega * (target - i), lo, hi)

    def step(self, i0: np.ndarray, target: np.ndarray, h: float) -> np.ndarray:
        """Currents [A] after ``h`` [s] from ``i0`` [A] towards the held commands ``target`` [A]."""
        return self._advance(i0, target, h, False, False)[0]

    def step_with_means(self, i0: np.ndarray, target: np.ndarray, h: float, squares: bool = True):
        """Currents after ``h`` [s] and their averages over the step: ``(i(h), mean i, mean i^2)``.

        ``mean i = (1/h) int_0^h i ds`` [A] and ``mean i^2`` [A^2] (same shape as ``i0``), from which the
        average force over the step follows exactly when the displacement is held (the force law is
        linear in ``i`` or in ``i^2`` per electromagnet: :func:`fmus.amplifier.actuator.mean_force`).

        Exponential branch: closed form of ``i(s) = i* + (i0 - i*) e^{-omega s}``::

            mean i   = i* + (i0 - i*) w1,                  w1 = (1 - e^{-omega h}) / (omega h),
            mean i^2 = (mean i)^2 + (i0 - i*)^2 (w2 - w1^2),  w2 = (1 - e^{-2 omega h}) / (2 omega h)

        (the second term is the variance of ``i`` over the step, ``w2 - w1^2 ~ (omega h)^2 / 12``).

        RK4 branch (voltage-limited slew): the integrals ``int i ds`` and ``int i^2 ds`` are two extra
        states of the same RK4 sub-steps (their slopes are ``i`` and ``i^2`` at the four stage points), so
        they carry the sub-steps' own O(dt^4) accuracy; the current itself is stepped exactly as by
        :meth:`step`. ``h = 0``: the means are the present values. ``squares=False`` (the linear force law
        needs only ``mean i``): ``mean i^2`` is not computed and returned as None (the hot loop).
        """
        return self._advance(i0, target, h, True, squares)

    def _mean_weights(self, h: float) -> tuple[float, float]:
        """``(w1, w2 - w1^2)`` of :meth:`step_with_means` for ``h > 0`` (cached per step size)."""
        w = self._weights.get(h)
        if w is None:
            z = self.omega * h
            # expm1: no cancellation when omega h is small (h = Ts/N, omega h ~ 1.7/N)
            w1 = -math.expm1(-z) / z
            w = self._weights.setdefault(h, (w1, -math.expm1(-2.0 * z) / (2.0 * z) - w1 * w1))
        return w

    def _advance(self, i0: np.ndarray, target: np.ndarray, h: float, means: bool, squares: bool):
        decay = self._decay.get(h)
        if decay is None:
            decay = self._decay.setdefault(h, math.exp(-self.omega * h))
        diff = i0 - target
        i_end = target + diff * decay
        mean = mean_sq = None
        if means:
            if h > 0:
                w1, var = self._mean_weights(h)
                mean = target + diff * w1
                if squares:
                    mean_sq = mean * mean + diff * diff * var
            else:
                mean = np.array(i0, dtype=float)
                if squares:
                    mean_sq = i0 * i0
        # Worst-case headroom along the path: the largest |i| crossed lowers the available voltage.
        need = self.omega * np.abs(diff) + self._r_over_l * np.maximum(np.abs(i0), np.abs(target))
        saturated = need > self._v_over_l
        if saturated.any():
            i = i0[saturated].astype(float)
            tg = target[saturated]
            n_sub = max(1, math.ceil(h * self.omega / 0.05))
            dt = h / n_sub
            s1 = np.zeros_like(i)  # sum over sub-steps of i_a + 2 i_b + 2 i_c + i_d (RK4 weights)
            s2 = np.zeros_like(i)  # the same for i^2
            for _ in range(n_sub):
                k1 = self._slope(i, tg)
                i_b = i + 0.5 * dt * k1
                k2 = self._slope(i_b, tg)
                i_c = i + 0.5 * dt * k2
                k3 = self._slope(i_c, tg)
                i_d = i + dt * k3
                k4 = self._slope(i_d, tg)
                if means:
                    s1 += i + 2.0 * i_b + 2.0 * i_c + i_d
                if squares:
                    s2 += i * i + 2.0 * (i_b * i_b) + 2.0 * (i_c * i_c) + i_d * i_d
                i += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            i_end[saturated] = i
            if means and h > 0:
                # (dt / 6) sum / h with dt = h / n_sub
                mean[saturated] = s1 / (6.0 * n_sub)
                if squares:
                    mean_sq[saturated] = s2 / (6.0 * n_sub)
        return i_end, mean, mean_sq


def step_coil_currents(p: AmplifierParameters, i0, target, h: float) -> np.ndarray:
    """Advance coil currents ``i0`` [A] over ``h`` [s] towards the held commands ``target`` [A].

    Returns the currents at the end of the step, same shape as ``i0``.
    """
    return CurrentLoop(p).step(np.asarray(i0, dtype=float), np.asarray(target, dtype=float), h)


def amplifier_ss(p: AmplifierParameters) -> control.StateSpace:
    """Linear continuous model of one amplifier-actuator axis (unsaturated, linearized force law).

    State ``[i_c]`` (control current [A]); inputs ``[u [V], x [m]]``; outputs ``[F [N], i_c [A]]``::

        i_c' = omega_a (k_a u - i_c),    F = k_i i_c - k_x x.

    ``x`` reaches the force without dynamics (direct feedthrough ``D[0, 1] = -k_x > 0``).
    """
    omega = 2.0 * math.pi * p.bandwidth_hz
    k_i, k_x = linear_gains(p)
    return control.ss(
        [[-omega]],
        [[omega * p.amplifier_gain, 0.0]],
        [[k_i], [1.0]],
        [[0.0, -k_x], [0.0, 0.0]],
        inputs=["u", "x"],
        outputs=["F", "i_c"],
        states=["i_c"],
        name="amplifier",
    )


def amplifier_tf(p: AmplifierParameters) -> control.TransferFunction:
    """``T_amp(s) = k_a / (s / omega_a + 1)`` [A/V], control voltage to control current (eq. 21 times k_a)."""
    omega = 2.0 * math.pi * p.bandwidth_hz
    return control.tf([p.amplifier_gain], [1.0 / omega, 1.0])

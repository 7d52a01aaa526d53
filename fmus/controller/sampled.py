"""The sampled controller: the physics behind the controller FMU, independent of any FMI code.

Timing. Samples fall at ``t_k = t0 + k Ts`` (integer counter, never ``t += Ts``), independent of the
communication step. Sample ``k`` reads the sensor volts ``v(t_k) = k_s y(t_k)`` through the ADC, updates
the law ``x[k+1] = Ad x[k] + Bd v[k]`` and produces ``w[k] = Cd x[k] + Dd v[k]``. The output held from
``t_k`` to ``t_{k+1}`` is ``w[k]`` (no delay) or ``w[k-1]`` (one-sample computation delay), through the
DAC. An extra delay of ``d = extra_delay / Ts`` samples (any real ``d >= 0``) shifts that further: with
``D = computation_delay + d = n + a`` (integer ``n``, ``0 <= a < 1``) the output is
``(1 - a) w[k-n] + a w[k-n-1]``, linear interpolation between samples. The excitation is added after the
DAC, continuously: ``u(t) = DAC(w) + exc(t)``.

A sample that falls exactly on a communication point belongs to that point: the output read there uses
the inputs set there (direct feedthrough through ``Dd`` when there is no computation delay).
"""

from __future__ import annotations

import numpy as np

from fmus.controller.converters import quantize
from fmus.controller.laws import controller_channels, controller_discrete_ss
from fmus.controller.parameters import N_CHANNELS, ControllerParameters


class SampledController:
    """Runtime of the controller over ``N_CHANNELS`` channels.

    Inputs (set as attributes, arrays of length ``N_CHANNELS``): ``y`` displacements [m], ``exc``
    excitation voltages [V]. Outputs: :meth:`outputs` -> control voltages [V]; :meth:`sensor_voltages`.
    """

    def __init__(self, params: ControllerParameters, *, start_time: float = 0.0):
        self.params = params
        self.Ad, self.Bd, self.Cd, self.Dd, self.Ts = controller_discrete_ss(params)
        self.idx = np.array(controller_channels(params)) - 1
        self.y = np.zeros(N_CHANNELS)
        self.exc = np.zeros(N_CHANNELS)
        self.x = np.zeros(self.Ad.shape[0])
        m = len(self.idx)
        delay = params.computation_delay + params.extra_delay / self.Ts
        self._n = int(np.floor(delay + 1e-9))
        self._a = max(delay - self._n, 0.0)
        # hist[0] = w[k-1] (newest committed sample), hist[1] = w[k-2], ...
        self.hist = np.zeros((self._n + 2, m))
        self.held = np.zeros(m)  # what the DAC holds since the last committed sample
        self.start_time = float(start_time)
        self.k_next = 0  # index of the next sample not yet committed
        self.time = float(start_time)
        self._eps = 1e-6 * self.Ts

    def reset(self, start_time: float) -> None:
        """Restart the sample clock at ``start_time`` [s] with zero state."""
        self.__init__(self.params, start_time=start_time)

    def _t(self, k: int) -> float:
        return self.start_time + k * self.Ts

    def _adc(self) -> np.ndarray:
        v = self.params.sensor_gain * self.y[self.idx]
        if self.params.quantization:
            v = quantize(v, bits=self.params.adc_bits, full_scale=self.params.adc_range)
        return v

    def _dac(self, w: np.ndarray) -> np.ndarray:
        if self.params.quantization:
            return quantize(w, bits=self.params.dac_bits, full_scale=self.params.dac_range)
        return w

    def _delayed(self, seq) -> np.ndarray:
        """Output from the sample sequence ``seq[0] = w[current], seq[1] = w[current - 1], ...``."""
        n, a = self._n, self._a
        return seq[n] if a == 0.0 else (1.0 - a) * seq[n] + a * seq[n + 1]

    def _commit_sample(self) -> None:
        v = self._adc()
        w = self.Cd @ self.x + self.Dd @ v
        self.x = self.Ad @ self.x + self.Bd @ v
        self.hist[1:] = self.hist[:-1]
        self.hist[0] = w
        self.held = self._delayed(self.hist)
        self.k_next += 1

    def do_step(self, current_time: float, step_size: float) -> None:
        """Advance from ``current_time`` to ``current_time + step_size`` [s] with the inputs held."""
        end = current_time + step_size
        while self._t(self.k_next) < end - self._eps:
            self._commit_sample()
        self.time = end

    def outputs(self) -> np.ndarray:
        """Control voltages [V] (N_CHANNELS,) at the current time; unused channels carry only ``exc``."""
        if abs(self._t(self.k_next) - self.time) <= self._eps:
            # A sample is due now: its output is what the DAC shows at this instant.
            if self._n == 0:
                w_now = self.Cd @ self.x + self.Dd @ self._adc()
                w = w_now if self._a == 0.0 else (1.0 - self._a) * w_now + self._a * self.hist[0]
            else:
                # seq = [w_now, w[k-1], ...]: seq[n] = hist[n-1] for n >= 1, no need for w_now.
                w = (1.0 - self._a) * self.hist[self._n - 1] + self._a * self.hist[self._n]
        else:
            w = self.held
        u = self.exc.copy()
        u[self.idx] += self._dac(w)
        return u

    def sensor_voltages(self) -> np.ndarray:
        """Analog sensor signals ``k_s y`` [V] (N_CHANNELS,)."""
        return self.params.sensor_gain * self.y

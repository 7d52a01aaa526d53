"""The sampled controller: the physics behind the controller FMU, independent of any FMI code.

Timing convention (an ADC/CPU/DAC under the plain FMI 2.0 rule "inputs set before ``doStep(t, h)`` are the
values at ``t``"; docs/fmus.md, controller timing):

1. Sample instants ``t_k = t0 + k Ts`` from an integer counter (``t0`` = start time, ``Ts`` =
   ``sample_period``), independent of the communication step ``h`` (recommended: ``h = Ts / N``).
2. ``do_step(t, h)`` takes, in order, every sample whose instant lies in ``[t, t + h)`` (tolerance
   ``eps = 1e-6 Ts`` on both ends: ``t_k >= t - eps`` and ``t_k < t + h - eps``), each from the inputs
   held during this step: ``v_k = ADC(k_s y)``, ``e_k = exc`` (the excitation is sampled too: digital
   injection, as on the rig's DSP), ``w_k = Cd x_k + Dd v_k``, ``x_{k+1} = Ad x_k + Bd v_k``; the command
   is ``c_k = DAC(w_k + e_k)`` on a channel the law drives and ``c_k = e_k`` on an unused one.
3. The DAC output is delayed by ``D = computation_delay Ts + extra_delay`` [s]: the analog command is
   ``a(s) = c_k`` for ``s`` in ``[t_k + D, t_{k+1} + D)`` and ``a(s) = 0`` before ``t0 + D``.
4. The output read after ``do_step(t, h)`` is the average of ``a(s)`` over ``[t, t + h]``, a weighted sum
   of the few ``c_j`` the interval overlaps; it is 0 before the first step. It does not depend on the
   inputs set after the step (no direct feedthrough): the master can step the controller first and hand
   the amplifier exactly the DAC signal of the step.

For ``h = Ts`` and ``D = (n + a) Ts`` (``0 <= a < 1``) the output after the step from ``t_k`` is
``(1 - a) c_{k-n} + a c_{k-n-1}``; for ``h = Ts / N`` and ``D`` a multiple of ``h`` it is the held DAC value.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.controller.converters import quantize
from fmus.controller.laws import controller_channels, controller_discrete_ss
from fmus.controller.parameters import N_CHANNELS, ControllerParameters
from fmus.errors import DefinitionError

#: Largest ``extra_delay`` accepted, in sample periods (a delay longer than this is not a rig's).
MAX_EXTRA_DELAY_SAMPLES = 10.0
#: Relative tolerance (of ``Ts``) with which a sample instant belongs to a step's start or end.
EPS_REL = 1e-6


def total_delay(params: ControllerParameters) -> float:
    """The DAC delay ``D = computation_delay Ts + extra_delay`` [s], after checking the timing parameters.

    Raises
    ------
    DefinitionError
        ``extra_delay`` negative, not finite or longer than ``MAX_EXTRA_DELAY_SAMPLES`` periods (named).
    """
    Ts, d = params.sample_period, params.extra_delay
    if not math.isfinite(d) or d < 0 or d > MAX_EXTRA_DELAY_SAMPLES * Ts * (1 + 1e-12):
        raise DefinitionError(
            None, "extra_delay",
            f"must be a finite number in [0, {MAX_EXTRA_DELAY_SAMPLES:g} sample_period = "
            f"{MAX_EXTRA_DELAY_SAMPLES * Ts:g} s], got {d!r}")
    return params.computation_delay * Ts + d


def hold_weights(delay: float, Ts: float, t_start: float, t_end: float):
    """Weights of the commands in the average of the delayed DAC signal over ``[t_start, t_end]``.

    Times are relative to ``t0`` [s]. Returns ``[(j, weight)]``: the average is ``sum weight * c_j`` over
    the sample indices ``j >= 0`` whose hold interval ``[j Ts + delay, (j + 1) Ts + delay)`` overlaps the
    step by more than ``eps``; the weights are the overlap lengths divided by ``t_end - t_start``.
    """
    h = t_end - t_start
    eps = EPS_REL * Ts
    out = []
    j = max(int(math.floor((t_start - delay) / Ts)) - 1, 0)
    while j * Ts + delay < t_end - eps:
        lo, hi = max(j * Ts + delay, t_start), min((j + 1) * Ts + delay, t_end)
        if hi - lo >= h - eps:  # the whole step in one hold: exactly the held value
            out.append((j, 1.0))
        elif hi - lo > eps:
            out.append((j, (hi - lo) / h))
        j += 1
    return out


class SampledController:
    """Runtime of the controller over ``N_CHANNELS`` channels (timing in the module docstring).

    Inputs (set as attributes, arrays of length ``N_CHANNELS``): ``y`` displacements [m], ``exc``
    excitation voltages [V]. Outputs: :meth:`outputs` -> analog control voltages [V] averaged over the
    last step; :meth:`sensor_voltages`.
    """

    def __init__(self, params: ControllerParameters, *, start_time: float = 0.0):
        self.params = params
        self.Ad, self.Bd, self.Cd, self.Dd, self.Ts = controller_discrete_ss(params)
        self.delay = total_delay(params)
        self.idx = np.array(controller_channels(params)) - 1
        self.y = np.zeros(N_CHANNELS)
        self.exc = np.zeros(N_CHANNELS)
        self.x = np.zeros(self.Ad.shape[0])
        # Commands c_j of the samples j = k_next - 1, k_next - 2, ... (newest first); older ones are never
        # needed: a step overlaps at most the hold intervals of samples back to (delay + h) / Ts.
        self._depth = int(math.ceil(self.delay / self.Ts)) + 2
        self.hist = np.zeros((self._depth, N_CHANNELS))
        self.start_time = float(start_time)
        self.k_next = 0  # index of the next sample not yet taken
        self.time = float(start_time)
        self._eps = EPS_REL * self.Ts
        self._u = np.zeros(N_CHANNELS)

    def reset(self, start_time: float) -> None:
        """Restart the sample clock at ``start_time`` [s] with zero state."""
        self.__init__(self.params, start_time=start_time)

    def _adc(self) -> np.ndarray:
        v = self.params.sensor_gain * self.y[self.idx]
        if self.params.quantization:
            v = quantize(v, bits=self.params.adc_bits, full_scale=self.params.adc_range)
        return v

    def _dac(self, w: np.ndarray) -> np.ndarray:
        if self.params.quantization:
            return quantize(w, bits=self.params.dac_bits, full_scale=self.params.dac_range)
        return w

    def _take_sample(self) -> None:
        v = self._adc()
        w = self.Cd @ self.x + self.Dd @ v
        self.x = self.Ad @ self.x + self.Bd @ v
        c = self.exc.copy()  # unused channels: the excitation alone, no law, no DAC
        c[self.idx] = self._dac(w + self.exc[self.idx])
        self.hist[1:] = self.hist[:-1]
        self.hist[0] = c
        self.k_next += 1

    def do_step(self, current_time: float, step_size: float) -> None:
        """Advance from ``current_time`` over ``step_size`` [s] with the inputs held.

        Raises
        ------
        DefinitionError
            ``step_size`` not a finite number > 0.
        """
        if not (math.isfinite(step_size) and step_size > 0):
            raise DefinitionError(None, "step_size", f"communication step must be > 0, got {step_size!r}")
        end = current_time + step_size
        n_new = 0
        while self.start_time + (self.k_next + n_new) * self.Ts < end - self._eps:
            n_new += 1
        base = int(math.ceil(self.delay / self.Ts)) + 2
        if base + n_new > self._depth:  # a step longer than Ts: keep every sample it overlaps
            self.hist = np.vstack([self.hist, np.zeros((base + n_new - self._depth, N_CHANNELS))])
            self._depth = base + n_new
        for _ in range(n_new):
            self._take_sample()
        u = np.zeros(N_CHANNELS)
        newest = self.k_next - 1
        for j, wt in hold_weights(self.delay, self.Ts, current_time - self.start_time, end - self.start_time):
            r = newest - j
            if 0 <= r < self._depth:  # j > newest cannot occur (its hold starts after the step)
                u += wt * self.hist[r]
        self._u = u
        self.time = end

    def outputs(self) -> np.ndarray:
        """Control voltages [V] (N_CHANNELS,): the delayed DAC signal averaged over the last step."""
        return self._u.copy()

    def sensor_voltages(self) -> np.ndarray:
        """Analog sensor signals ``k_s y`` [V] (N_CHANNELS,)."""
        return self.params.sensor_gain * self.y

"""Test FMU: what a rig's signal path really does, written for the tests only (not the candidates' code).

Two channels ``u_1, u_2 -> y_1, y_2``: a 2x2 coupling matrix ``m_ij``, then per channel an RC-type low-pass
of cutoff ``cutoff_hz`` (0: none), a lead network ``lead_hz`` (zero at lead_hz, pole at 2 lead_hz; 0: none,
an effect the calibration library has no candidate for), and a transport delay ``delay_s``, read from the
history of the (held) input by linear interpolation. The filters are integrated with 20 RK4 sub-steps per
communication step, the input held over the step.
"""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

SUBSTEPS = 20


class RigSignalPath(Fmi2Slave):
    DEPENDENCIES = {"y_1": ("u_1", "u_2"), "y_2": ("u_1", "u_2")}
    UNITS = {}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m_11, self.m_12, self.m_21, self.m_22 = 1.0, 0.0, 0.0, 1.0
        self.cutoff_hz, self.lead_hz, self.delay_s = 0.0, 0.0, 0.0
        self.u_1 = self.u_2 = 0.0
        self.y_1 = self.y_2 = 0.0
        for name in ("m_11", "m_12", "m_21", "m_22", "cutoff_hz", "lead_hz", "delay_s"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        for name in ("u_1", "u_2"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("y_1", "y_2"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self._rest()

    def _rest(self):
        # At rest (zero) before the first step: the rig starts levitated at the centre.
        self._lp, self._lead = np.zeros(2), np.zeros(2)
        self._hist_t, self._hist_v = [-1e9], [np.zeros(2)]

    def enter_initialization_mode(self):
        self._rest()

    def reset(self):
        self._rest()

    def _rhs(self, state, v):
        lp, lead = state
        w_c = 2 * np.pi * self.cutoff_hz
        d_lp = w_c * (v - lp) if self.cutoff_hz > 0 else np.zeros(2)
        x_in = lp if self.cutoff_hz > 0 else v
        # lead (1 + s/wz) / (1 + s/wp): state q with q' = wp (x_in - q), out = q + (wp/wz)(x_in - q)... see _out
        wp = 4 * np.pi * self.lead_hz
        d_lead = wp * (x_in - lead) if self.lead_hz > 0 else np.zeros(2)
        return d_lp, d_lead

    def _filtered(self, lp, lead, v):
        x_in = lp if self.cutoff_hz > 0 else v
        if self.lead_hz <= 0:
            return x_in
        # (1 + s/wz)/(1 + s/wp) = wp/wz + (1 - wp/wz) / (1 + s/wp); lead = x_in / (1 + s/wp)
        r = 2.0  # wp / wz
        return r * x_in + (1 - r) * lead

    def do_step(self, current_time, step_size):
        if current_time + step_size <= self._hist_t[-1]:
            self._rest()  # time went back: a new run in the same instance
        if self._hist_t[-1] < current_time:
            # The signal at the start of the first step: at rest.
            self._hist_t.append(current_time)
            self._hist_v.append(self._hist_v[-1])
        M = np.array([[self.m_11, self.m_12], [self.m_21, self.m_22]])
        v = M @ np.array([self.u_1, self.u_2])
        dt = step_size / SUBSTEPS
        s = (self._lp, self._lead)
        for _ in range(SUBSTEPS):
            k1 = self._rhs(s, v)
            k2 = self._rhs(tuple(a + 0.5 * dt * b for a, b in zip(s, k1, strict=True)), v)
            k3 = self._rhs(tuple(a + 0.5 * dt * b for a, b in zip(s, k2, strict=True)), v)
            k4 = self._rhs(tuple(a + dt * b for a, b in zip(s, k3, strict=True)), v)
            s = tuple(a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
                      for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=True))
        self._lp, self._lead = s
        out = self._filtered(self._lp, self._lead, v)
        t_end = current_time + step_size
        self._hist_t.append(t_end)
        self._hist_v.append(out)
        if len(self._hist_t) > 2000:
            self._hist_t, self._hist_v = [-1e9] + self._hist_t[-1000:], [np.zeros(2)] + self._hist_v[-1000:]
        t_read = t_end - self.delay_s
        hv = np.array(self._hist_v)
        self.y_1 = float(np.interp(t_read, self._hist_t, hv[:, 0]))
        self.y_2 = float(np.interp(t_read, self._hist_t, hv[:, 1]))
        return True

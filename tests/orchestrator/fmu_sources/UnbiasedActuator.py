"""Test FMU: an electromagnet pair driven without bias current, nonlinear at any amplitude about zero.

Each magnet pulls with ``k i^2``; with no bias the pair gives ``F = k i |i|`` (coil ``+`` for ``i > 0``,
coil ``-`` otherwise). The current follows the voltage through a first-order loop (exact exponential).
About ``u = 0`` the force has no linear part: a pulse twice as large gives four times the force.
"""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

_NAMESPACE_REFS = []  # one per instance: balances pythonfmu 0.7's per-instantiation Py_DECREF of globals()


class UnbiasedActuator(Fmi2Slave):
    """Input ``u`` [V]; output ``F`` [N]."""

    DEPENDENCIES = {"F": ()}
    UNITS = {"u": "V", "F": "N", "k": "N/A2", "gain": "A/V", "bandwidth": "Hz"}

    def __init__(self, **kwargs):
        _NAMESPACE_REFS.append(globals())
        super().__init__(**kwargs)
        self.k, self.gain, self.bandwidth = 2.0, 0.6, 1000.0
        self.u, self.i = 0.0, 0.0
        for name in ("k", "gain", "bandwidth"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("F", causality=Fmi2Causality.output,
                                    getter=lambda: self.k * self.i * abs(self.i)))

    def do_step(self, current_time, step_size):
        decay = math.exp(-2.0 * math.pi * self.bandwidth * step_size)
        self.i = self.gain * self.u + (self.i - self.gain * self.u) * decay
        return True

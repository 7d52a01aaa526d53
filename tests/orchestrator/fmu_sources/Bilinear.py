"""Test FMU: ``y = u1 + u2 + k u1 u2`` read after a one-step delay: linear in each input alone, not jointly.

About ``u1 = u2 = 0`` a pulse on either input alone gives a response proportional to it (the product is
zero), so only exciting both at once reveals the product term.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

_NAMESPACE_REFS = []  # one per instance: balances pythonfmu 0.7's per-instantiation Py_DECREF of globals()


class Bilinear(Fmi2Slave):
    """Inputs ``u1``, ``u2``; output ``y`` = value of ``u1 + u2 + k u1 u2`` over the last step."""

    DEPENDENCIES = {"y": ()}
    UNITS = {"u1": "V", "u2": "V", "y": "V", "k": "1/V"}

    def __init__(self, **kwargs):
        _NAMESPACE_REFS.append(globals())
        super().__init__(**kwargs)
        self.k = 1000.0
        self.u1 = self.u2 = self.y = 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("u1", causality=Fmi2Causality.input))
        self.register_variable(Real("u2", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.y = self.u1 + self.u2 + self.k * self.u1 * self.u2
        return True

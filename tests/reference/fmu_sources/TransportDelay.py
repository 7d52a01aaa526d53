"""Test FMU: a pure transport delay of ``steps`` communication steps on two signals.

Under the FMI 2.0 rule that the inputs set before ``doStep(t, h)`` are the values at ``t``, the outputs
read after that step (the values at ``t + h``) are ``out(t + h) = in(t + h - steps h)``: the input set
``steps - 1`` steps before the current one. ``steps >= 1``, so no output depends on an input set now (no
direct feedthrough).
"""

from collections import deque

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class TransportDelay(Fmi2Slave):
    """``out_k(t) = in_k(t - steps h)``, zero before the delay has elapsed."""

    DEPENDENCIES = {"out_1": (), "out_2": ()}
    UNITS = {"in_1": "m", "in_2": "m", "out_1": "m", "out_2": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.steps = 1
        self.in_1 = self.in_2 = 0.0
        self._buffer = None
        self.register_variable(Integer("steps", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))
        for name in ("in_1", "in_2"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for k in (1, 2):
            self.register_variable(Real(f"out_{k}", causality=Fmi2Causality.output,
                                        getter=lambda k=k: self._output(k)))

    def _history(self):
        if self._buffer is None:
            if int(self.steps) < 1:
                raise ValueError("steps must be >= 1")
            self._buffer = deque([(0.0, 0.0)] * int(self.steps), maxlen=int(self.steps))
        return self._buffer

    def _output(self, k):
        # buffer[0] is the input set steps - 1 steps before the last one: in(t + h - steps h).
        return self._history()[0][k - 1]

    def do_step(self, current_time, step_size):
        self._history().append((self.in_1, self.in_2))
        return True

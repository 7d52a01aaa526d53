"""Test FMU: y = t, but doStep fails once t reaches fail_time.

``discard = False`` raises inside doStep (pythonfmu reports fmi2Error); ``discard = True`` returns False
from doStep (pythonfmu reports fmi2Discard).
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Failing(Fmi2Slave):
    """Source that reports an error (or a discard) from doStep at a known time."""

    DEPENDENCIES = {"y": ()}
    UNITS = {"y": "m", "fail_time": "s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_time = 0.5
        self.discard = False
        self.t = 0.0
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Boolean("discard", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.t))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_time - 1e-12:
            if self.discard:
                return False
            raise RuntimeError(f"deliberate failure at t={current_time}")
        self.t = current_time + step_size
        return True

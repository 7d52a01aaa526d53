"""Test FMU: output y = offset + slope * t at each communication point (no inputs)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Ramp(Fmi2Slave):
    """Source whose exact output lets tests count macro-step delays."""

    DEPENDENCIES = {"y": ()}
    UNITS = {"y": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.slope = 1.0
        self.offset = 0.0
        self.t = 0.0
        self.register_variable(Real("slope", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("offset", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.offset + self.slope * self.t))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t = start_time

    def do_step(self, current_time, step_size):
        self.t = current_time + step_size
        return True

"""Test FMU: y = t until nan_time, then y = NaN."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class NanSource(Fmi2Slave):
    """Source whose output turns NaN at a known time."""

    DEPENDENCIES = {"y": ()}
    UNITS = {"y": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.nan_time = 0.5
        self.t = 0.0
        self.register_variable(Real("nan_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: float("nan") if self.t >= self.nan_time - 1e-12
                                    else self.t))

    def do_step(self, current_time, step_size):
        self.t = current_time + step_size
        return True

"""Test FMU: massless coupling spring, f_a = k (x_b - x_a) on body a and f_b = -f_a on body b."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Spring(Fmi2Slave):
    """Direct-feedthrough element: both forces depend on both displacements."""

    DEPENDENCIES = {"f_a": ("x_a", "x_b"), "f_b": ("x_a", "x_b")}
    UNITS = {"x_a": "m", "x_b": "m", "f_a": "N", "f_b": "N"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = 1.0
        self.x_a, self.x_b = 0.0, 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("x_a", causality=Fmi2Causality.input))
        self.register_variable(Real("x_b", causality=Fmi2Causality.input))
        self.register_variable(Real("f_a", causality=Fmi2Causality.output,
                                    getter=lambda: self.k * (self.x_b - self.x_a)))
        self.register_variable(Real("f_b", causality=Fmi2Causality.output,
                                    getter=lambda: -self.k * (self.x_b - self.x_a)))

    def do_step(self, current_time, step_size):
        return True

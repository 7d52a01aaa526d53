"""Test FMU: discrete integrator x[n+1] = x[n] + h * u[n]; output y = x (no direct feedthrough)."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Accumulator(Fmi2Slave):
    """Forward-Euler accumulator: its exact recurrence makes coupling delays countable."""

    DEPENDENCIES = {"y": ()}
    UNITS = {"u": "m", "y": "m"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x0 = 0.0
        self.x = 0.0
        self.u = 0.0
        self.register_variable(Real("x0", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.x))

    def enter_initialization_mode(self):
        # Start values are set before fmi2EnterInitializationMode: outputs are valid from here on.
        self.x = self.x0

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        self.x = self.x + step_size * self.u
        return True

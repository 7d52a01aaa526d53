"""Test FMU with Integer and Boolean connectors: n_out = 2 n, on_out = not on, y = n if on else -n.

Outputs are computed from the inputs set before the step (held over it), so under Jacobi a system input
given at t_n shows at the system outputs at t_{n+1}.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real


class Switch(Fmi2Slave):
    """Integer/Boolean in, Integer/Boolean/Real out."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n = 0
        self.on = False
        self.n_out = 0
        self.on_out = True
        self.y = 0.0
        self.register_variable(Integer("n", causality=Fmi2Causality.input))
        self.register_variable(Boolean("on", causality=Fmi2Causality.input))
        self.register_variable(Integer("n_out", causality=Fmi2Causality.output))
        self.register_variable(Boolean("on_out", causality=Fmi2Causality.output))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.n_out = 2 * self.n
        self.on_out = not self.on
        self.y = float(self.n if self.on else -self.n)
        return True

"""Test FMU: mass on a spring-damper to ground, driven by force f; exact over a step for constant f.

m x'' + c x' + k x = f. The state is advanced with the matrix exponential of the augmented system
[[A, B], [0, 0]], so the only error of a co-simulation built from it is the coupling (ZOH of f).
"""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from scipy.linalg import expm


class MassSpring(Fmi2Slave):
    """Single-DOF oscillator; outputs x [m] and v [m/s], input f [N]."""

    DEPENDENCIES = {"x": (), "v": ()}
    UNITS = {"f": "N", "x": "m", "v": "m/s", "m": "kg", "k": "N/m", "c": "N.s/m", "x0": "m", "v0": "m/s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.k, self.c = 1.0, 1.0, 0.0
        self.x0, self.v0 = 0.0, 0.0
        self.x, self.v, self.f = 0.0, 0.0, 0.0
        self._cache = (None, None)
        for name in ("m", "k", "c", "x0", "v0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Real("f", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def enter_initialization_mode(self):
        # Start values are set before fmi2EnterInitializationMode: outputs are valid from here on.
        self.x, self.v = self.x0, self.v0

    def exit_initialization_mode(self):
        self.x, self.v = self.x0, self.v0

    def _transition(self, h):
        if self._cache[0] != h:
            aug = np.zeros((3, 3))
            aug[0, 1] = 1.0
            aug[1, :] = [-self.k / self.m, -self.c / self.m, 1.0 / self.m]
            self._cache = (h, expm(aug * h))
        return self._cache[1]

    def do_step(self, current_time, step_size):
        phi = self._transition(step_size)
        z = phi @ np.array([self.x, self.v, self.f])
        self.x, self.v = float(z[0]), float(z[1])
        return True

"""Test FMU standing in for a third-party amplifier-actuator (a kind the project has no linear provider for).

Two axes with the physics of the HMBTR amplifier's linear force law, in the vendor's own names and form:
current loop ``i' = 2 pi f_b (g u - i)`` integrated with RK4 sub-steps (not the exact exponential), force
``F = k_f i + k_s x`` (``k_s > 0``: the magnets' destabilizing stiffness) evaluated when read, so ``F``
depends directly on ``x`` and not on ``u``. Nothing in the orchestrator knows this model.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

_NAMESPACE_REFS = []  # one per instance: balances pythonfmu 0.7's per-instantiation Py_DECREF of globals()
_SUBSTEPS = 20


class AcmeAmplifier(Fmi2Slave):
    """Inputs ``u_k`` [V], ``x_k`` [m]; outputs ``F_k`` [N], ``i_k`` [A] (k = 1, 2)."""

    DEPENDENCIES = {"F_1": ("x_1",), "F_2": ("x_2",), "i_1": (), "i_2": ()}
    UNITS = {"u_1": "V", "u_2": "V", "x_1": "m", "x_2": "m", "F_1": "N", "F_2": "N", "i_1": "A", "i_2": "A",
             "transconductance": "A/V", "bandwidth": "Hz", "force_constant": "N/A", "magnet_stiffness": "N/m"}

    def __init__(self, **kwargs):
        _NAMESPACE_REFS.append(globals())
        super().__init__(**kwargs)
        self.transconductance, self.bandwidth = 1.0, 1000.0
        self.force_constant, self.magnet_stiffness = 1.0, 0.0
        self.u = [0.0, 0.0]
        self.x = [0.0, 0.0]
        self.i = [0.0, 0.0]
        for name in ("transconductance", "bandwidth", "force_constant", "magnet_stiffness"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        for k in range(2):
            self.register_variable(Real(f"u_{k + 1}", causality=Fmi2Causality.input,
                                        getter=lambda k=k: self.u[k], setter=lambda v, k=k: self._set(self.u, k, v)))
            self.register_variable(Real(f"x_{k + 1}", causality=Fmi2Causality.input,
                                        getter=lambda k=k: self.x[k], setter=lambda v, k=k: self._set(self.x, k, v)))
        for k in range(2):
            self.register_variable(Real(f"F_{k + 1}", causality=Fmi2Causality.output,
                                        getter=lambda k=k: self.force_constant * self.i[k]
                                        + self.magnet_stiffness * self.x[k]))
            self.register_variable(Real(f"i_{k + 1}", causality=Fmi2Causality.output,
                                        getter=lambda k=k: self.i[k]))

    @staticmethod
    def _set(array, k, value):
        array[k] = value

    def do_step(self, current_time, step_size):
        import math

        w = 2.0 * math.pi * self.bandwidth
        dt = step_size / _SUBSTEPS
        for k in range(2):
            target = self.transconductance * self.u[k]
            i = self.i[k]
            for _ in range(_SUBSTEPS):
                k1 = w * (target - i)
                k2 = w * (target - (i + 0.5 * dt * k1))
                k3 = w * (target - (i + 0.5 * dt * k2))
                k4 = w * (target - (i + dt * k3))
                i += dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
            self.i[k] = i
        return True

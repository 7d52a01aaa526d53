"""Test FMU with a parameter of each SSP value type: y = gain * (100 * mode + count) * (-1 if flip else 1).

``mode`` is an Integer here; the tests declare it an FMI Enumeration (type ``Mode``, items ``m1`` = 1 ..
``m8`` = 8) in the built FMU's modelDescription, since pythonfmu 0.7 writes no enumerations (FMI moves an
enumeration with fmi2Get/SetInteger, so the slave is the same). Every parameter can be read back from y
(count < 100, mode >= 1, gain > 0). ``y`` is computed when read, so row 0 of a run already shows it.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class Selector(Fmi2Slave):
    """Integer/Enumeration, Boolean and Real parameters folded into one Real output."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = 1
        self.count = 0
        self.flip = False
        self.gain = 1.0
        for var in (Integer("mode", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed),
                    Integer("count", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed),
                    Boolean("flip", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed),
                    Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed)):
            self.register_variable(var)
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=self._y))

    def _y(self):
        return self.gain * (100 * self.mode + self.count) * (-1.0 if self.flip else 1.0)

    def do_step(self, current_time, step_size):
        return True

"""Test FMU for String signals: a String input ``text`` and its length (in characters) as a Real output.

``length`` is computed when read; ``echo`` returns the input unchanged (a String output fed by a String
input, for a chain of String connections).
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real, String


class StrLen(Fmi2Slave):
    """``length = len(text)`` [characters], ``echo = text``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.text = ""
        self.register_variable(String("text", causality=Fmi2Causality.input))
        self.register_variable(Real("length", causality=Fmi2Causality.output, getter=lambda: float(len(self.text))))
        self.register_variable(String("echo", causality=Fmi2Causality.output, getter=lambda: self.text))

    def do_step(self, current_time, step_size):
        return True

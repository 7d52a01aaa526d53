"""Test FMU for String signals: an Integer input ``mode`` named by a String output ``label`` (upper case
while the Boolean input ``shout`` is true).

``label`` is computed when read (row 0 of a run already shows it) from the table :data:`LABELS`; the
labels hold a comma, double quotes and a non-ASCII letter, which a CSV writer has to quote and encode.
"""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, String

#: mode -> label (len 3, 11, 7 characters).
LABELS = {0: "off", 1: 'run, "fast"', 2: "Störung"}


class Labeler(Fmi2Slave):
    """``label = LABELS[mode]`` (``"?"`` for other modes), upper-cased while ``shout``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = 0
        self.shout = False
        self.register_variable(Integer("mode", causality=Fmi2Causality.input))
        self.register_variable(Boolean("shout", causality=Fmi2Causality.input))
        self.register_variable(String("label", causality=Fmi2Causality.output, getter=self._label))

    def _label(self):
        label = LABELS.get(self.mode, "?")
        return label.upper() if self.shout else label

    def do_step(self, current_time, step_size):
        return True

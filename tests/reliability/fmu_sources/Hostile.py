"""Test FMU: y = t, and from ``fail_time`` on doStep misbehaves the way ``mode`` says.

mode: 0 behaves, 1 segfaults (reads address 0), 2 calls exit(3), 3 hangs (sleeps forever), 4 returns NaN,
5 discards (returns False: fmi2Discard), 6 raises (pythonfmu reports fmi2Error). A hanging instance first
creates the file named by the environment variable HOSTILE_HANG_MARKER, if set.
"""

import ctypes
import math
import os
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class Hostile(Fmi2Slave):
    """Source that fails in a chosen way at a chosen time."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = 0
        self.fail_time = 0.5
        self.t = 0.0
        self.value = 0.0
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Real("fail_time", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.value))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t = start_time
        self.value = start_time

    def do_step(self, current_time, step_size):
        if self.mode and current_time >= self.fail_time - 1e-12:
            if self.mode == 1:
                ctypes.string_at(0)
            elif self.mode == 2:
                os._exit(3)
            elif self.mode == 3:
                marker = os.environ.get("HOSTILE_HANG_MARKER")
                if marker:  # tells a test that the hang has begun
                    open(marker, "w").close()
                while True:
                    time.sleep(1.0)
            elif self.mode == 4:
                self.value = math.nan
                return True
            elif self.mode == 5:
                return False
            elif self.mode == 6:
                raise RuntimeError(f"deliberate failure at t={current_time}")
        self.t = current_time + step_size
        self.value = self.t
        return True

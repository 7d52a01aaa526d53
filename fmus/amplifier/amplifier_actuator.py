"""Several amplifier-actuator axes stepped together: the physics behind the amplifier FMU.

State: both coil currents of every axis. Inputs held over a step: control voltage ``u`` [V] and rotor
displacement ``x`` [m] per axis. The force is an algebraic function of the currents and of ``x`` at the
same instant, so it follows a new ``x`` without a step (direct feedthrough of ``x``, not of ``u``).
"""

from __future__ import annotations

import numpy as np

from fmus.amplifier.actuator import actuator_force
from fmus.amplifier.current_loop import CurrentLoop, commanded_currents
from fmus.amplifier.parameters import AmplifierParameters


class AmplifierActuator:
    """``n_axes`` identical amplifier-actuator axes.

    Parameters
    ----------
    params : AmplifierParameters
    n_axes : int
        Number of axes.

    Attributes
    ----------
    i1, i2 : (n_axes,) ndarray
        Coil currents [A] of the ``+x`` and ``-x`` electromagnets; start at the bias current.
    """

    def __init__(self, params: AmplifierParameters, n_axes: int):
        self.params = params
        # Row 0: +x coils, row 1: -x coils; stepped together in one call (the hot loop).
        self.currents = np.full((2, n_axes), params.bias_current)
        self._command = np.empty((2, n_axes))
        self._loop = CurrentLoop(params)

    @property
    def i1(self) -> np.ndarray:
        return self.currents[0]

    @property
    def i2(self) -> np.ndarray:
        return self.currents[1]

    def step(self, u, h: float) -> None:
        """Advance the coil currents over ``h`` [s] with control voltages ``u`` [V] (n_axes,) held."""
        self._command[0], self._command[1] = commanded_currents(self.params, u)
        self.currents = self._loop.step(self.currents, self._command, h)

    def force(self, x) -> np.ndarray:
        """Force [N] (n_axes,) on the rotor at displacements ``x`` [m] (n_axes,), positive towards ``+x``."""
        return actuator_force(self.params, self.currents[0], self.currents[1], x)

    @property
    def control_current(self) -> np.ndarray:
        """``i_c = (i1 - i2) / 2`` [A] per axis."""
        return 0.5 * (self.i1 - self.i2)

"""Several amplifier-actuator axes stepped together: the physics behind the amplifier FMU.

State: both coil currents of every axis. Inputs held over a step: control voltage ``u`` [V] and rotor
displacement ``x`` [m] per axis. The force is an algebraic function of the currents and of ``x`` at the
same instant, so it follows a new ``x`` without a step (direct feedthrough of ``x``, not of ``u``).

Mean force. :meth:`AmplifierActuator.mean_force` is the force averaged over the step just taken,
``(1/h) int F(i_1(s), i_2(s), x) ds`` with ``x`` held: a consumer that holds its force input over its own
step (the rotor) then receives the exact impulse. With ``x`` fixed both force laws are linear in the
currents' first or second powers, so the mean follows exactly from the averages of ``i`` and ``i^2`` over the
step (:meth:`~fmus.amplifier.current_loop.CurrentLoop.step_with_means`: closed form of the exponential
response; on voltage-limited steps the two integrals are extra states of the RK4 sub-steps, O(dt^4) like the
current). Like the force it is evaluated at the present ``x`` (direct feedthrough of ``x``). Before the first
step the averages are the present currents and their squares, so the mean force equals the force.
"""

from __future__ import annotations

import numpy as np

from fmus.amplifier.actuator import actuator_force, mean_force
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
    means, mean_squares : (2, n_axes) ndarray
        Averages over the last step of the coil currents [A] and of their squares [A^2] (rows as
        ``currents``); the present values before the first step. ``mean_squares`` is None with the linear
        force law (which needs only the means).
    """

    def __init__(self, params: AmplifierParameters, n_axes: int):
        self.params = params
        # Row 0: +x coils, row 1: -x coils; stepped together in one call (the hot loop).
        self.currents = np.full((2, n_axes), params.bias_current)
        self._command = np.empty((2, n_axes))
        self._loop = CurrentLoop(params)
        self._squares = params.force_law != "linear"
        self.means = self.currents.copy()
        self.mean_squares = self.currents * self.currents if self._squares else None

    @property
    def i1(self) -> np.ndarray:
        return self.currents[0]

    @property
    def i2(self) -> np.ndarray:
        return self.currents[1]

    def step(self, u, h: float) -> None:
        """Advance the coil currents over ``h`` [s] with control voltages ``u`` [V] (n_axes,) held."""
        self._command[0], self._command[1] = commanded_currents(self.params, u)
        self.currents, self.means, self.mean_squares = self._loop.step_with_means(
            self.currents, self._command, h, self._squares)

    def force(self, x) -> np.ndarray:
        """Force [N] (n_axes,) on the rotor at displacements ``x`` [m] (n_axes,), positive towards ``+x``."""
        return actuator_force(self.params, self.currents[0], self.currents[1], x)

    def mean_force(self, x) -> np.ndarray:
        """Force [N] (n_axes,) averaged over the last step, at displacements ``x`` [m] held over it."""
        sq = (None, None) if self.mean_squares is None else self.mean_squares
        return mean_force(self.params, self.means[0], self.means[1], sq[0], sq[1], x)

    @property
    def control_current(self) -> np.ndarray:
        """``i_c = (i1 - i2) / 2`` [A] per axis."""
        return 0.5 * (self.i1 - self.i2)

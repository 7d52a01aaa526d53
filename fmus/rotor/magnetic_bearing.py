"""Active magnetic bearing (AMB) element of the FE rotor: actuator gains plus a controller transfer function.

Per lateral axis (``x`` and ``y`` alike, each with its own copy of the controller) the loop is

    sensor:      v = k_s q                                  [V], q the node's displacement [m]
    controller:  u = H(s) v + k_d s v                       [V]  (``k_d``: ideal derivative, see below)
    amplifier:   i = -k_a u                                  [A]  (the current opposes the displacement)
    actuator:    F = k_i i - k_x q                           [N]  (``k_x < 0``: negative stiffness)

with the linearized force law of :mod:`fmus.amplifier.actuator` (``F = k_i i_c - k_x x``, ``k_x < 0``).
The bearing's dynamic stiffness is ``K_b(s) = k_i k_a k_s (H(s) + k_d s) + k_x`` [N/m]: independent of the
spin speed, dependent on the frequency. ``H(s)`` (proper, [V/V]) is given as numerator/denominator
polynomials in ``s`` or as PID parameters ``kp + ki / s + kd s / (tf s + 1)``; a PID with ``tf = 0`` has an
ideal derivative, which is exactly a velocity feedback (a damper ``k_i k_a k_s kd`` [N s/m]) and needs no
state.

Exact modes: the controller's states are added to the rotor's equations, not an equivalent stiffness and
damping at one frequency. With a minimal realization ``x_c' = A_c x_c + B_c v``, ``H = C_c (sI - A_c)^-1 B_c
+ D_c`` (:func:`scipy.signal.tf2ss`), the controller state ``x_c`` becomes extra (massless) coordinates of
the second-order system ``M q'' + D q' + K q = f``::

    rows of x_c:    I x_c' - A_c x_c - B_c k_s q = 0              (M = 0, D = I, K = [-B_c k_s, -A_c])
    rows of q:      ... + k_i k_a C_c x_c + (k_i k_a k_s D_c + k_x) q + k_i k_a k_s k_d q' = f

whose first-order form is the rotor's state space augmented with the controller's (the pencil of
:func:`fmus.rotor.modal.first_order_eig` has one infinite eigenvalue per massless coordinate, which are
dropped). :meth:`MagneticBearing.dynamic_stiffness` and :meth:`MagneticBearing.equivalent` give
``K_b(i w)`` and ROSS's equivalent coefficients ``k(w) = Re K_b(i w)``, ``c(w) = Im K_b(i w) / w`` for
comparison (tests/rotor/test_magnetic_bearing.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal


@dataclass(frozen=True)
class MagneticBearing:
    """One AMB at ``node`` acting on ``x`` and ``y`` to ground; SI units.

    Attributes
    ----------
    node : int
    current_gain : float
        ``k_i`` [N/A].
    position_stiffness : float
        ``k_x`` [N/m], <= 0 (negative stiffness of the biased magnet).
    sensor_gain : float
        ``k_s`` [V/m].
    amplifier_gain : float
        ``k_a`` [A/V].
    numerator, denominator : tuple of float
        Proper controller transfer function ``H(s)`` [V/V], descending powers of ``s``.
    derivative_gain : float
        Ideal derivative ``k_d`` [V s/V] (a PID with ``tf = 0``); 0 otherwise.
    name : str
    """

    node: int
    current_gain: float
    position_stiffness: float
    sensor_gain: float
    amplifier_gain: float
    numerator: tuple
    denominator: tuple
    derivative_gain: float = 0.0
    name: str = ""

    @classmethod
    def pid(cls, node, *, current_gain, position_stiffness, kp=0.0, ki=0.0, kd=0.0, tf=0.0,
            sensor_gain=1.0, amplifier_gain=1.0, name=""):
        """AMB with ``H(s) = kp + ki / s + kd s / (tf s + 1)``; ``tf = 0`` gives the ideal derivative."""
        num = np.array([float(kp)])
        den = np.array([1.0])
        if ki:
            num, den = np.polyadd(np.polymul(num, [1.0, 0.0]), [float(ki)]), np.polymul(den, [1.0, 0.0])
        kd_ideal = 0.0
        if kd and tf > 0:
            num, den = (np.polyadd(np.polymul(num, [tf, 1.0]), np.polymul(den, [float(kd), 0.0])),
                        np.polymul(den, [tf, 1.0]))
        elif kd:
            kd_ideal = float(kd)
        return cls(node, float(current_gain), float(position_stiffness), float(sensor_gain),
                   float(amplifier_gain), tuple(num.tolist()), tuple(den.tolist()), kd_ideal, name)

    @property
    def gain(self) -> float:
        """Loop gain ``k_i k_a k_s`` [N/V per V/m = N/m per unit of H]."""
        return self.current_gain * self.amplifier_gain * self.sensor_gain

    def controller_state_space(self):
        """``(A_c, B_c, C_c, D_c)`` of ``H(s)``: shapes (n, n), (n, 1), (1, n), (1, 1); ``n`` may be 0."""
        num, den = np.asarray(self.numerator, float), np.asarray(self.denominator, float)
        if self.n_states == 0:  # a static gain (tf2ss would return a dummy state)
            z = np.zeros((0, 0))
            return z, np.zeros((0, 1)), np.zeros((1, 0)), np.array([[num[-1] / den[-1]]])
        A, B, C, D = signal.tf2ss(num, den)
        return np.atleast_2d(A), B.reshape(-1, 1), C.reshape(1, -1), np.atleast_2d(D)

    @property
    def n_states(self) -> int:
        """Controller states per axis."""
        return int(np.trim_zeros(np.asarray(self.denominator, float), "f").size - 1)

    def dynamic_stiffness(self, s) -> np.ndarray:
        """``K_b(s) = k_i k_a k_s (H(s) + k_d s) + k_x`` [N/m] at complex ``s`` [rad/s] (array_like)."""
        s = np.asarray(s, complex)
        H = np.polyval(self.numerator, s) / np.polyval(self.denominator, s)
        return self.gain * (H + self.derivative_gain * s) + self.position_stiffness

    def equivalent(self, omega) -> tuple[np.ndarray, np.ndarray]:
        """Equivalent stiffness [N/m] and damping [N s/m] at frequencies ``omega`` [rad/s] (> 0)."""
        w = np.asarray(omega, float)
        Kb = self.dynamic_stiffness(1j * w)
        return Kb.real, Kb.imag / w


def augment(M, C, K, dof_x, dof_y, amb: MagneticBearing):
    """Second-order matrices with one AMB's controller states appended (massless coordinates).

    Parameters
    ----------
    M, C, K : (n, n) ndarray
        Mass, damping and stiffness so far (``C`` without the speed-proportional gyroscopic part).
    dof_x, dof_y : int
        Global indices of the AMB node's ``x`` and ``y``.
    amb : MagneticBearing

    Returns
    -------
    M, C, K : (n + 2 n_c, n + 2 n_c) ndarray
        ``n_c`` = :attr:`MagneticBearing.n_states`: the ``x`` axis's states, then the ``y`` axis's.
    """
    Ac, Bc, Cc, Dc = amb.controller_state_space()
    nc = Ac.shape[0]
    n = M.shape[0]
    N = n + 2 * nc
    Mo, Co, Ko = (np.zeros((N, N)) for _ in range(3))
    Mo[:n, :n], Co[:n, :n], Ko[:n, :n] = M, C, K
    g = amb.current_gain * amb.amplifier_gain
    for axis, q in enumerate((dof_x, dof_y)):
        Ko[q, q] += g * amb.sensor_gain * float(Dc[0, 0]) + amb.position_stiffness
        Co[q, q] += g * amb.sensor_gain * amb.derivative_gain
        if nc:
            c = slice(n + axis * nc, n + (axis + 1) * nc)
            Co[c, c] = np.eye(nc)
            Ko[c, c] = -Ac
            Ko[c, q] = -Bc[:, 0] * amb.sensor_gain
            Ko[q, c] += g * Cc[0]
    return Mo, Co, Ko

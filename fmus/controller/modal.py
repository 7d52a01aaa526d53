"""Modal (translation/tilt) coordinates of a two-bearing rotor (HMBTR thesis eqs. 32-39).

Modal coordinates ``q = [x_c, theta]``: translation of the mass centre [m] and tilt [rad]. Distances
are measured from the mass centre along the shaft, positive numbers, DE at ``-L_DE`` and NDE at
``+L_NDE``::

    x_bearings = T q,   T = [[1, -L_AMB_DE], [1, L_AMB_NDE]]          (eq. 32)
    x_sensors  = T_s q, T_s = [[1, -L_S_DE], [1, L_S_NDE]]            (eq. 33)

Bearing forces ``f`` give modal forces ``Q = T^T f`` (force [N], moment [N m]); a modal command ``Q``
is realized by ``f = T^{-T} Q``. The modal controller is therefore ``G_C = T^{-T} G_M T_s^{-1}``
(sensors -> modal -> bearings; the thesis prints the factors as ``T_S^{-1} G_M T^{-T}``, which we
read as this product). With ``G_M = diag(G_xc, G_theta)`` in the order of ``q``.

The negative stiffness of the actuators in modal coordinates is ``K_sx = T^T (k_x I) T`` (eq. 38; the
extracted matrix is garbled). Cancelling it in physical coordinates takes the control voltage
``u_comp = (k_x / (k_a k_i)) x_bearings = (k_x / (k_a k_i k_s)) T T_s^{-1} v`` (v: sensor volts),
which is the ``T_s``, ``K_sx``, ``T``, ``1/(k_a k_i)``, ``1/k_s`` term of eq. 39.
"""

from __future__ import annotations

import numpy as np


def transformation(distance_de: float, distance_nde: float) -> np.ndarray:
    """``[[1, -L_DE], [1, L_NDE]]`` (2, 2): modal ``[x_c, theta]`` to physical ``[x_DE, x_NDE]``."""
    return np.array([[1.0, -float(distance_de)], [1.0, float(distance_nde)]])


def modal_stiffness(k_x: float, T: np.ndarray) -> np.ndarray:
    """Actuator negative stiffness in modal coordinates ``T^T (k_x I) T`` (2, 2) [N/m, N, N m/rad]."""
    return k_x * T.T @ T


def compensation_gain(
    k_x: float, k_a: float, k_i: float, k_s: float, T: np.ndarray, Ts_matrix: np.ndarray
) -> np.ndarray:
    """Static gain (2, 2) [V/V] from sensor volts to the control voltage cancelling ``-k_x x``."""
    return (k_x / (k_a * k_i * k_s)) * T @ np.linalg.inv(Ts_matrix)

"""Force law of a push-pull electromagnet pair (HMBTR thesis eqs. 16-20) and its linearization.

Coil 1 acts across the gap ``g1 = g0 - x`` (``+x`` side), coil 2 across ``g2 = g0 + x``. One
electromagnet (horseshoe, two poles in series) pulls with (eq. 16)

    F_k = eta cos(pole_angle) mu0 N^2 i_k^2 A_g / (2 g_k + l / mu_r)^2,

and the pair gives ``F = F_1 - F_2`` (eq. 17), positive towards ``+x``. Linearizing about
``i_1 = i_2 = i_b``, ``x = 0`` gives ``F = k_i i_c - k_x x`` with (eqs. 19-20, derating included)

    k_i = 4 c mu0 N^2 A_g i_b / d^2,    k_x = -8 c mu0 N^2 A_g i_b^2 / d^3,    d = 2 g0 + l / mu_r,

``c = eta cos(pole_angle)``; ``k_x < 0`` is the negative stiffness. Arrays broadcast elementwise.
"""

from __future__ import annotations

import math

import numpy as np

from fmus.amplifier.parameters import AmplifierParameters

MU0 = 4e-7 * math.pi  # H/m; the pre-2019 exact value, within 1e-9 of CODATA


def _force_constant(p: AmplifierParameters) -> float:
    """``eta cos(pole_angle) mu0 N^2 A_g`` [N m^2 / A^2]."""
    return p.derating * math.cos(p.pole_angle) * MU0 * p.turns**2 * p.pole_area


def magnetic_length(p: AmplifierParameters, gap) -> np.ndarray:
    """Effective magnetic length ``2 g + l / mu_r`` [m] for air gap(s) ``gap`` [m]."""
    return 2.0 * np.asarray(gap, dtype=float) + p.iron_path_length / p.relative_permeability


def electromagnet_force(p: AmplifierParameters, current, gap) -> np.ndarray:
    """Attractive force of one electromagnet [N] (eq. 16) for coil current(s) [A] and gap(s) [m]."""
    current = np.asarray(current, dtype=float)
    return _force_constant(p) * current**2 / magnetic_length(p, gap) ** 2


def push_pull_force(p: AmplifierParameters, i1, i2, x) -> np.ndarray:
    """Net force on the rotor [N], positive towards ``+x`` (eq. 17).

    Parameters
    ----------
    i1, i2 : array_like
        Coil currents [A] of the ``+x`` and ``-x`` electromagnets.
    x : array_like
        Rotor displacement from the bearing centre [m]; must satisfy ``|x| < g0``.
    """
    x = np.asarray(x, dtype=float)
    return electromagnet_force(p, i1, p.air_gap - x) - electromagnet_force(p, i2, p.air_gap + x)


def theoretical_gains(p: AmplifierParameters) -> tuple[float, float]:
    """``(k_i [N/A], k_x [N/m])`` of the force law at ``i_b``, ``x = 0`` (eqs. 19-20, ``k_x < 0``)."""
    c = _force_constant(p)
    d = float(magnetic_length(p, p.air_gap))
    k_i = 4.0 * c * p.bias_current / d**2
    k_x = -8.0 * c * p.bias_current**2 / d**3
    return k_i, k_x


def linear_gains(p: AmplifierParameters) -> tuple[float, float]:
    """``(k_i, k_x)`` used by the linear law: the overrides when set (non-zero), else the theory."""
    k_i, k_x = theoretical_gains(p)
    return (p.current_gain or k_i), (p.position_stiffness or k_x)


def actuator_force(p: AmplifierParameters, i1, i2, x) -> np.ndarray:
    """Force [N] by the law chosen in ``p.force_law``; the linear law uses ``i_c = (i1 - i2) / 2``."""
    if p.force_law == "linear":
        k_i, k_x = linear_gains(p)
        return k_i * 0.5 * (np.asarray(i1, dtype=float) - np.asarray(i2, dtype=float)) - k_x * np.asarray(x)
    return push_pull_force(p, i1, i2, x)


def mean_force(p: AmplifierParameters, mean_1, mean_2, mean_sq_1, mean_sq_2, x) -> np.ndarray:
    """Average force [N] over a step with ``x`` [m] held, from the coil currents' averages over it.

    With ``x`` fixed the linear law is linear in ``i_1 - i_2`` and the push-pull law is linear in ``i_1^2``
    and ``i_2^2`` (eq. 16: the gaps do not change), so the mean force is the law applied to the means:
    ``k_i (mean i_1 - mean i_2) / 2 - k_x x`` or ``c mean(i_1^2) / d_1^2 - c mean(i_2^2) / d_2^2``.

    Parameters
    ----------
    mean_1, mean_2 : array_like
        Averages of ``i_1``, ``i_2`` over the step [A].
    mean_sq_1, mean_sq_2 : array_like or None
        Averages of ``i_1^2``, ``i_2^2`` over the step [A^2] (used by the push-pull law only).
    x : array_like
        Rotor displacement [m], held over the step.
    """
    if p.force_law == "linear":
        return actuator_force(p, mean_1, mean_2, x)
    x = np.asarray(x, dtype=float)
    c = _force_constant(p)
    return (c * np.asarray(mean_sq_1, dtype=float) / magnetic_length(p, p.air_gap - x) ** 2
            - c * np.asarray(mean_sq_2, dtype=float) / magnetic_length(p, p.air_gap + x) ** 2)


def coil_inductance(p: AmplifierParameters) -> float:
    """Inductance of one coil [H]: the parameter when set, else ``mu0 N^2 A_g / (2 g0 + l / mu_r)``.

    The magnetic-circuit value counts the flux through one pole face linking the ``N`` turns, with both
    gaps of the horseshoe in series; leakage is ignored (no derating).
    """
    if p.coil_inductance > 0:
        return p.coil_inductance
    return MU0 * p.turns**2 * p.pole_area / float(magnetic_length(p, p.air_gap))

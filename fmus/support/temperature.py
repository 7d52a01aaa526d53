"""Time-temperature superposition: shift-factor laws and the kinetic-theory factor (seed 000 eqs. 6-7).

Convention: the modulus at temperature ``T`` and angular frequency ``w`` is the reference-temperature
master curve read at the reduced frequency ``w a_T(T)``, scaled vertically by the kinetic factor::

    E*(w, T) = k_T(T) * E*_ref(w * a_T(T)),      a_T(T_ref) = 1,  a_T > 1 below T_ref (stiffer when cold)

Shift laws (temperatures in K):

- WLF (default; Williams-Landel-Ferry, the standard law for elastomers above their glass transition, which is
  where these supports operate, and the one Ferry tabulates constants for -- e.g. polyisobutylene/butyl):
  ``log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref)``; valid for ``T > T_ref - C2``.
- Arrhenius (for data well above T_g, or a narrow temperature window):
  ``ln a_T = (E_a / R) (1/T - 1/T_ref)`` with activation energy ``E_a`` [J/mol].

Kinetic-theory factor, seed eq. 7 (read literally): ``E(T_r) = E(T_m) T_r/T_m`` for ``T_m >= T_g`` and
``E(T_r) = E(T_m)`` below, with the density ratio taken as 1. Hence ``k_T(T) = T / T_ref`` above ``T_g`` and 1
below (entropy elasticity: the rubbery modulus is proportional to absolute temperature). The seed's prose
calls this factor a horizontal shift and ``a_T`` a vertical one; on a log-log master curve it is the other way
round, and the code follows the equations, not the wording.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GAS_CONSTANT = 8.314462618  # J/(mol K)


@dataclass(frozen=True)
class WLFShift:
    """WLF shift law ``log10 a_T = -C1 (T - T_ref) / (C2 + T - T_ref)``.

    Attributes
    ----------
    c1 : float
        ``C1`` [-].
    c2 : float
        ``C2`` [K].
    reference_temperature : float
        ``T_ref`` [K].
    """

    c1: float
    c2: float
    reference_temperature: float

    law = "wlf"

    def log10_shift(self, temperature) -> np.ndarray:
        """``log10 a_T`` [-] at ``temperature`` [K] (any shape); NaN where ``T <= T_ref - C2``."""
        dt = np.asarray(temperature, dtype=float) - self.reference_temperature
        den = self.c2 + dt
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(den > 0, -self.c1 * dt / den, np.nan)

    def temperature_for_log10_shift(self, log10_shift) -> np.ndarray:
        """Inverse of :meth:`log10_shift`: the temperature [K] at which ``log10 a_T`` has the given value."""
        s = np.asarray(log10_shift, dtype=float)
        # s (C2 + dT) = -C1 dT  ->  dT = -s C2 / (s + C1)
        return self.reference_temperature - s * self.c2 / (s + self.c1)

    def shift_factor(self, temperature) -> np.ndarray:
        """``a_T`` [-] at ``temperature`` [K]."""
        return 10.0 ** self.log10_shift(temperature)

    def to_dict(self) -> dict:
        return {"law": "wlf", "c1": float(self.c1), "c2": float(self.c2)}


@dataclass(frozen=True)
class ArrheniusShift:
    """Arrhenius shift law ``ln a_T = (E_a / R)(1/T - 1/T_ref)``.

    Attributes
    ----------
    activation_energy : float
        ``E_a`` [J/mol].
    reference_temperature : float
        ``T_ref`` [K].
    """

    activation_energy: float
    reference_temperature: float

    law = "arrhenius"

    def log10_shift(self, temperature) -> np.ndarray:
        """``log10 a_T`` [-] at ``temperature`` [K] (any shape, > 0 K)."""
        t = np.asarray(temperature, dtype=float)
        return (
            self.activation_energy
            / (GAS_CONSTANT * np.log(10.0))
            * (1.0 / t - 1.0 / self.reference_temperature)
        )

    def temperature_for_log10_shift(self, log10_shift) -> np.ndarray:
        """Inverse of :meth:`log10_shift` [K]."""
        s = np.asarray(log10_shift, dtype=float)
        return 1.0 / (
            s * GAS_CONSTANT * np.log(10.0) / self.activation_energy + 1.0 / self.reference_temperature
        )

    def shift_factor(self, temperature) -> np.ndarray:
        """``a_T`` [-] at ``temperature`` [K]."""
        return 10.0 ** self.log10_shift(temperature)

    def to_dict(self) -> dict:
        return {"law": "arrhenius", "activation_energy": float(self.activation_energy)}


def kinetic_factor(
    temperature, reference_temperature: float, glass_transition_temperature: float
) -> np.ndarray:
    """Kinetic-theory (entropy elasticity) modulus factor ``k_T`` of seed eq. 7.

    Parameters
    ----------
    temperature : float or ndarray
        Material temperature ``T_m`` [K].
    reference_temperature : float
        ``T_r`` [K] of the master curve.
    glass_transition_temperature : float
        ``T_g`` [K]; below it the factor is 1.

    Returns
    -------
    ndarray
        ``T_m / T_r`` where ``T_m >= T_g``, else 1. Multiplies the master-curve modulus to give the modulus
        at ``T_m``.
    """
    t = np.asarray(temperature, dtype=float)
    return np.where(t >= glass_transition_temperature, t / reference_temperature, 1.0)

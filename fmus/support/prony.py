"""Generalized Maxwell (Prony) series: the viscoelastic material law at the reference temperature.

One spring ``E0`` (equilibrium modulus) in parallel with ``N`` Maxwell units (spring ``E_n`` in series with
a dashpot ``d_n``; relaxation time ``tau_n = d_n / E_n``), seed 000 (Marth et al.) eqs. 2-5::

    E'(w)  = E0 + sum_n E_n w^2 tau_n^2 / (1 + w^2 tau_n^2)     storage modulus
    E''(w) =      sum_n E_n w   tau_n   / (1 + w^2 tau_n^2)     loss modulus
    eta    = E'' / E'                                            loss factor (tan delta)
    E(t)   = E0 + sum_n E_n exp(-t / tau_n)                      relaxation modulus

``w`` is the angular frequency [rad/s]; moduli in Pa, times in s. Everything here is at one temperature;
:mod:`fmus.support.temperature` maps other temperatures onto it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.errors import DefinitionError


@dataclass(frozen=True)
class PronySeries:
    """Generalized Maxwell model ``E0 + sum E_n (i w tau_n) / (1 + i w tau_n)``.

    Attributes
    ----------
    equilibrium_modulus : float
        ``E0`` [Pa], the long-time (static) modulus, >= 0.
    moduli : (N,) ndarray
        Maxwell spring moduli ``E_n`` [Pa], >= 0.
    relaxation_times : (N,) ndarray
        ``tau_n = d_n / E_n`` [s], > 0.
    """

    equilibrium_modulus: float
    moduli: np.ndarray
    relaxation_times: np.ndarray

    @classmethod
    def from_values(
        cls, equilibrium_modulus, moduli, relaxation_times, *, file=None, field: str = "prony"
    ) -> PronySeries:
        """Build a validated series; bad values raise :class:`DefinitionError` naming ``file``/``field``.

        Parameters
        ----------
        equilibrium_modulus : float
            ``E0`` [Pa].
        moduli, relaxation_times : sequence of float, length N
            ``E_n`` [Pa] and ``tau_n`` [s].
        file, field : optional
            Where the values came from, for the error message.
        """
        e0 = _finite_float(equilibrium_modulus, file, f"{field}.equilibrium_modulus")
        en = _finite_array(moduli, file, f"{field}.moduli")
        tn = _finite_array(relaxation_times, file, f"{field}.relaxation_times")
        if en.shape != tn.shape:
            raise DefinitionError(
                file,
                field,
                f"{en.size} moduli but {tn.size} relaxation_times; give one relaxation time per Maxwell term",
            )
        if e0 < 0:
            raise DefinitionError(
                file, f"{field}.equilibrium_modulus", f"equilibrium modulus must be >= 0 Pa, got {e0:g}"
            )
        if np.any(en < 0):
            i = int(np.flatnonzero(en < 0)[0])
            raise DefinitionError(
                file, f"{field}.moduli[{i}]", f"Prony modulus must be >= 0 Pa, got {en[i]:g}"
            )
        if np.any(tn <= 0):
            i = int(np.flatnonzero(tn <= 0)[0])
            raise DefinitionError(
                file, f"{field}.relaxation_times[{i}]", f"relaxation time must be > 0 s, got {tn[i]:g}"
            )
        if e0 + en.sum() <= 0:
            raise DefinitionError(file, field, "all moduli are zero: the material has no stiffness")
        return cls(e0, en, tn)

    @property
    def n_terms(self) -> int:
        return int(self.moduli.size)

    @property
    def instantaneous_modulus(self) -> float:
        """Glassy (t -> 0, w -> inf) modulus ``E0 + sum E_n`` [Pa]."""
        return float(self.equilibrium_modulus + self.moduli.sum())

    @property
    def dashpot_viscosities(self) -> np.ndarray:
        """``d_n = E_n tau_n`` [Pa s], shape (N,)."""
        return self.moduli * self.relaxation_times

    def complex_modulus(self, omega) -> np.ndarray:
        """``E*(w) = E' + i E''`` [Pa] at angular frequencies ``omega`` [rad/s] (any shape)."""
        wt = 1j * np.asarray(omega, dtype=float)[..., None] * self.relaxation_times
        return self.equilibrium_modulus + np.sum(self.moduli * wt / (1.0 + wt), axis=-1)

    def storage_modulus(self, omega) -> np.ndarray:
        """``E'(w)`` [Pa], seed eq. 4."""
        wt2 = (np.asarray(omega, dtype=float)[..., None] * self.relaxation_times) ** 2
        return self.equilibrium_modulus + np.sum(self.moduli * wt2 / (1.0 + wt2), axis=-1)

    def loss_modulus(self, omega) -> np.ndarray:
        """``E''(w)`` [Pa], seed eq. 5."""
        wt = np.asarray(omega, dtype=float)[..., None] * self.relaxation_times
        return np.sum(self.moduli * wt / (1.0 + wt**2), axis=-1)

    def loss_factor(self, omega) -> np.ndarray:
        """``eta = E''/E'`` [-], seed eq. 3."""
        return self.loss_modulus(omega) / self.storage_modulus(omega)

    def relaxation_modulus(self, t) -> np.ndarray:
        """``E(t) = E0 + sum E_n exp(-t/tau_n)`` [Pa] at times ``t`` >= 0 [s] (any shape)."""
        t = np.asarray(t, dtype=float)[..., None]
        return self.equilibrium_modulus + np.sum(self.moduli * np.exp(-t / self.relaxation_times), axis=-1)

    def scaled(self, *, modulus_factor: float = 1.0, time_factor: float = 1.0) -> PronySeries:
        """The series with all moduli times ``modulus_factor`` and all times times ``time_factor``."""
        return PronySeries(
            self.equilibrium_modulus * modulus_factor,
            self.moduli * modulus_factor,
            self.relaxation_times * time_factor,
        )


def _finite_float(value, file, field) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise DefinitionError(file, field, f"expected a number, got {value!r}") from None
    if not np.isfinite(v):
        raise DefinitionError(file, field, f"must be finite, got {v}")
    return v


def _finite_array(values, file, field) -> np.ndarray:
    try:
        a = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise DefinitionError(file, field, f"expected a list of numbers, got {values!r}") from None
    if a.ndim != 1:
        raise DefinitionError(file, field, "expected a flat list of numbers")
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        raise DefinitionError(file, f"{field}[{i}]", f"must be finite, got {a[i]}")
    return a

"""Sea states: regular waves and irregular waves from a JONSWAP spectrum, as sums of wave components.

The wave elevation at the ship's origin (midship on the waterline) is ``eta(t) = sum_k a_k cos(w_k t +
phi_k)`` [m], every component travelling towards ``heading`` [rad] (0 following seas, pi/2 from starboard to
port, pi head seas), the convention of :mod:`fmus.ship.hydrodb`. Long-crested seas: one heading.

JONSWAP spectrum (DNV-RP-C205, eq. 3.5.5)::

    S(w) = A_g 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (wp/w)^4) gamma^exp(-(w - wp)^2 / (2 sigma^2 wp^2))

with ``wp = 2 pi / Tp``, ``sigma = 0.07`` (w <= wp) or ``0.09`` (w > wp) and the normalisation
``A_g = 1 - 0.287 ln(gamma)``, an approximation: ``m0 = Hs^2 / 16`` exactly for ``gamma = 1``
(Pierson-Moskowitz), within 0.25 % for 1 < gamma <= 5 and 1.8 % low at gamma = 7 (measured by quadrature,
``tests/ship/test_waves.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.errors import DefinitionError
from fmus.ship.hydrodb import check_heading


@dataclass(frozen=True)
class WaveComponents:
    """A discretized sea: component amplitudes a (n,) [m], frequencies w (n,) [rad/s], phases phi (n,)
    [rad] and the common heading [rad]."""

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray
    heading: float

    def elevation(self, t) -> np.ndarray:
        """Wave elevation at the origin [m] at times ``t`` [s] (any shape)."""
        t = np.asarray(t, dtype=float)
        return np.sum(self.amplitude * np.cos(np.multiply.outer(t, self.omega) + self.phase), axis=-1)


def _positive(value, field: str, unit: str, file=None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise DefinitionError(file, field, f"must be a number [{unit}], got {value!r}") from exc
    if not (math.isfinite(v) and v > 0):
        raise DefinitionError(file, field, f"must be > 0 [{unit}], got {value!r}")
    return v


@dataclass(frozen=True)
class RegularWave:
    """Regular (monochromatic) wave ``eta = amplitude cos(omega t)`` at the origin.

    Attributes
    ----------
    amplitude : float  [m]
    omega : float  [rad/s]
    heading : float  [rad]
    """

    amplitude: float
    omega: float
    heading: float = math.pi

    def __post_init__(self):
        _positive(self.amplitude, "amplitude", "m")
        _positive(self.omega, "frequency", "rad/s")
        check_heading(self.heading)

    def components(self, *, omega_range: tuple[float, float] | None = None) -> WaveComponents:
        """One component; ``omega_range`` (the database's) raises if the frequency lies outside it."""
        if omega_range is not None and not (omega_range[0] <= self.omega <= omega_range[1]):
            raise DefinitionError(None, "frequency", f"regular wave frequency {self.omega:.6g} rad/s is "
                                  f"outside the hydrodynamic database range [{omega_range[0]:.4g}, "
                                  f"{omega_range[1]:.4g}] rad/s")
        return WaveComponents(np.array([self.amplitude]), np.array([self.omega]), np.zeros(1),
                              float(self.heading))


def jonswap(omega, hs: float, tp: float, *, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP one-sided spectral density S(w) [m^2 s/rad] at ``omega`` [rad/s] (formula in module doc).

    Parameters
    ----------
    omega : array_like  [rad/s]
    hs : float
        Significant wave height [m], > 0.
    tp : float
        Peak period [s], > 0.
    gamma : float, optional
        Peak enhancement factor [-], >= 1.
    """
    hs = _positive(hs, "Hs", "m")
    tp = _positive(tp, "Tp", "s")
    gamma = _positive(gamma, "gamma", "-")
    if gamma < 1:
        raise DefinitionError(None, "gamma", f"must be >= 1, got {gamma}")
    w = np.asarray(omega, dtype=float)
    wp = 2 * math.pi / tp
    out = np.zeros_like(w)
    pos = w > 0
    wq = w[pos]
    sigma = np.where(wq <= wp, 0.07, 0.09)
    peak = gamma ** np.exp(-((wq - wp) ** 2) / (2 * sigma**2 * wp**2))
    out[pos] = ((1 - 0.287 * math.log(gamma)) * 5 / 16 * hs**2 * wp**4 * wq**-5
                * np.exp(-1.25 * (wp / wq) ** 4) * peak)
    return out


@dataclass(frozen=True)
class JonswapSea:
    """Long-crested irregular sea from a JONSWAP spectrum with random phases.

    Attributes
    ----------
    hs : float
        Significant wave height [m].
    tp : float
        Peak period [s].
    heading : float
        Direction the waves travel to [rad].
    gamma : float
        Peak enhancement factor [-] (3.3: North Sea mean).
    seed : int
        Seed of the phase (and frequency jitter) generator: the same seed gives the same sea.
    n_components : int
        Number of wave components.
    """

    hs: float
    tp: float
    heading: float = math.pi
    gamma: float = 3.3
    seed: int = 0
    n_components: int = 200

    def __post_init__(self):
        _positive(self.hs, "Hs", "m")
        _positive(self.tp, "Tp", "s")
        check_heading(self.heading)
        if int(self.n_components) < 1:
            raise DefinitionError(None, "n_components", f"must be >= 1, got {self.n_components}")

    def spectrum(self, omega) -> np.ndarray:
        return jonswap(omega, self.hs, self.tp, gamma=self.gamma)

    def components(self, *, omega_range: tuple[float, float]) -> WaveComponents:
        """Components over ``omega_range`` [rad/s] (the hydrodynamic database's range).

        Equal bins of width ``dw``; each component sits at a random point of its bin (seeded), which keeps
        the record from repeating with period ``2 pi / dw``; ``a_k = sqrt(2 S(w_k) dw)``. Energy outside
        the range is left out: see :meth:`captured_fraction`.
        """
        lo, hi = map(float, omega_range)
        n = int(self.n_components)
        rng = np.random.default_rng(self.seed)
        dw = (hi - lo) / n
        w = lo + dw * (np.arange(n) + rng.uniform(0.0, 1.0, n))
        phase = rng.uniform(0.0, 2 * math.pi, n)
        amp = np.sqrt(2 * self.spectrum(w) * dw)
        return WaveComponents(amp, w, phase, float(self.heading))

    def captured_fraction(self, omega_range: tuple[float, float]) -> float:
        """Fraction of the spectral variance m0 that lies inside ``omega_range``."""
        from scipy.integrate import quad

        total = quad(self.spectrum, 0.0, np.inf, limit=200, points=None)[0]
        inside = quad(self.spectrum, *omega_range, limit=200)[0]
        return inside / total


def sea_state_from_table(table: dict, *, file=None, section: str = "sea_state"):
    """Build a sea state from a TOML-like table (experiment files, parameter sets).

    Keys: ``kind`` = "regular" (``amplitude`` [m], ``omega`` [rad/s]) or "jonswap" (``hs`` [m], ``tp`` [s],
    optional ``gamma``, ``seed``, ``n_components``); ``heading`` [rad] or ``heading_deg`` [deg]
    (default head seas). Errors name ``<section>.<key>``.

    Returns
    -------
    RegularWave or JonswapSea
    """
    def get(key, default=None):
        if key not in table:
            if default is None:
                raise DefinitionError(file, f"{section}.{key}", "missing")
            return default
        return table[key]

    kind = str(get("kind")).strip().lower()
    if "heading_deg" in table:
        deg = check_heading(table["heading_deg"], file=file, field_name=f"{section}.heading_deg")
        heading = math.radians(deg)
    else:
        heading = check_heading(get("heading", math.pi), file=file, field_name=f"{section}.heading")
    try:
        if kind == "regular":
            return RegularWave(get("amplitude"), get("omega"), heading)
        if kind == "jonswap":
            return JonswapSea(get("hs"), get("tp"), heading, gamma=get("gamma", 3.3),
                              seed=int(get("seed", 0)), n_components=int(get("n_components", 200)))
    except DefinitionError as exc:
        raise DefinitionError(file, f"{section}.{exc.field}", exc.message) from exc
    raise DefinitionError(file, f"{section}.kind", f"must be 'regular' or 'jonswap', got {kind!r}")

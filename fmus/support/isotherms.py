"""DMTA isotherms: the measured data a material fit starts from.

CSV format (header row required, one row per measured point, any column order, extra columns ignored)::

    temperature_c,frequency_hz,storage_modulus_pa,loss_factor
    0.0,1.0,3.2e6,0.31
    ...

- ``temperature_c``       isotherm temperature [degC] (converted to K once, here)
- ``frequency_hz``        excitation frequency [Hz], > 0
- ``storage_modulus_pa``  storage modulus E' [Pa], > 0 (convert measured stiffness with seed eq. 8 first,
                          :func:`fmus.support.ring.cylinder_axial_stiffness`)
- ``loss_factor``         tan delta = E''/E' [-], > 0

Rows with the same temperature form one isotherm. Bad input raises :class:`DefinitionError` naming the
file, line and column.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError

COLUMNS = ("temperature_c", "frequency_hz", "storage_modulus_pa", "loss_factor")
CELSIUS_TO_KELVIN = 273.15


@dataclass(frozen=True)
class Isotherms:
    """Measured complex modulus at (temperature, frequency) points.

    Attributes
    ----------
    temperature : (n,) ndarray
        [K].
    frequency : (n,) ndarray
        [Hz].
    storage_modulus : (n,) ndarray
        E' [Pa].
    loss_factor : (n,) ndarray
        eta [-].
    source : str
        File the data came from.
    """

    temperature: np.ndarray
    frequency: np.ndarray
    storage_modulus: np.ndarray
    loss_factor: np.ndarray
    source: str = ""

    @property
    def loss_modulus(self) -> np.ndarray:
        """E'' = eta E' [Pa], shape (n,)."""
        return self.loss_factor * self.storage_modulus

    @property
    def temperatures(self) -> np.ndarray:
        """Distinct isotherm temperatures [K], ascending."""
        return np.unique(self.temperature)

    @property
    def omega(self) -> np.ndarray:
        """Angular frequency [rad/s], shape (n,)."""
        return 2.0 * np.pi * self.frequency


def load_isotherms(path) -> Isotherms:
    """Read and validate an isotherm CSV (format in the module docstring)."""
    path = Path(path)
    try:
        fh = path.open(newline="")
    except FileNotFoundError:
        raise DefinitionError(path, None, "isotherm file not found") from None
    with fh:
        reader = csv.DictReader(fh)
        header = [h.strip() for h in (reader.fieldnames or [])]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise DefinitionError(
                path,
                "header",
                f"missing column(s) {', '.join(missing)}; expected "
                f"{', '.join(COLUMNS)} (got {', '.join(header) or 'no header'})",
            )
        reader.fieldnames = header
        rows = []
        for line, row in enumerate(reader, start=2):
            vals = []
            for col in COLUMNS:
                text = (row.get(col) or "").strip()
                try:
                    v = float(text)
                except ValueError:
                    raise DefinitionError(
                        path, f"line {line}, column {col}", f"expected a number, got {text!r}"
                    ) from None
                if not math.isfinite(v):
                    raise DefinitionError(path, f"line {line}, column {col}", f"must be finite, got {text}")
                if col != "temperature_c" and v <= 0:
                    raise DefinitionError(path, f"line {line}, column {col}", f"must be > 0, got {v:g}")
                vals.append(v)
            rows.append(vals)
    if len(rows) < 2:
        raise DefinitionError(path, None, "need at least two data rows")
    a = np.array(rows)
    if np.any(a[:, 0] + CELSIUS_TO_KELVIN <= 0):
        raise DefinitionError(path, "temperature_c", "temperature below absolute zero")
    return Isotherms(a[:, 0] + CELSIUS_TO_KELVIN, a[:, 1], a[:, 2], a[:, 3], source=str(path))


def save_isotherms(data: Isotherms, path) -> Path:
    """Write ``data`` in the CSV format of this module."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        for row in zip(
            data.temperature - CELSIUS_TO_KELVIN,
            data.frequency,
            data.storage_modulus,
            data.loss_factor,
            strict=True,
        ):
            w.writerow([f"{v:.10g}" for v in row])
    return path


def synthetic_isotherms(
    material, temperatures, frequencies, *, noise: float = 0.0, rng=None, source: str = "synthetic"
) -> Isotherms:
    """Isotherms of a known :class:`~fmus.support.material.Material` (for tests and docs).

    Parameters
    ----------
    material : Material
    temperatures : (m,) array_like
        [K].
    frequencies : (k,) array_like
        [Hz], the same at every temperature.
    noise : float, keyword-only
        Relative standard deviation of multiplicative Gaussian noise on E' and eta.
    rng : numpy.random.Generator, keyword-only
        Required when ``noise > 0``.
    """
    temps = np.sort(np.asarray(temperatures, float))
    freqs = np.asarray(frequencies, float)
    t = np.repeat(temps, freqs.size)
    f = np.tile(freqs, temps.size)
    e = np.concatenate([material.complex_modulus(2 * np.pi * freqs, tk, check=False) for tk in temps])
    storage, eta = e.real, e.imag / e.real
    if noise:
        storage = storage * (1 + noise * rng.standard_normal(storage.size))
        eta = eta * (1 + noise * rng.standard_normal(eta.size))
    return Isotherms(t, f, storage, eta, source=source)

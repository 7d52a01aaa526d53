"""A thermo-viscoelastic material: Prony series at a reference temperature + shift law + kinetic factor.

Material TOML format (all SI: Pa, s, K; documented in docs/support.md)::

    name = "butyl_shore_a40"
    description = "..."
    source = "..."                          # where the numbers come from (measured, fitted, assumed)
    reference_temperature = 298.15          # T_ref [K] of the master curve
    glass_transition_temperature = 203.15   # T_g [K]
    kinetic_factor = true                   # apply k_T = T/T_ref above T_g (seed eq. 7)
    temperature_range = [273.15, 333.15]    # [K] range the master curve was fitted on; outside -> warning

    [prony]
    equilibrium_modulus = 1.7e6             # E0 [Pa]
    moduli = [1.0e5, 2.0e5]                 # E_n [Pa]
    relaxation_times = [1e-3, 1e-2]         # tau_n [s]

    [shift]
    law = "wlf"                             # "wlf": c1 [-], c2 [K]; "arrhenius": activation_energy [J/mol]
    c1 = 8.61
    c2 = 200.4

An optional ``[fit]`` table (written by ``rotorcosim fit-material``) is informational and not read back.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmus.errors import DefinitionError
from fmus.support.prony import PronySeries
from fmus.support.temperature import ArrheniusShift, WLFShift, kinetic_factor

# Any elastomer's T_ref or T_g lies here; a value outside is almost surely degC written as K.
PLAUSIBLE_TEMPERATURE = (100.0, 1000.0)  # K


class MasterCurveRangeWarning(UserWarning):
    """A temperature lies outside the range the material's master curve was fitted on."""


@dataclass(frozen=True)
class Material:
    """Thermo-viscoelastic material, ``E*(w, T) = k_T(T) E*_ref(w a_T(T))``.

    Attributes
    ----------
    name : str
    prony : PronySeries
        Master curve at ``reference_temperature``.
    shift : WLFShift or ArrheniusShift
        Horizontal (frequency) shift law, with the same reference temperature.
    glass_transition_temperature : float or None
        ``T_g`` [K]; may be None only without the kinetic factor.
    use_kinetic_factor : bool
        Apply ``k_T = T / T_ref`` above ``T_g`` (seed eq. 7).
    temperature_range : (float, float) or None
        ``(T_min, T_max)`` [K] of the data behind the master curve; outside it a
        :class:`MasterCurveRangeWarning` is issued.
    description, source : str
    """

    name: str
    prony: PronySeries
    shift: WLFShift | ArrheniusShift
    glass_transition_temperature: float | None
    use_kinetic_factor: bool = True
    temperature_range: tuple[float, float] | None = None
    description: str = ""
    source: str = ""

    @property
    def reference_temperature(self) -> float:
        return self.shift.reference_temperature

    def check_temperature(self, temperature, *, stacklevel: int = 2) -> bool:
        """Warn (:class:`MasterCurveRangeWarning`) if ``temperature`` [K] leaves the fitted range.

        Returns True when every temperature is inside the range (or no range is declared).
        """
        if self.temperature_range is None:
            return True
        t = np.atleast_1d(np.asarray(temperature, dtype=float))
        lo, hi = self.temperature_range
        below, above = lo - t.min(), t.max() - hi
        if below <= 0 and above <= 0:
            return True
        side, by = ("below", below) if below > 0 else ("above", above)
        tx = t.min() if below > 0 else t.max()
        warnings.warn(
            f"material {self.name!r}: temperature {tx - 273.15:.1f} degC is {by:.1f} K {side} the "
            f"fitted master-curve range [{lo - 273.15:.1f}, {hi - 273.15:.1f}] degC; the shift law "
            "is extrapolated",
            MasterCurveRangeWarning,
            stacklevel=stacklevel + 1,
        )
        return False

    def shift_factor(self, temperature) -> np.ndarray:
        """``a_T`` [-] at ``temperature`` [K]."""
        return self.shift.shift_factor(temperature)

    def modulus_factor(self, temperature) -> np.ndarray:
        """Vertical factor ``k_T`` [-] at ``temperature`` [K] (1 if the kinetic factor is off)."""
        if not self.use_kinetic_factor:
            return np.ones_like(np.asarray(temperature, dtype=float))
        return kinetic_factor(temperature, self.reference_temperature, self.glass_transition_temperature)

    def at_temperature(self, temperature: float, *, check: bool = True) -> PronySeries:
        """Prony series valid at ``temperature`` [K]: moduli times ``k_T``, relaxation times times ``a_T``."""
        if check:
            self.check_temperature(temperature, stacklevel=3)
        a_t = float(self.shift_factor(temperature))
        if not np.isfinite(a_t):
            raise DefinitionError(
                None,
                f"material {self.name}",
                f"shift law undefined at {temperature - 273.15:.1f} degC (WLF needs T > T_ref - C2)",
            )
        return self.prony.scaled(modulus_factor=float(self.modulus_factor(temperature)), time_factor=a_t)

    def complex_modulus(self, omega, temperature, *, check: bool = True) -> np.ndarray:
        """``E*(w, T)`` [Pa] at angular frequencies ``omega`` [rad/s] and ``temperature`` [K] (scalar)."""
        return self.at_temperature(temperature, check=check).complex_modulus(omega)

    def to_dict(self) -> dict:
        """The TOML-ready mapping (see the module docstring)."""
        d = {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "reference_temperature": float(self.reference_temperature),
            "kinetic_factor": bool(self.use_kinetic_factor),
        }
        if self.glass_transition_temperature is not None:
            d["glass_transition_temperature"] = float(self.glass_transition_temperature)
        if self.temperature_range is not None:
            d["temperature_range"] = [float(v) for v in self.temperature_range]
        d["prony"] = {
            "equilibrium_modulus": float(self.prony.equilibrium_modulus),
            "moduli": [float(v) for v in self.prony.moduli],
            "relaxation_times": [float(v) for v in self.prony.relaxation_times],
        }
        d["shift"] = self.shift.to_dict()
        return d


def material_from_dict(data: dict, *, file=None) -> Material:
    """Validate a mapping in the material TOML format and build a :class:`Material`.

    Raises
    ------
    DefinitionError
        Naming ``file`` and the offending field.
    """

    def need(table, key, where):
        if key not in table:
            raise DefinitionError(file, f"{where}{key}", "missing (required)")
        return table[key]

    def number(value, field):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise DefinitionError(file, field, f"expected a finite number, got {value!r}")
        return float(value)

    if not isinstance(data, dict):
        raise DefinitionError(file, None, "expected a TOML table")
    t_ref = number(need(data, "reference_temperature", ""), "reference_temperature")
    kin = data.get("kinetic_factor", True)
    if not isinstance(kin, bool):
        raise DefinitionError(file, "kinetic_factor", f"expected true or false, got {kin!r}")
    if kin or "glass_transition_temperature" in data:
        t_g = number(need(data, "glass_transition_temperature", ""), "glass_transition_temperature")
    else:
        t_g = None
    for field, v in (("reference_temperature", t_ref), ("glass_transition_temperature", t_g)):
        if v is not None and v <= 0:
            raise DefinitionError(
                file,
                field,
                f"absolute temperature must be > 0 K, got {v:g} "
                "(temperatures in the material file are in kelvin)",
            )
        if v is not None and not PLAUSIBLE_TEMPERATURE[0] <= v <= PLAUSIBLE_TEMPERATURE[1]:
            raise DefinitionError(
                file,
                field,
                f"{v:g} K is outside {PLAUSIBLE_TEMPERATURE[0]:g}..."
                f"{PLAUSIBLE_TEMPERATURE[1]:g} K; temperatures in the material file are in "
                "kelvin, not degC",
            )
    t_range = data.get("temperature_range")
    if t_range is not None:
        if not isinstance(t_range, list) or len(t_range) != 2:
            raise DefinitionError(file, "temperature_range", "expected [T_min, T_max] in K")
        t_range = (number(t_range[0], "temperature_range[0]"), number(t_range[1], "temperature_range[1]"))
        if not 0 < t_range[0] < t_range[1]:
            raise DefinitionError(
                file, "temperature_range", f"need 0 < T_min < T_max [K], got {list(t_range)}"
            )
    prony_t = need(data, "prony", "")
    if not isinstance(prony_t, dict):
        raise DefinitionError(file, "prony", "expected a table [prony]")
    prony = PronySeries.from_values(
        need(prony_t, "equilibrium_modulus", "prony."),
        need(prony_t, "moduli", "prony."),
        need(prony_t, "relaxation_times", "prony."),
        file=file,
        field="prony",
    )
    shift_t = need(data, "shift", "")
    if not isinstance(shift_t, dict):
        raise DefinitionError(file, "shift", "expected a table [shift]")
    law = str(need(shift_t, "law", "shift.")).lower()
    if law == "wlf":
        c1 = number(need(shift_t, "c1", "shift."), "shift.c1")
        c2 = number(need(shift_t, "c2", "shift."), "shift.c2")
        if c1 <= 0 or c2 <= 0:
            raise DefinitionError(
                file, "shift", f"WLF constants must be positive, got c1={c1:g}, c2={c2:g} K"
            )
        shift = WLFShift(c1, c2, t_ref)
        if t_range is not None and t_range[0] <= t_ref - c2:
            raise DefinitionError(
                file,
                "shift.c2",
                f"WLF law undefined at T_min={t_range[0]:g} K (needs T > T_ref - c2 = {t_ref - c2:g} K)",
            )
    elif law == "arrhenius":
        ea = number(need(shift_t, "activation_energy", "shift."), "shift.activation_energy")
        if ea <= 0:
            raise DefinitionError(file, "shift.activation_energy", f"must be > 0 J/mol, got {ea:g}")
        shift = ArrheniusShift(ea, t_ref)
    else:
        raise DefinitionError(file, "shift.law", f"unknown shift law {law!r}; expected 'wlf' or 'arrhenius'")
    name = str(data.get("name", Path(file).stem if file else "material"))
    return Material(
        name=name,
        prony=prony,
        shift=shift,
        glass_transition_temperature=t_g,
        use_kinetic_factor=kin,
        temperature_range=t_range,
        description=str(data.get("description", "")),
        source=str(data.get("source", "")),
    )


def load_material(path) -> Material:
    """Read and validate a material TOML file (format in the module docstring)."""
    path = Path(path)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise DefinitionError(path, None, "material file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise DefinitionError(path, None, f"not valid TOML: {exc}") from None
    return material_from_dict(data, file=path)


def save_material(material: Material, path, *, extra: dict | None = None, header: str = "") -> Path:
    """Write ``material`` as TOML to ``path``; ``extra`` tables (e.g. ``{"fit": {...}}``) are appended."""
    import tomli_w  # local: only writers need it

    path = Path(path)
    d = material.to_dict()
    if extra:
        d.update(extra)
    text = tomli_w.dumps(d)
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + "\n" + text
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path

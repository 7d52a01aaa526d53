"""Geometry of the ring damper: from the material modulus to the support's stiffnesses.

Reading of seed 000 (Marth et al.): each damper is an elastomer annulus (outer/inner diameter ``D``/``d``,
36/23 mm in Table 1) of height ``h`` (5-20 mm, Table 2), bonded between two aluminium rings, one on the stator
and one on the housing, on its two annular faces ("placed and glued in two aluminum rings"). The faces are
``h`` apart, so an axial motion compresses the layer, a radial motion shears it and a tilt bends it.
This is an assumption (the figure is lost); the alternative reading, a bushing bonded on its cylindrical
faces, is not implemented.

Formulas (``E`` Young's modulus, rubber taken as incompressible so ``G = E/3``):

- Annulus: ``A = pi (D^2 - d^2) / 4``, ``I = pi (D^4 - d^4) / 64`` (about a diameter),
  shape factor ``S = loaded area / free lateral area = A / (pi (D + d) h) = (D - d) / (4 h)``; for a full
  disc (``d = 0``) this is the seed's ``S = d_s / (4 h_s)``.
- Axial (compression), seed eq. 8 with the annulus shape factor: ``k_z = E A / h (1 + 2 S^2)``.
  Eq. 8 is the bonded-disc result; thin-layer theory gives ``1 + 4/3 S^2`` for a narrow annulus, so for the
  seed's ring this is an upper estimate of the compression stiffening (a stated approximation).
- Tilt (bending of the bonded layer about a diameter): ``k_tilt = E_b I / h`` with
  ``E_b = E (1 + 2/3 S^2)``, the bonded-disc bending modulus of thin-layer theory (Gent & Meinecke 1970,
  Gent "Engineering with Rubber" ch. 3; the 2/3 follows from the same pressure analysis that gives eq. 8).
- Radial (shear with bending, guided-guided layer, Timoshenko beam in series):
  ``1/k_r = h / (G A) + h^3 / (12 E_b I)``, i.e. for ``E_b = E`` the classical
  ``k_r = G A / h / (1 + h^2 / (36 r_g^2))`` of Gent (``r_g^2 = I/A``).

Each stiffness is the modulus times a geometric factor, so with a complex modulus ``E*`` the support's complex
stiffness is ``factor * E*``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fmus.errors import DefinitionError


@dataclass(frozen=True)
class RingGeometry:
    """An elastomer annulus bonded on its two faces.

    Attributes
    ----------
    outer_diameter : float
        ``D`` [m].
    inner_diameter : float
        ``d`` [m], 0 <= d < D (0 for a full cylinder, the seed's DMTA specimen).
    height : float
        ``h`` [m], distance between the bonded faces, > 0.
    """

    outer_diameter: float
    inner_diameter: float
    height: float

    @classmethod
    def from_values(
        cls, outer_diameter, inner_diameter, height, *, file=None, field: str = "ring"
    ) -> RingGeometry:
        """Validated geometry; bad values raise :class:`DefinitionError` naming ``file`` and the field."""
        vals = {}
        for name, v in (
            ("outer_diameter", outer_diameter),
            ("inner_diameter", inner_diameter),
            ("height", height),
        ):
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise DefinitionError(file, f"{field}.{name}", f"expected a number in m, got {v!r}") from None
            if not math.isfinite(f):
                raise DefinitionError(file, f"{field}.{name}", f"must be finite, got {f}")
            vals[name] = f
        if vals["height"] <= 0:
            raise DefinitionError(
                file, f"{field}.height", f"ring height must be > 0 m, got {vals['height']:g}"
            )
        if vals["outer_diameter"] <= 0:
            raise DefinitionError(
                file,
                f"{field}.outer_diameter",
                f"outer diameter must be > 0 m, got {vals['outer_diameter']:g}",
            )
        if vals["inner_diameter"] < 0:
            raise DefinitionError(
                file,
                f"{field}.inner_diameter",
                f"inner diameter must be >= 0 m, got {vals['inner_diameter']:g}",
            )
        if vals["inner_diameter"] >= vals["outer_diameter"]:
            raise DefinitionError(
                file,
                f"{field}.inner_diameter",
                f"inner diameter {vals['inner_diameter']:g} m must be smaller than the outer "
                f"diameter {vals['outer_diameter']:g} m",
            )
        return cls(**vals)

    @property
    def area(self) -> float:
        """Loaded (bonded) area ``A`` [m^2]."""
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4.0

    @property
    def second_moment(self) -> float:
        """Area moment ``I`` about a diameter [m^4]."""
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 64.0

    @property
    def shape_factor(self) -> float:
        """``S = (D - d) / (4 h)`` [-], loaded area over free lateral area."""
        return (self.outer_diameter - self.inner_diameter) / (4.0 * self.height)

    @property
    def axial_factor(self) -> float:
        """``k_z / E = A/h (1 + 2 S^2)`` [m], seed eq. 8."""
        return self.area / self.height * (1.0 + 2.0 * self.shape_factor**2)

    @property
    def bending_modulus_ratio(self) -> float:
        """``E_b / E = 1 + 2/3 S^2`` [-]."""
        return 1.0 + 2.0 / 3.0 * self.shape_factor**2

    @property
    def tilt_factor(self) -> float:
        """``k_tilt / E = (E_b/E) I / h`` [m^3] (moment per radian per Pa)."""
        return self.bending_modulus_ratio * self.second_moment / self.height

    @property
    def radial_factor(self) -> float:
        """``k_r / E`` [m]: shear (``G = E/3``) and bending of the layer in series."""
        shear = self.height / (self.area / 3.0)
        bending = self.height**3 / (12.0 * self.bending_modulus_ratio * self.second_moment)
        return 1.0 / (shear + bending)

    def factor(self, direction: str) -> float:
        """Geometric factor of ``direction`` in ``{"radial", "tilt", "axial"}``."""
        try:
            return {"radial": self.radial_factor, "tilt": self.tilt_factor, "axial": self.axial_factor}[
                direction
            ]
        except KeyError:
            raise DefinitionError(
                None, "direction", f"unknown direction {direction!r}; expected 'radial', 'tilt' or 'axial'"
            ) from None


def cylinder_axial_stiffness(modulus, diameter: float, height: float):
    """Axial stiffness of a bonded cylindrical specimen, seed eq. 8: ``k = E pi d^2/4 / h (1 + 2 (d/4h)^2)``.

    Parameters
    ----------
    modulus : float or ndarray (real or complex)
        ``E`` [Pa].
    diameter, height : float
        Specimen ``d_s``, ``h_s`` [m].

    Returns
    -------
    Stiffness [N/m], same type as ``modulus``. Its inverse, ``E = k / factor``, converts DMTA stiffness
    measurements to moduli.
    """
    return modulus * RingGeometry.from_values(diameter, 0.0, height).axial_factor

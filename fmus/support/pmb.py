"""Passive magnetic bearings and other linear magnetic stiffnesses as support elements (seed 000, Table 1).

A repulsive radial permanent-magnet bearing (PMB) is a conservative magnetostatic field, so by Earnshaw's
theorem its stiffnesses sum to zero over the three directions (seed eq. 1): with radial stiffness ``s_r`` in
x and y, the axial stiffness is ``s_z = -2 s_r`` (destabilizing; the seed's active axial AMB handles it).
The motor and the radial part of the axial AMB add negative (destabilizing) radial stiffnesses.

Sign convention: a stiffness ``s`` gives the force ``F = -s u`` on the rotor for the relative displacement
``u`` = rotor minus stator (positive ``s`` restores, negative ``s`` pushes away).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmus.errors import DefinitionError

# Seed 000, Table 1 (design system), SI.
UPPER_PMB_RADIAL_STIFFNESS = 25.7e3  # N/m
LOWER_PMB_RADIAL_STIFFNESS = 38.1e3  # N/m
AMB_RADIAL_STIFFNESS = -5.0e3  # N/m, radial stiffness of the axial AMB
MOTOR_RADIAL_STIFFNESS = -6.0e3  # N/m


@dataclass(frozen=True)
class MagneticStiffness:
    """Linear magnetic spring acting between rotor and stator at one axial station.

    Attributes
    ----------
    name : str
    radial_stiffness : float
        ``s_r`` [N/m] in x and y (negative = destabilizing).
    axial_stiffness : float
        ``s_z`` [N/m].
    """

    name: str
    radial_stiffness: float
    axial_stiffness: float = 0.0

    def __post_init__(self):
        for field in ("radial_stiffness", "axial_stiffness"):
            v = getattr(self, field)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise DefinitionError(
                    None, f"{self.name}.{field}", f"must be a finite number in N/m, got {v!r}"
                )

    @property
    def stiffness_matrix(self) -> np.ndarray:
        """``diag(s_r, s_r, s_z)`` [N/m] for ``(x, y, z)``, shape (3, 3)."""
        return np.diag([self.radial_stiffness, self.radial_stiffness, self.axial_stiffness])

    def forces(self, displacement) -> np.ndarray:
        """Force on the rotor ``-K u`` [N] for relative displacement ``u`` = (x, y, z) [m], shape (3,)."""
        return -self.stiffness_matrix @ np.asarray(displacement, dtype=float)


def passive_magnetic_bearing(
    name: str, radial_stiffness: float, *, stiffness_scale: float = 1.0
) -> MagneticStiffness:
    """A radial PMB with ``s_z = -2 s_r`` (Earnshaw).

    Parameters
    ----------
    name : str
    radial_stiffness : float
        Calculated radial stiffness ``s_r`` > 0 [N/m].
    stiffness_scale : float, keyword-only
        Multiplier on the calculated stiffness, e.g. 0.8 for the seed's measured 20 % shortfall from low
        remanence (Section 6). Scales both directions, so Earnshaw still holds.
    """
    if not (
        isinstance(radial_stiffness, (int, float))
        and math.isfinite(radial_stiffness)
        and radial_stiffness > 0
    ):
        raise DefinitionError(
            None,
            f"{name}.radial_stiffness",
            f"a repulsive radial PMB needs s_r > 0 N/m, got {radial_stiffness!r}",
        )
    s_r = radial_stiffness * stiffness_scale
    return MagneticStiffness(name, s_r, -2.0 * s_r)


def negative_radial_stiffness(name: str, radial_stiffness: float) -> MagneticStiffness:
    """A destabilizing radial stiffness (motor, AMB), ``radial_stiffness`` <= 0 [N/m], no axial part."""
    if not (
        isinstance(radial_stiffness, (int, float))
        and math.isfinite(radial_stiffness)
        and radial_stiffness <= 0
    ):
        raise DefinitionError(
            None,
            f"{name}.radial_stiffness",
            f"expected a negative (destabilizing) stiffness in N/m, got {radial_stiffness!r}",
        )
    return MagneticStiffness(name, float(radial_stiffness), 0.0)


def seed_magnetic_elements(*, pmb_stiffness_scale: float = 1.0) -> tuple[MagneticStiffness, ...]:
    """The magnetic springs of seed 000, Table 1: upper/lower PMB, motor, AMB (radial)."""
    return (
        passive_magnetic_bearing(
            "upper_pmb", UPPER_PMB_RADIAL_STIFFNESS, stiffness_scale=pmb_stiffness_scale
        ),
        passive_magnetic_bearing(
            "lower_pmb", LOWER_PMB_RADIAL_STIFFNESS, stiffness_scale=pmb_stiffness_scale
        ),
        negative_radial_stiffness("motor", MOTOR_RADIAL_STIFFNESS),
        negative_radial_stiffness("amb", AMB_RADIAL_STIFFNESS),
    )

"""The damper design problem of Marth et al. (Table 2): ring heights, positions and materials.

A design replaces the two viscoelastic rings of a :class:`~fmus.support.pmb_rotor.PmbSystem`; its
objectives are the maximum relative rotor-stator deflection in the PMB planes over a speed range, one per
unbalance case (the seed's two: 20 g mm at the top, or at the bottom, of the rotor's linked part).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fmus.errors import DefinitionError
from fmus.support.element import ViscoelasticSupport
from fmus.support.material import Material
from fmus.support.pmb_rotor import PmbSystem, Unbalance, peak_response, unbalance_response
from fmus.support.ring import RingGeometry

#: Table 2 bounds [m]: heights, upper and lower positions relative to the stator centre of mass.
TABLE_2_BOUNDS = {"height_upper": (0.005, 0.020), "height_lower": (0.005, 0.020),
                  "z_upper": (-0.050, -0.030), "z_lower": (-0.100, -0.050)}


@dataclass(frozen=True)
class DamperDesign:
    """Heights [m], stations [m] (relative to the stator CoM) and material names of the two rings."""

    height_upper: float
    height_lower: float
    z_upper: float
    z_lower: float
    material_upper: str
    material_lower: str


def apply_design(system: PmbSystem, design: DamperDesign, materials: dict[str, Material]) -> PmbSystem:
    """``system`` with its rings ``upper`` and ``lower`` replaced by ``design`` (same ring diameters)."""
    rings = []
    for ring in system.rings:
        if ring.name not in ("upper", "lower"):
            rings.append(ring)
            continue
        h, z, mat = (getattr(design, f"{k}_{ring.name}") for k in ("height", "z", "material"))
        if mat not in materials:
            raise DefinitionError(None, f"material_{ring.name}", f"unknown material {mat!r} ({sorted(materials)})")
        g = ring.support.geometry
        geo = RingGeometry.from_values(g.outer_diameter, g.inner_diameter, h, field=f"height_{ring.name}")
        rings.append(replace(ring, support=ViscoelasticSupport(materials[mat], geo), z=z))
    return replace(system, rings=tuple(rings))


def objectives(system: PmbSystem, unbalances: tuple[Unbalance, ...], speeds_rpm: np.ndarray) -> np.ndarray:
    """Maximum relative deflection [m] in the PMB planes over ``speeds_rpm``, one per unbalance case (n_u,)."""
    out = []
    for u in unbalances:
        resp = unbalance_response(system, speeds_rpm, unbalance=u)
        out.append(peak_response(system, resp)[0])
    return np.array(out)

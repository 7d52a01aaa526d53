"""Ring damper geometry: seed 000 eq. 8 by hand, shape factor, radial/tilt formulas and their limits."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.ring import RingGeometry, cylinder_axial_stiffness


def test_cylinder_axial_stiffness_eq8_by_hand():
    # d = 10 mm, h = 5 mm, E = 1 MPa: A = 78.54 mm^2, S = 0.5, k = 1e6 * 78.54e-6 / 5e-3 * 1.5
    k = cylinder_axial_stiffness(1.0e6, 0.010, 0.005)
    assert_allclose(k, 1.0e6 * math.pi * 0.010**2 / 4 / 0.005 * (1 + 2 * 0.5**2), rtol=1e-14)
    assert_allclose(k, 23561.94, rtol=1e-6)


def test_seed_ring_axial_stiffness_and_shape_factor_by_hand():
    # seed 000 Table 1: D = 36 mm, d = 23 mm; lower element h = 5 mm (Table 3)
    g = RingGeometry.from_values(0.036, 0.023, 0.005)
    assert_allclose(g.area, math.pi * (36.0**2 - 23.0**2) / 4 * 1e-6, rtol=1e-14)  # 602.4 mm^2
    # shape factor = loaded area / free lateral area (outer + inner cylinders)
    assert_allclose(g.shape_factor, g.area / (math.pi * (0.036 + 0.023) * 0.005), rtol=1e-14)
    assert_allclose(g.shape_factor, 0.65, rtol=1e-14)
    assert_allclose(g.axial_factor, 602.4e-6 / 0.005 * (1 + 2 * 0.65**2), rtol=1e-4)


def test_tilt_factor_by_hand():
    g = RingGeometry.from_values(0.036, 0.023, 0.010)
    second_moment = math.pi * (0.036**4 - 0.023**4) / 64
    assert_allclose(g.tilt_factor, (1 + 2 / 3 * 0.325**2) * second_moment / 0.010, rtol=1e-13)


def test_radial_factor_limits_shear_for_thin_layers_and_bending_for_tall_ones():
    thin = RingGeometry.from_values(0.036, 0.023, 1e-5)
    assert_allclose(thin.radial_factor, thin.area / 3 / 1e-5, rtol=1e-6)  # G A / h, G = E/3
    tall = RingGeometry.from_values(0.036, 0.023, 10.0)
    assert_allclose(
        tall.radial_factor, 12 * tall.second_moment / 10.0**3, rtol=1e-4
    )  # guided beam 12 E I / h^3
    # Gent's form for E_b = E: k = G A / h / (1 + h^2 / (36 r_g^2)); here E_b ~ E because S is small
    mid = RingGeometry.from_values(0.036, 0.023, 0.5)
    r_g2 = mid.second_moment / mid.area
    assert_allclose(
        mid.radial_factor,
        mid.area / 3 / 0.5 / (1 + 0.5**2 / (36 * r_g2) / mid.bending_modulus_ratio),
        rtol=1e-12,
    )


@pytest.mark.parametrize(
    "outer, inner, height, match",
    [
        (0.036, 0.023, 0.0, r"ring\.height: ring height must be > 0"),
        (0.036, 0.023, -0.005, r"ring\.height"),
        (0.036, 0.036, 0.005, r"ring\.inner_diameter: inner diameter .* smaller than the outer"),
        (0.036, 0.040, 0.005, r"ring\.inner_diameter"),
        (0.036, -0.001, 0.005, r"inner diameter must be >= 0"),
        (np.nan, 0.023, 0.005, r"ring\.outer_diameter: must be finite"),
        ("abc", 0.023, 0.005, r"ring\.outer_diameter: expected a number"),
    ],
)
def test_bad_ring_geometry_is_rejected_naming_file_and_field(outer, inner, height, match):
    with pytest.raises(DefinitionError, match=match) as info:
        RingGeometry.from_values(outer, inner, height, file="support.toml")
    assert "support.toml" in str(info.value)


def test_unknown_direction_is_rejected():
    with pytest.raises(DefinitionError, match="unknown direction 'torsion'"):
        RingGeometry.from_values(0.036, 0.023, 0.005).factor("torsion")

"""Example materials: the files match the catalog, and the catalog meets the stated construction."""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.support.catalog import (
    F_DESIGN,
    T_REF,
    butyl_shore_a40,
    elastomer_shore_a20,
    gent_modulus,
    materials,
    series_with_e0,
)
from fmus.support.material import load_material

MATERIALS = Path(__file__).resolve().parents[2] / "examples" / "pmb_viscoelastic" / "materials"
W = 2 * np.pi * F_DESIGN


@pytest.mark.parametrize("name", ["butyl_shore_a40", "elastomer_shore_a20"])
def test_example_files_match_the_catalog(name):
    """Regenerate with ``python examples/pmb_viscoelastic/materials/make_materials.py`` if this fails."""
    ref, file = materials()[name], load_material(MATERIALS / f"{name}.toml")
    w = np.logspace(-1, 5, 25)
    for t in (273.15, T_REF, 333.15):
        assert_allclose(file.complex_modulus(w, t), ref.complex_modulus(w, t), rtol=1e-14)


def test_gent_relation_hand_values():
    # E = 0.0981 (56 + 7.66 s) / (0.137505 (254 - 2.54 s)) MPa
    assert_allclose(gent_modulus(40.0), 1e6 * 0.0981 * 362.4 / (0.137505 * 152.4), rtol=1e-14)
    assert_allclose(gent_modulus(40.0), 1.696e6, rtol=1e-3)
    assert_allclose(gent_modulus(20.0), 0.7344e6, rtol=1e-3)


def test_a40_is_50pct_stiffer_with_30pct_lower_loss_than_the_manufacturer_type_curve():
    """Seed 000, Sect. 3: measured A40 vs manufacturer data, applied at 10 Hz, 25 degC."""
    manufacturer = series_with_e0(gent_modulus(40.0), 0.40)
    measured = butyl_shore_a40().complex_modulus(W, T_REF)
    assert_allclose(measured.real, 1.5 * manufacturer.storage_modulus(W), rtol=1e-12)
    assert_allclose(measured.imag / measured.real, 0.7 * 0.40, rtol=1e-12)


def test_a20_design_point():
    a20 = elastomer_shore_a20()
    assert_allclose(a20.prony.equilibrium_modulus, gent_modulus(20.0), rtol=1e-14)
    e = a20.complex_modulus(W, T_REF)
    assert_allclose(e.imag / e.real, 0.35, rtol=1e-12)


def test_seed_optimum_supports_follow_table_3():
    from fmus.support.catalog import seed_optimum_supports

    sup = seed_optimum_supports()
    upper, z_upper = sup["upper"]
    lower, z_lower = sup["lower"]
    assert (z_upper, z_lower) == (-0.032, -0.097)
    assert (upper.geometry.height, lower.geometry.height) == (0.010, 0.005)
    assert (upper.material.name, lower.material.name) == ("elastomer_shore_a20", "butyl_shore_a40")
    assert upper.geometry.outer_diameter == lower.geometry.outer_diameter == 0.036
    assert upper.geometry.inner_diameter == lower.geometry.inner_diameter == 0.023

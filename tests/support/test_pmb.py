"""Magnetic springs of seed 000 (Table 1): Earnshaw's s_z = -2 s_r and the negative stiffnesses."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.pmb import negative_radial_stiffness, passive_magnetic_bearing, seed_magnetic_elements


def test_pmb_stiffnesses_sum_to_zero_earnshaw():
    for s_r in (25.7e3, 38.1e3):
        k = passive_magnetic_bearing("pmb", s_r).stiffness_matrix
        assert_allclose(np.trace(k), 0.0, atol=1e-9)
        assert_allclose(k[2, 2], -2 * s_r, rtol=1e-15)


def test_seed_elements_and_the_measured_20pct_pmb_shortfall():
    upper, lower, motor, amb = seed_magnetic_elements(pmb_stiffness_scale=0.8)
    assert_allclose(
        [upper.radial_stiffness, lower.radial_stiffness], [0.8 * 25.7e3, 0.8 * 38.1e3], rtol=1e-15
    )
    assert_allclose(upper.axial_stiffness, -2 * 0.8 * 25.7e3, rtol=1e-15)
    assert (motor.radial_stiffness, amb.radial_stiffness) == (-6e3, -5e3)


def test_force_is_minus_k_u():
    pmb = passive_magnetic_bearing("pmb", 25.7e3)
    assert_allclose(pmb.forces([1e-4, -2e-4, 1e-4]), [-2.57, 5.14, 5.14], rtol=1e-12)
    motor = negative_radial_stiffness("motor", -6e3)
    assert_allclose(motor.forces([1e-4, 0, 0]), [0.6, 0, 0], rtol=1e-12)  # pushes away


def test_bad_magnetic_stiffness_is_rejected():
    with pytest.raises(
        DefinitionError, match=r"upper_pmb\.radial_stiffness: a repulsive radial PMB needs s_r > 0"
    ):
        passive_magnetic_bearing("upper_pmb", -1.0)
    with pytest.raises(DefinitionError, match=r"motor\.radial_stiffness: expected a negative"):
        negative_radial_stiffness("motor", 6e3)
    with pytest.raises(DefinitionError, match="motor.radial_stiffness"):
        negative_radial_stiffness("motor", float("nan"))

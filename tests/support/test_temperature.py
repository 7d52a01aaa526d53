"""Time-temperature superposition (seed 000 eqs. 6-7): shift laws and the kinetic factor."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.support.material import Material
from fmus.support.prony import PronySeries
from fmus.support.temperature import GAS_CONSTANT, ArrheniusShift, WLFShift, kinetic_factor


def test_wlf_hand_value_and_reference():
    s = WLFShift(8.61, 200.4, 298.15)
    assert s.log10_shift(298.15) == 0.0
    # at 0 degC: -8.61 (-25) / (200.4 - 25)
    assert_allclose(s.log10_shift(273.15), 8.61 * 25 / 175.4, rtol=1e-14)
    assert s.shift_factor(273.15) > 1 > s.shift_factor(320.0)  # colder -> higher reduced frequency


def test_wlf_undefined_below_t_ref_minus_c2():
    s = WLFShift(8.61, 200.4, 298.15)
    assert np.isnan(s.log10_shift(298.15 - 200.4 - 1.0))


@pytest.mark.parametrize("shift", [WLFShift(8.61, 200.4, 298.15), ArrheniusShift(1.2e5, 298.15)])
def test_shift_law_round_trip(shift):
    t = np.linspace(250.0, 360.0, 23)
    assert_allclose(shift.temperature_for_log10_shift(shift.log10_shift(t)), t, rtol=1e-12)


def test_wlf_is_consistent_under_a_change_of_reference_temperature():
    # the WLF form is closed under moving T_ref: c1' = c1 c2 / (c2 + T2 - T1), c2' = c2 + T2 - T1
    c1, c2, t1, t2 = 17.44, 51.6, 213.15, 298.15
    a = WLFShift(c1, c2, t1)
    b = WLFShift(c1 * c2 / (c2 + t2 - t1), c2 + t2 - t1, t2)
    t = np.linspace(230.0, 350.0, 13)
    assert_allclose(b.log10_shift(t), a.log10_shift(t) - a.log10_shift(t2), rtol=1e-12, atol=1e-12)


def test_arrhenius_closed_form():
    ea, t_ref, t = 1.0e5, 298.15, 320.0
    s = ArrheniusShift(ea, t_ref)
    assert_allclose(np.log(s.shift_factor(t)), ea / GAS_CONSTANT * (1 / t - 1 / t_ref), rtol=1e-13)


def test_kinetic_factor_is_t_over_t_ref_above_tg_and_one_below():
    assert_allclose(kinetic_factor([310.0, 250.0, 190.0], 298.15, 205.0), [310 / 298.15, 250 / 298.15, 1.0])


def test_material_obeys_eq6_time_temperature_equivalence():
    # E(f1, T1) / k_T(T1) = E(f1 a_T(T1)/a_T(T2), T2) / k_T(T2): the same point of the master curve
    mat = Material(
        "m",
        PronySeries.from_values(1e6, [3e6, 1e6], [1e-4, 1e-2]),
        WLFShift(8.6, 200.0, 298.15),
        203.15,
        temperature_range=(250.0, 350.0),
    )
    t1, t2, w1 = 280.0, 330.0, 2 * np.pi * 37.0
    w2 = w1 * mat.shift_factor(t1) / mat.shift_factor(t2)
    lhs = mat.complex_modulus(w1, t1) / (t1 / 298.15)
    rhs = mat.complex_modulus(w2, t2) / (t2 / 298.15)
    assert_allclose(lhs, rhs, rtol=1e-12)
    # and the loss factor carries no kinetic factor
    assert_allclose(np.angle(mat.complex_modulus(w1, t1)), np.angle(mat.complex_modulus(w2, t2)), rtol=1e-12)

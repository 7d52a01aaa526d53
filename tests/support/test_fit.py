"""Material fit on synthetic isotherms from known Prony parameters (recovered within 2 %)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.fit import fit_material
from fmus.support.isotherms import synthetic_isotherms
from fmus.support.material import Material
from fmus.support.prony import PronySeries
from fmus.support.temperature import GAS_CONSTANT, ArrheniusShift, WLFShift

T_REF, T_G = 298.15, 203.15
TAU = 10.0 ** np.arange(-4, 1)
TEMPS = 273.15 + np.array([-10.0, 0.0, 10.0, 25.0, 40.0, 60.0])
FREQS = np.logspace(0, 2, 8)  # 1...100 Hz, a typical DMTA window


def _truth(shift):
    return Material(
        "truth",
        PronySeries.from_values(1.0e6, [3e6, 2e6, 1.5e6, 1e6, 0.5e6], TAU),
        shift,
        T_G,
        temperature_range=(TEMPS.min(), TEMPS.max()),
    )


def _curves_agree(fit, truth, rtol):
    """E', E'' of the fit vs the truth over the measured window at every isotherm temperature."""
    w = 2 * np.pi * np.logspace(0, 2, 40)
    for t in TEMPS:
        assert_allclose(fit.material.complex_modulus(w, t).real, truth.complex_modulus(w, t).real, rtol=rtol)
        assert_allclose(fit.material.complex_modulus(w, t).imag, truth.complex_modulus(w, t).imag, rtol=rtol)
    assert_allclose(10**fit.log10_shift, truth.shift_factor(fit.isotherm_temperatures), rtol=rtol)


@pytest.mark.parametrize("shift", [WLFShift(8.6, 200.0, T_REF), ArrheniusShift(1.5e5, T_REF)])
def test_parameters_recovered_on_the_truths_time_grid(shift):
    truth = _truth(shift)
    fit = fit_material(
        synthetic_isotherms(truth, TEMPS, FREQS),
        reference_temperature=T_REF,
        law=shift.law,
        glass_transition_temperature=T_G,
        relaxation_times=TAU,
    )
    assert_allclose(fit.material.prony.equilibrium_modulus, 1.0e6, rtol=0.02)
    assert_allclose(fit.material.prony.moduli, truth.prony.moduli, rtol=0.02)
    assert_allclose(fit.material.prony.relaxation_times, TAU, rtol=1e-12)
    for name, value in shift.to_dict().items():
        if name != "law":
            assert_allclose(fit.material.shift.to_dict()[name], value, rtol=0.02)
    _curves_agree(fit, truth, 0.02)


def test_curves_and_shift_factors_recovered_with_the_automatic_grid():
    truth = _truth(WLFShift(8.6, 200.0, T_REF))
    fit = fit_material(
        synthetic_isotherms(truth, TEMPS, FREQS),
        reference_temperature=T_REF,
        glass_transition_temperature=T_G,
        n_terms=10,
    )
    _curves_agree(fit, truth, 0.02)
    assert fit.rms_storage_error < 0.02 and fit.rms_loss_factor_error < 0.02
    assert fit.material.temperature_range == (TEMPS.min(), TEMPS.max())


def test_noisy_isotherms_half_percent_noise():
    """0.5 % multiplicative noise on E' and eta (seeded): curves within 2 %, a_T within 5 % (the shift
    absorbs noise of all points of an isotherm at once, so it is the less determined quantity)."""
    truth = _truth(WLFShift(8.6, 200.0, T_REF))
    data = synthetic_isotherms(truth, TEMPS, FREQS, noise=0.005, rng=np.random.default_rng(11))
    fit = fit_material(data, reference_temperature=T_REF, glass_transition_temperature=T_G)
    w = 2 * np.pi * np.logspace(0, 2, 40)
    for t in TEMPS:
        assert_allclose(
            fit.material.complex_modulus(w, t, check=False), truth.complex_modulus(w, t), rtol=0.02
        )
    assert_allclose(10**fit.log10_shift, truth.shift_factor(fit.isotherm_temperatures), rtol=0.05)
    assert 0.002 < fit.rms_storage_error < 0.01  # the fit sees the noise, not more


def test_fit_needs_two_isotherms_and_a_glass_transition_for_the_kinetic_factor():
    truth = _truth(WLFShift(8.6, 200.0, T_REF))
    with pytest.raises(DefinitionError, match="two or more temperatures"):
        fit_material(synthetic_isotherms(truth, [298.15], FREQS), glass_transition_temperature=T_G)
    with pytest.raises(DefinitionError, match="glass_transition_temperature: required"):
        fit_material(synthetic_isotherms(truth, TEMPS, FREQS))
    with pytest.raises(DefinitionError, match="unknown shift law 'vft'"):
        fit_material(synthetic_isotherms(truth, TEMPS, FREQS), law="vft", glass_transition_temperature=T_G)


@pytest.mark.parametrize("shift", [WLFShift(8.6, 200.0, T_REF), ArrheniusShift(1.5e5, T_REF)])
def test_free_per_isotherm_shifts_recover_any_law(shift):
    """No law imposed: each isotherm's a_T is found on its own (reference isotherm at 25 degC fixed)."""
    truth = _truth(shift)
    fit = fit_material(
        synthetic_isotherms(truth, TEMPS, FREQS),
        reference_temperature=T_REF,
        law="free",
        glass_transition_temperature=T_G,
    )
    assert_allclose(10**fit.log10_shift, truth.shift_factor(TEMPS), rtol=1e-6)
    if shift.law == "wlf":  # the WLF law written to the material goes through them
        assert fit.law_log10_shift_rms < 1e-8
        assert_allclose([fit.material.shift.c1, fit.material.shift.c2], [8.6, 200.0], rtol=1e-6)
    else:  # Arrhenius is the WLF form with C2 = T_ref and C1 = E_a / (R ln10 T_ref): found as such
        assert fit.law_log10_shift_rms < 1e-8
        assert_allclose(fit.material.shift.c2, T_REF, rtol=1e-6)
        assert_allclose(fit.material.shift.c1, 1.5e5 / (GAS_CONSTANT * np.log(10) * T_REF), rtol=1e-6)


def test_free_shifts_need_an_isotherm_at_the_reference_temperature():
    truth = _truth(WLFShift(8.6, 200.0, T_REF))
    with pytest.raises(
        DefinitionError, match=r"free shifts need an isotherm at the reference temperature 30 degC"
    ):
        fit_material(
            synthetic_isotherms(truth, TEMPS, FREQS),
            reference_temperature=303.15,
            law="free",
            glass_transition_temperature=T_G,
        )

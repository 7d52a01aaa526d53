"""Generalized Maxwell (Prony) law, seed 000 eqs. 3-5: closed forms of a single term and of the series."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.prony import PronySeries


def test_single_maxwell_loss_peak_is_at_inverse_tau_with_half_the_modulus():
    tau, e1, e0 = 2.5e-3, 4.0e6, 1.0e6
    p = PronySeries.from_values(e0, [e1], [tau])
    w = np.logspace(0, 5, 20001)
    i = np.argmax(p.loss_modulus(w))
    # peak location to the grid resolution (5 decades / 20000 points), value E1/2 exactly at w = 1/tau
    assert_allclose(w[i], 1 / tau, rtol=1e-3)
    assert_allclose(p.loss_modulus(1 / tau), e1 / 2, rtol=1e-14)
    assert_allclose(p.storage_modulus(1 / tau), e0 + e1 / 2, rtol=1e-14)
    # low/high-frequency limits: rubbery E0 and glassy E0 + E1
    assert_allclose(p.storage_modulus(1e-6 / tau), e0, rtol=1e-10)
    assert_allclose(p.storage_modulus(1e6 / tau), e0 + e1, rtol=1e-10)


def test_storage_and_loss_match_the_hand_written_sum_of_eqs_4_5():
    rng = np.random.default_rng(3)
    e0, en, tn = 2e5, rng.uniform(1e5, 1e6, 5), 10.0 ** rng.uniform(-5, 0, 5)
    p = PronySeries.from_values(e0, en, tn)
    w = np.array([0.3, 12.0, 700.0, 4.4e4])
    ref_s = [e0 + sum(E * (x * t) ** 2 / (1 + (x * t) ** 2) for E, t in zip(en, tn, strict=True)) for x in w]
    ref_l = [sum(E * x * t / (1 + (x * t) ** 2) for E, t in zip(en, tn, strict=True)) for x in w]
    assert_allclose(p.storage_modulus(w), ref_s, rtol=1e-13)
    assert_allclose(p.loss_modulus(w), ref_l, rtol=1e-13)
    assert_allclose(p.complex_modulus(w), np.array(ref_s) + 1j * np.array(ref_l), rtol=1e-13)
    assert_allclose(p.loss_factor(w), np.array(ref_l) / ref_s, rtol=1e-13)


def test_relaxation_modulus_and_dashpot_viscosity_definitions():
    p = PronySeries.from_values(1e6, [2e6, 3e6], [1e-3, 1e-1])
    assert_allclose(p.relaxation_modulus(0.0), 6e6, rtol=1e-15)
    assert_allclose(p.relaxation_modulus(1e-2), 1e6 + 2e6 * np.exp(-10) + 3e6 * np.exp(-0.1), rtol=1e-14)
    assert_allclose(p.dashpot_viscosities, [2e3, 3e5], rtol=1e-15)  # d_n = E_n tau_n


@pytest.mark.parametrize(
    "e0, en, tn, match",
    [
        (1e6, [-1e5, 1e5], [1e-3, 1e-2], r"prony\.moduli\[0\].*>= 0"),
        (1e6, [1e5, 1e5], [1e-3, 0.0], r"prony\.relaxation_times\[1\].*> 0 s"),
        (1e6, [1e5, 1e5], [1e-3, -1.0], r"relaxation_times\[1\]"),
        (-1.0, [1e5], [1e-3], r"equilibrium_modulus.*>= 0"),
        (1e6, [np.nan], [1e-3], r"prony\.moduli\[0\].*finite"),
        (np.nan, [1e5], [1e-3], r"equilibrium_modulus.*finite"),
        (1e6, [1e5, 2e5], [1e-3], r"2 moduli but 1 relaxation_times"),
        (0.0, [0.0], [1e-3], r"no stiffness"),
    ],
)
def test_bad_prony_terms_are_rejected_naming_the_field(e0, en, tn, match):
    with pytest.raises(DefinitionError, match=match):
        PronySeries.from_values(e0, en, tn, file="mat.toml")

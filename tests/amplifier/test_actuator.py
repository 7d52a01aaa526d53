"""Push-pull force law (HMBTR eqs. 16-20): linearization, sign convention, Table 8 check."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.amplifier import AmplifierParameters, actuator_force, push_pull_force, theoretical_gains
from fmus.amplifier.parameters import INCH, LBF
from fmus.errors import DefinitionError


def test_gains_equal_finite_difference_slopes_of_the_force_law():
    p = AmplifierParameters.hmbtr_radial()
    k_i, k_x = theoretical_gains(p)
    ib, di, dx = p.bias_current, 1e-6, 1e-9
    # central differences: truncation error O(h^2) ~ 1e-12 relative
    dF_di = (push_pull_force(p, ib + di, ib - di, 0.0) - push_pull_force(p, ib - di, ib + di, 0.0)) / (2 * di)
    dF_dx = (push_pull_force(p, ib, ib, dx) - push_pull_force(p, ib, ib, -dx)) / (2 * dx)
    assert_allclose(dF_di, k_i, rtol=1e-7)
    assert_allclose(dF_dx, -k_x, rtol=1e-7)


def test_sign_convention_positive_current_and_displacement_push_towards_plus_x():
    p = AmplifierParameters.hmbtr_radial()
    ib = p.bias_current
    assert push_pull_force(p, ib + 0.1, ib - 0.1, 0.0) > 0
    assert push_pull_force(p, ib, ib, 1e-5) > 0  # negative stiffness: k_x < 0
    assert theoretical_gains(p)[1] < 0


def test_linear_law_matches_nonlinear_for_small_signals():
    p = AmplifierParameters.hmbtr_radial()
    lin = p.with_(force_law="linear")
    ib, ic, x = p.bias_current, 1e-3, 1e-7
    f_nl = actuator_force(p, ib + ic, ib - ic, x)
    f_lin = actuator_force(lin, ib + ic, ib - ic, x)
    # second-order terms are ~ ic/ib and x/g0 relative: 2e-3
    assert_allclose(f_lin, f_nl, rtol=3e-3)


def test_stiffness_to_current_gain_ratio_matches_table_8_theory():
    """k_x/k_i = -2 i_b/(2 g0 + l/mu_r) is independent of pole area and derating.

    Table 8 (theory, radial): 0.57 lbf/A, -9.03 lbf/in -> -15.84 1/in. With i_b = 0.5 A (Table 7
    implemented) and l = 3.1 in the ratio agrees within 0.5 %; with the specified 1.2 A it would be
    -38 1/in, so Table 8 is at 0.5 A.
    """
    p = AmplifierParameters.hmbtr_radial()
    k_i, k_x = theoretical_gains(p)
    ratio_per_inch = (k_x / k_i) * INCH
    assert_allclose(ratio_per_inch, -9.03 / 0.57, rtol=5e-3)


def test_absolute_gains_against_table_8_are_reported_not_tuned():
    """With A_g = 0.30 x 0.616 in^2 and eta = 0.8 the theory gives k_i = 1.00 lbf/A (Table 8: 0.57)."""
    k_i, k_x = theoretical_gains(AmplifierParameters.hmbtr_radial())
    assert_allclose(k_i / LBF, 0.997, rtol=2e-3)
    assert_allclose(k_x / LBF * INCH, -15.80, rtol=2e-3)


def test_bad_parameters_name_the_field():
    with pytest.raises(DefinitionError, match="air_gap"):
        AmplifierParameters(air_gap=-1.0)
    with pytest.raises(DefinitionError, match="force_law"):
        AmplifierParameters(force_law="cubic")
    with pytest.raises(DefinitionError, match="amp.ssv: gain"):
        AmplifierParameters.from_dict({"gain": 1.0}, file="amp.ssv")


def test_from_fmu_parameters_round_trip():
    p = AmplifierParameters.hmbtr_radial().with_(force_law="linear", bias_current=0.7)
    assert AmplifierParameters.from_fmu_parameters(p.to_dict()) == p
    assert np.isfinite(theoretical_gains(p)).all()


def test_non_numeric_parameter_is_reported_with_file_and_field():
    with pytest.raises(DefinitionError, match="amp.ssv: turns: must be a number"):
        AmplifierParameters.from_fmu_parameters({"turns": "many"}, file="amp.ssv")

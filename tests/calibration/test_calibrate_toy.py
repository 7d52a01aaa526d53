"""Calibration logic on a loop with exactly known parameters (no co-simulation).

The "measured" FRFs come from a truth loop with an effect the nominal loop lacks, plus complex noise;
``calibrate`` receives only the data and the nominal loop.
"""

import numpy as np
import pytest
from _toy_loop import nominal_spec
from numpy.testing import assert_allclose

from orchestrator.calibration.calibrate import calibrate
from orchestrator.calibration.residual import FrfData

FREQ = np.logspace(np.log10(5.0), np.log10(1000.0), 80)
CHANNELS = (("exc", "y"),)


def _measure(spec, *, noise=0.003, seed=0):
    rng = np.random.default_rng(seed)
    H = spec.frf(FREQ, list(CHANNELS))
    H = H * (1 + noise * (rng.normal(size=H.shape) + 1j * rng.normal(size=H.shape)) / np.sqrt(2))
    return FrfData(FREQ, H, np.full(H.shape, 0.98), CHANNELS)


def test_stiffness_change_is_found_and_recovered():
    truth = nominal_spec().with_parameter("plant", "k_x", 0.6 * 3.0e4)
    result = calibrate(nominal_spec(), _measure(truth))
    assert result.effects, "no effect found"
    first = result.effects[0].fit
    assert first.candidate == "actuator_stiffness"
    assert_allclose(first.values["k_x"], 0.6 * 3.0e4, rtol=0.10)
    assert result.error_after <= 0.2 * result.error_before


def test_extra_delay_is_found_within_20_us():
    truth = nominal_spec().with_parameter("ctrl", "extra_delay", 250e-6)
    result = calibrate(nominal_spec(), _measure(truth))
    first = result.effects[0].fit
    assert first.candidate == "time_delay"
    assert abs(first.values["delay"] - 250e-6) < 20e-6
    assert result.error_after <= 0.2 * result.error_before


def test_two_effects_together_are_both_found():
    truth = (nominal_spec().with_parameter("plant", "k_x", 0.6 * 3.0e4)
             .with_parameter("ctrl", "extra_delay", 250e-6))
    result = calibrate(nominal_spec(), _measure(truth))
    found = {e.fit.candidate: e.fit for e in result.effects}
    assert set(found) == {"actuator_stiffness", "time_delay"}
    assert_allclose(found["actuator_stiffness"].values["k_x"], 0.6 * 3.0e4, rtol=0.10)
    assert abs(found["time_delay"].values["delay"] - 250e-6) < 20e-6
    assert result.error_after <= 0.2 * result.error_before


@pytest.mark.parametrize("seed", [1, 2])
def test_data_the_model_fits_within_noise_gives_no_effect(seed):
    result = calibrate(nominal_spec(), _measure(nominal_spec(), noise=0.02, seed=seed))
    assert result.effects == ()
    assert result.error_after == result.error_before


def test_frequency_shift_of_a_uniformly_stiffer_machine_is_measured():
    """Scaling every stiffness and gain of the toy loop's plant by s^2 scales its frequencies by s."""
    from orchestrator.calibration.characterize import frequency_shift

    nominal = nominal_spec()
    truth = nominal.with_parameter("plant", "mass", 4.0 / 1.1 ** 2)   # frequencies up by 10 %
    data = _measure(truth)
    ratio, share = frequency_shift(nominal, data)
    assert ratio == pytest.approx(1.1, rel=0.01)
    assert share > 0.5

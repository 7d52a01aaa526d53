"""The reference on examples/hmbtr against the issue's independent reconstruction (issue 16).

The issue's author built a physically timed model of the HMBTR loop by hand from the same parameters
(rotor matrices, controller_discrete_ss, k_i = 4.435 N/A, k_x = -2767 N/m, exact ZOH, no computation delay)
and reported: bending mode at 482 Hz with damping ratio 0.001, peak input sensitivity 10.6 (DE) / 12.8 (NDE);
with one sample of computation delay: unstable, spectral radius 1.005 with a pole at 475 Hz. The reference
is built independently of that reconstruction; it must agree to the digits the issue gives.
"""

import json

import numpy as np
import pytest

from orchestrator.master import load_system
from orchestrator.reference import continuous_poles, reference_from_system, spectral_radius
from orchestrator.reference.timing_study import GAIN_READINGS, evaluate, gain_overrides

# The configuration the issue analysed (examples/hmbtr/parameters.ssv at the time), stated explicitly so
# that a later change of the example's reading does not change what this test checks.
ISSUE_LAW = {"kind": "siso", "channels": [1, 2], "channel_blocks": {
    str(ch): [{"type": "pid", "kp": 5.0, "ki": ki, "kd": 0.06, "tf": 0.000265},
              {"type": "lowpass", "order": 2, "frequency_hz": 600.0},
              {"type": "notch", "frequency_hz": 112.0, "depth_db": -20.0, "damping": 0.2},
              {"type": "notch", "frequency_hz": 480.0, "depth_db": -20.0, "damping": 0.2}]
    for ch, ki in ((1, 0.0), (2, 0.5))}}
ISSUE = {"controller.law": json.dumps(ISSUE_LAW), "controller.sample_period": 2e-4,
         "controller.sensor_gain": 8000.0, "amplifier.force_law": "nonlinear", "amplifier.current_gain": 0.0,
         "amplifier.position_stiffness": 0.0, "amplifier.amplifier_gain": 0.6, "amplifier.bandwidth_hz": 1350.0,
         "amplifier.bias_current": 0.5}


def _least_damped(ref, near_hz):
    s = continuous_poles(ref)
    s = s[(s.imag > 0) & (np.abs(np.abs(s) / (2 * np.pi) - near_hz) < 15.0)]
    k = np.argmin(-s.real / np.abs(s))
    return abs(s[k]) / (2 * np.pi), -s[k].real / abs(s[k])


def test_bending_mode_and_sensitivity_as_the_issue_reconstructed(built_examples):
    with load_system(built_examples / "hmbtr", overrides={**ISSUE, "controller.computation_delay": 0}) as system:
        ref = reference_from_system(system)
        result = evaluate(system, "issue")
    f, zeta = _least_damped(ref, 482.0)
    assert f == pytest.approx(482.0, abs=0.5)
    assert zeta == pytest.approx(0.0010, abs=0.00005)
    assert result.peaks[0] == pytest.approx(10.6, abs=0.05)
    assert result.peaks[1] == pytest.approx(12.8, abs=0.05)
    assert result.zones == ("D", "D")


def test_one_sample_of_computation_delay_is_unstable_as_the_issue_found(built_examples):
    with load_system(built_examples / "hmbtr", overrides={**ISSUE, "controller.computation_delay": 1}) as system:
        ref = reference_from_system(system)
    assert spectral_radius(ref) == pytest.approx(1.005, abs=0.0005)
    f, zeta = _least_damped(ref, 475.0)
    assert f == pytest.approx(475.0, abs=0.5) and zeta < 0


def test_magnetic_circuit_gains_are_the_ones_the_issue_used(built_examples):
    """k_i, k_x of the default (nonlinear) law linearized at the bias: 4.435 N/A, -2767 N/m."""
    from fmus.amplifier import AmplifierParameters, theoretical_gains

    k_i, k_x = theoretical_gains(AmplifierParameters.hmbtr_radial())
    assert k_i == pytest.approx(4.435, abs=5e-4) and k_x == pytest.approx(-2767, abs=0.5)
    assert GAIN_READINGS["magnetic circuit"] is None and gain_overrides("magnetic circuit") == {}
    # Table 8, measured: 0.59 lbf/A and -2.6 lbf/in in SI.
    g = GAIN_READINGS["Table 8 measured"]
    assert g[0] == pytest.approx(0.59 * 4.4482216152605) and g[1] == pytest.approx(-2.6 * 4.4482216152605 / 0.0254)

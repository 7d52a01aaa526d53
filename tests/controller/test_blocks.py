"""Discretization of the control blocks: Tustin identities, notch depth, low-pass cutoff."""

import json
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.controller import ControllerParameters, controller_ss, siso_continuous_tf
from fmus.controller.blocks import block_tf, discretize_block
from fmus.errors import DefinitionError

TS = 2e-4
FREQS_HZ = np.array([1.0, 10.0, 50.0, 112.0, 300.0, 600.0, 1500.0, 2400.0])


def _dresp(sysd, f_hz):
    return np.array(
        [
            sysd(np.exp(1j * 2 * math.pi * f * TS))[0, 0]
            if sysd.ninputs > 1
            else complex(np.squeeze(sysd(np.exp(1j * 2 * math.pi * f * TS))))
            for f in f_hz
        ]
    )


def _cresp(g, w):
    return np.array([complex(np.squeeze(g(1j * wk))) for wk in w])


@pytest.mark.parametrize(
    "block",
    [
        {"type": "pid", "kp": 5.0, "ki": 0.5, "kd": 0.06, "tf": 2.65e-4},
        {"type": "leadlag", "gain": 5.0, "zero_rad_s": 80.0, "pole_hz": 500.0},
        {"type": "viscoelastic3", "k1": 2010.8, "k2": 7862.1, "c": 7.8},
    ],
)
def test_tustin_equals_continuous_at_the_warped_frequency(block):
    # Tustin identity: H_d(exp(j w T)) = H_c(j (2/T) tan(w T / 2)) exactly.
    g, _ = block_tf(block, sample_period=TS)
    hd = _dresp(discretize_block(block, TS), FREQS_HZ)
    warped = 2 / TS * np.tan(math.pi * FREQS_HZ * TS)
    assert_allclose(hd, _cresp(g, warped), rtol=1e-8)


@pytest.mark.parametrize(
    "block",
    [
        {"type": "notch", "frequency_hz": 480.0, "depth_db": -20.0, "damping": 0.2},
        {"type": "lowpass", "order": 3, "frequency_hz": 500.0},
    ],
)
def test_prewarped_tustin_equals_continuous_at_the_prewarped_map(block):
    g, w0 = block_tf(block, sample_period=TS)
    hd = _dresp(discretize_block(block, TS), FREQS_HZ)
    mapped = w0 * np.tan(math.pi * FREQS_HZ * TS) / math.tan(w0 * TS / 2)
    assert_allclose(hd, _cresp(g, mapped), rtol=1e-8)


def test_notch_depth_at_centre_is_exact_after_discretization():
    for depth in (-10.0, -20.0, -40.0):
        block = {"type": "notch", "frequency_hz": 112.0, "depth_db": depth, "damping": 0.1}
        h = _dresp(discretize_block(block, TS), [112.0])[0]
        assert_allclose(20 * np.log10(abs(h)), depth, atol=1e-8)
        assert abs(np.angle(h)) < 1e-8  # symmetric notch: zero phase at the centre


def test_butterworth_magnitude_closed_form_and_cutoff():
    for order in (1, 2, 3):
        block = {"type": "lowpass", "order": order, "frequency_hz": 600.0}
        g, wc = block_tf(block, sample_period=TS)
        w = 2 * math.pi * FREQS_HZ
        assert_allclose(np.abs(_cresp(g, w)), 1 / np.sqrt(1 + (w / wc) ** (2 * order)), rtol=1e-10)
        assert_allclose(abs(_dresp(discretize_block(block, TS), [600.0])[0]), 1 / math.sqrt(2), rtol=1e-10)


def test_hmbtr_pid_chain_close_to_continuous_well_below_nyquist():
    """Up to 50 Hz (Nyquist/50) the discrete HMBTR law is within 1 % of the continuous one (1.5 % at
    100 Hz, next to the 112 Hz notch, whose flanks Tustin warps)."""
    p = ControllerParameters()
    sysd = controller_ss(p)
    f = np.array([1.0, 5.0, 20.0, 50.0])
    for ch, k in ((1, 0), (2, 1)):
        hd = np.array([sysd(np.exp(1j * 2 * math.pi * fk * TS))[k, k] for fk in f])
        hc = _cresp(siso_continuous_tf(p, ch), 2 * math.pi * f)
        assert_allclose(-hd, hc, rtol=1e-2)  # the controller applies u = -G v


def test_viscoelastic_laws_limits():
    g3, _ = block_tf({"type": "viscoelastic3", "k1": 2.0, "k2": 3.0, "c": 0.5}, sample_period=TS)
    assert_allclose(abs(_cresp(g3, [1e-6])[0]), 2.0, rtol=1e-6)
    assert_allclose(abs(_cresp(g3, [1e9])[0]), 5.0, rtol=1e-6)
    g4, _ = block_tf(
        {"type": "viscoelastic4", "k1": 2.0, "k2": 3.0, "c1": 0.1, "c2": 0.5, "tf": 1e-9}, sample_period=TS
    )
    assert_allclose(abs(_cresp(g4, [1e-6])[0]), 2.0, rtol=1e-6)


def test_bad_blocks_are_reported_with_their_field():
    with pytest.raises(DefinitionError, match="unknown block type"):
        block_tf({"type": "magic"}, sample_period=TS)
    with pytest.raises(DefinitionError, match="Nyquist"):
        discretize_block({"type": "notch", "frequency_hz": 3000.0}, TS)
    with pytest.raises(DefinitionError, match="law"):
        ControllerParameters(law="{not json")
    with pytest.raises(DefinitionError, match="channels"):
        ControllerParameters(law=json.dumps({"kind": "siso", "channels": [5], "blocks": []}))

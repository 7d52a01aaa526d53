"""Amplifier current loop: exact first-order response, voltage-limited slew, linear model."""

import math

import numpy as np
from numpy.testing import assert_allclose

from fmus.amplifier import AmplifierActuator, AmplifierParameters, amplifier_ss, step_coil_currents
from fmus.amplifier.actuator import coil_inductance, linear_gains


def test_step_response_is_the_first_order_exponential():
    p = AmplifierParameters.hmbtr_radial()
    amp = AmplifierActuator(p, 1)
    u, h, n = 0.5, 1e-4, 20
    omega = 2 * math.pi * p.bandwidth_hz
    ic = []
    for _ in range(n):
        amp.step([u], h)
        ic.append(amp.control_current[0])
    t = h * np.arange(1, n + 1)
    assert_allclose(ic, p.amplifier_gain * u * (1 - np.exp(-omega * t)), rtol=1e-12)


def test_voltage_limited_slew_matches_ramp_then_exponential():
    # R = 0: di/dt = min(omega (i* - i), V/L) -> ramp at V/L until omega (i* - i) = V/L, then exponential
    p = AmplifierParameters.hmbtr_radial().with_(supply_voltage=5.0, coil_resistance=0.0)
    L, omega = coil_inductance(p), 2 * math.pi * p.bandwidth_hz
    i0, target = 0.0, 3.0
    i_s = target - p.supply_voltage / (L * omega)
    t_s = (i_s - i0) * L / p.supply_voltage
    for t in (0.5 * t_s, 2 * t_s):
        got = step_coil_currents(p, np.array([i0]), np.array([target]), t)[0]
        expected = (
            i0 + p.supply_voltage / L * t
            if t < t_s
            else target - (target - i_s) * math.exp(-omega * (t - t_s))
        )
        assert_allclose(got, expected, rtol=1e-6)


def test_current_limits_clip_the_coil_commands():
    p = AmplifierParameters.hmbtr_radial()
    amp = AmplifierActuator(p, 1)
    for _ in range(200):
        amp.step([100.0], 1e-4)
    assert_allclose(amp.i1, p.coil_current_max, rtol=1e-9)
    assert_allclose(amp.i2, p.coil_current_min, atol=1e-9)


def test_amplifier_ss_pole_dc_gain_and_feedthrough():
    p = AmplifierParameters.hmbtr_radial()
    sys = amplifier_ss(p)
    k_i, k_x = linear_gains(p)
    assert_allclose(sys.poles(), [-2 * math.pi * 1350.0], rtol=1e-12)
    dc = sys.dcgain()
    assert_allclose(dc, [[k_i * 0.6, -k_x], [0.6, 0.0]], rtol=1e-12)


def test_linear_mode_matches_amplifier_ss_discretized():
    p = AmplifierParameters.hmbtr_radial().with_(force_law="linear")
    import control

    h = 2e-4
    sysd = control.sample_system(amplifier_ss(p), h, method="zoh")
    amp = AmplifierActuator(p, 1)
    rng = np.random.default_rng(0)
    u = 0.3 * rng.standard_normal(30)
    x = 1e-5 * rng.standard_normal(30)
    xs = np.zeros(1)
    for k in range(30):
        f_ref = (sysd.C @ xs + sysd.D @ [u[k], x[k]])[0]
        assert_allclose(amp.force([x[k]])[0], f_ref, rtol=1e-9, atol=1e-12)
        xs = sysd.A @ xs + sysd.B @ [u[k], x[k]]
        amp.step([u[k]], h)

"""Sampled controller: timing independent of the communication step, delay, converters, consistency."""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.controller import ControllerParameters, SampledController, controller_discrete_ss
from fmus.controller.converters import quantize
from fmus.errors import DefinitionError

TS = 2e-4


def _run(params, y_of_t, h, t_end):
    c = SampledController(params)
    n = round(t_end / h)
    out = []
    for k in range(n):
        t = k * h
        c.y[:2] = y_of_t(t)
        out.append(c.outputs()[:2].copy())
        c.do_step(t, h)
    return np.array(out)


def _y(t):
    return 1e-5 * np.array([np.sin(2 * np.pi * 37 * t), np.cos(2 * np.pi * 53 * t)])


def _y_held(t):
    """The sensor signal sampled at the controller instants (what the controller sees)."""
    return _y(np.floor(t / TS + 1e-9) * TS)


def test_outputs_at_samples_do_not_depend_on_the_communication_step():
    p = ControllerParameters(quantization=False)
    fine = _run(p, _y_held, TS / 4, 0.02)
    coarse = _run(p, _y_held, TS, 0.02)
    assert_allclose(fine[::4], coarse, rtol=1e-12, atol=1e-15)
    # held between samples
    assert_allclose(fine[1::4], fine[::4], rtol=0, atol=0)


def test_sampled_controller_equals_controller_discrete_ss():
    p = ControllerParameters(quantization=False)
    A, B, C, D, _ = controller_discrete_ss(p)
    out = _run(p, _y, TS, 0.01)
    x = np.zeros(A.shape[0])
    ref = []
    for k in range(len(out)):
        v = p.sensor_gain * _y(k * TS)
        ref.append(C @ x + D @ v)
        x = A @ x + B @ v
    assert_allclose(out, np.array(ref), rtol=1e-10, atol=1e-12)


def test_computation_delay_shifts_the_output_by_one_sample():
    p0 = ControllerParameters(quantization=False)
    p1 = ControllerParameters(quantization=False, computation_delay=1)
    o0, o1 = _run(p0, _y, TS, 0.01), _run(p1, _y, TS, 0.01)
    assert_allclose(o1[1:], o0[:-1], rtol=1e-12, atol=1e-15)
    assert_allclose(o1[0], 0.0)


def test_excitation_is_added_to_the_control_voltage_on_every_channel():
    p = ControllerParameters(quantization=False)
    c = SampledController(p)
    c.exc[:] = [0.1, -0.2, 0.3, 0.4]
    assert_allclose(c.outputs(), [0.1, -0.2, 0.3, 0.4], atol=1e-15)


def test_quantization_rounds_to_the_lsb_and_clips():
    lsb = 20.0 / 2**12
    assert_allclose(
        quantize([0.4 * lsb, 0.6 * lsb, -1.4 * lsb, 50.0], bits=12, full_scale=10.0), [0.0, lsb, -lsb, 10.0]
    )


def test_unused_channels_stay_at_zero_and_gain_units_a_per_m_scale():
    law = {
        "kind": "siso",
        "channels": [3],
        "blocks": [{"type": "gain", "k": 2891.0}],
        "gain_units": "A/m",
        "amplifier_gain": 0.6,
    }
    p = ControllerParameters(law=json.dumps(law), quantization=False)
    c = SampledController(p)
    c.y[:] = 1e-6
    u = c.outputs()
    assert_allclose(u[[0, 1, 3]], 0.0)
    # 2891 A/m * 1e-6 m / 0.6 A/V, negative feedback
    assert_allclose(u[2], -2891.0 * 1e-6 / 0.6, rtol=1e-12)


def test_parameters_from_ssv_style_values_and_bad_values():
    p = ControllerParameters.from_fmu_parameters(
        {"quantization": "false", "adc_bits": "12", "sample_period": "1e-4"}
    )
    assert p.quantization is False and p.adc_bits == 12 and p.sample_period == 1e-4
    with pytest.raises(DefinitionError, match="ctl.ssv: quantization"):
        ControllerParameters.from_fmu_parameters({"quantization": "maybe"}, file="ctl.ssv")
    with pytest.raises(DefinitionError, match="adc_bits"):
        ControllerParameters.from_fmu_parameters({"adc_bits": 12.5})
    with pytest.raises(DefinitionError, match="sample_period"):
        ControllerParameters.from_fmu_parameters({"sample_period": -1.0})


def test_several_samples_per_communication_step_run_at_the_controller_period():
    """h = 3 Ts with a constant input: three samples per step, the output after each step equals the
    Ts-stepped run at the same instants (the law's step response is sampled, not the macro step)."""
    p = ControllerParameters(quantization=False)
    const = lambda t: np.array([1e-6, -2e-6])  # noqa: E731
    fine = _run(p, const, TS, 0.03)
    coarse = _run(p, const, 3 * TS, 0.03)
    assert_allclose(coarse, fine[::3], rtol=1e-12, atol=1e-15)

"""Sampled controller: the sampled-data timing convention (fmus/controller/sampled.py), converters, errors.

Every expectation below is derived from the convention, not from running the code: samples at t_k = k Ts
taken in the step that starts at (or contains) t_k from the inputs held in it; c_k = DAC(w_k + e_k);
the DAC signal delayed by D = computation_delay Ts + extra_delay; the output read after a step is that
signal's average over the step.
"""

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.controller import ControllerParameters, SampledController, controller_discrete_ss
from fmus.controller.converters import quantize
from fmus.errors import DefinitionError

TS = 2e-4


def _run(params, y_of_t, h, t_end, exc_of_t=None):
    """Outputs read after each step (rows = steps, channels 1-2); inputs set at the step's start."""
    c = SampledController(params)
    n = round(t_end / h)
    out = []
    for k in range(n):
        t = k * h
        c.y[:2] = y_of_t(t)
        if exc_of_t is not None:
            c.exc[:2] = exc_of_t(t)
        c.do_step(t, h)
        out.append(c.outputs()[:2].copy())
    return np.array(out)


def _y(t):
    return 1e-5 * np.array([np.sin(2 * np.pi * 37 * t), np.cos(2 * np.pi * 53 * t)])


def _y_held(t):
    """The sensor signal held over each controller period (what the ADC sees at t_k)."""
    return _y(np.floor(t / TS + 1e-9) * TS)


def _commands(params, y_of_t, n):
    """The DAC commands c_k = Cd x_k + Dd v_k (no quantization, no excitation), k = 0..n-1."""
    A, B, C, D, _ = controller_discrete_ss(params)
    x, out = np.zeros(A.shape[0]), []
    for k in range(n):
        v = params.sensor_gain * y_of_t(k * TS)
        out.append(C @ x + D @ v)
        x = A @ x + B @ v
    return np.array(out)


def test_h_equal_ts_output_is_the_command_of_the_sample_taken_in_the_step():
    p = ControllerParameters(quantization=False)
    out = _run(p, _y, TS, 0.01)
    assert_allclose(out, _commands(p, _y, len(out)), rtol=1e-10, atol=1e-12)


def test_h_quarter_ts_holds_the_command_over_the_four_steps_of_its_period():
    p = ControllerParameters(quantization=False)
    fine = _run(p, _y_held, TS / 4, 0.02)
    c = _commands(p, _y, len(fine) // 4)
    for j in range(4):
        assert_allclose(fine[j::4], c, rtol=1e-10, atol=1e-12)


def test_inputs_between_samples_are_not_seen():
    """With h = Ts/4 the ADC reads only the inputs of the step that starts at t_k."""
    p = ControllerParameters(quantization=False)
    assert_allclose(_run(p, _y, TS / 4, 0.01), _run(p, _y_held, TS / 4, 0.01), rtol=0, atol=0)


def test_computation_delay_shifts_the_output_by_one_sample():
    p1 = ControllerParameters(quantization=False, computation_delay=1)
    o1 = _run(p1, _y, TS, 0.01)
    c = _commands(p1, _y, len(o1))
    assert_allclose(o1[1:], c[:-1], rtol=1e-10, atol=1e-12)
    assert_allclose(o1[0], 0.0, atol=0)


def test_fractional_delay_with_h_quarter_ts_weights_the_overlaps():
    """D = 0.3 Ts, h = Ts/4: over the step [t_k + j h, t_k + (j+1) h] the DAC shows c_{k-1} until
    t_k + 0.3 Ts, then c_k, so the averages are c_{k-1}, 0.2 c_{k-1} + 0.8 c_k, c_k, c_k."""
    p = ControllerParameters(quantization=False, extra_delay=0.3 * TS)
    fine = _run(p, _y_held, TS / 4, 0.01)
    c = _commands(p, _y, len(fine) // 4)
    prev = np.vstack([np.zeros((1, 2)), c[:-1]])
    assert_allclose(fine[0::4], prev, rtol=1e-9, atol=1e-12)
    assert_allclose(fine[1::4], 0.2 * prev + 0.8 * c, rtol=1e-9, atol=1e-12)
    assert_allclose(fine[2::4], c, rtol=1e-9, atol=1e-12)
    assert_allclose(fine[3::4], c, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("delay_samples", [0.0, 0.45, 1.7])
def test_average_over_a_period_does_not_depend_on_the_step(delay_samples):
    """The output is an average of the same DAC signal: four quarter-step averages make the Ts average."""
    p = ControllerParameters(quantization=False, extra_delay=delay_samples * TS)
    fine = _run(p, _y_held, TS / 4, 0.01)
    coarse = _run(p, _y_held, TS, 0.01)
    assert_allclose(fine.reshape(-1, 4, 2).mean(axis=1), coarse, rtol=1e-9, atol=1e-12)


def test_several_samples_per_step_average_their_commands():
    """h = 3 Ts with a constant input: the output after the step is the mean of its three commands."""
    p = ControllerParameters(quantization=False)
    const = lambda t: np.array([1e-6, -2e-6])  # noqa: E731
    coarse = _run(p, const, 3 * TS, 0.03)
    c = _commands(p, const, 3 * len(coarse))
    assert_allclose(coarse, c.reshape(-1, 3, 2).mean(axis=1), rtol=1e-10, atol=1e-15)


def test_excitation_is_sampled_with_the_sensor_and_output_has_no_feedthrough():
    p = ControllerParameters(quantization=False)
    c = SampledController(p)
    c.exc[:] = [0.1, -0.2, 0.3, 0.4]
    assert_allclose(c.outputs(), 0.0, atol=0)  # before the first step
    c.do_step(0.0, TS)
    # y = 0: the law's command is zero, the sampled excitation passes on every channel
    assert_allclose(c.outputs(), [0.1, -0.2, 0.3, 0.4], atol=1e-15)
    c.exc[:] = 5.0
    c.y[:] = 1e-3
    assert_allclose(c.outputs(), [0.1, -0.2, 0.3, 0.4], atol=1e-15)  # setting inputs changes nothing


def test_excitation_goes_through_the_dac_on_used_channels_only():
    p = ControllerParameters(quantization=True, dac_bits=12, dac_range=10.0)
    lsb = 20.0 / 2**12
    c = SampledController(p)
    c.exc[:] = 0.4 * lsb
    c.do_step(0.0, TS)
    # channels 1-2 (the law's): DAC(0 + 0.4 lsb) = 0; channels 3-4: the excitation itself
    assert_allclose(c.outputs(), [0.0, 0.0, 0.4 * lsb, 0.4 * lsb], atol=1e-15)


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
    c.do_step(0.0, TS)
    u = c.outputs()
    assert_allclose(u[[0, 1, 3]], 0.0)
    # 2891 A/m * 1e-6 m / 0.6 A/V, negative feedback
    assert_allclose(u[2], -2891.0 * 1e-6 / 0.6, rtol=1e-12)


def test_sample_clock_starts_at_the_start_time():
    """t0 = 0.5 s: the first sample is at t0, and a step that starts 1e-8 Ts before an instant takes it."""
    p = ControllerParameters(quantization=False)
    c = SampledController(p, start_time=0.5)
    c.y[:2] = 1e-6
    c.do_step(0.5 - 1e-8 * TS, TS)
    ref = _commands(p, lambda t: np.array([1e-6, 1e-6]), 1)[0]
    assert c.k_next == 1
    assert_allclose(c.outputs()[:2], ref, rtol=1e-6)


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
    with pytest.raises(DefinitionError, match="computation_delay"):
        ControllerParameters.from_fmu_parameters({"computation_delay": 2})


def test_delay_longer_than_ten_periods_and_bad_steps_are_refused():
    with pytest.raises(DefinitionError, match="extra_delay"):
        SampledController(ControllerParameters(extra_delay=10.5 * TS))
    SampledController(ControllerParameters(extra_delay=10 * TS))  # the limit itself is allowed
    c = SampledController(ControllerParameters())
    for h in (0.0, -TS, float("nan")):
        with pytest.raises(DefinitionError, match="step"):
            c.do_step(0.0, h)

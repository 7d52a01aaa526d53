"""The HMBTR closed loop co-simulated from examples/hmbtr against its analytic model.

The analytic model (orchestrator.linear_providers + linear_system) is built from the same SSP parameter
values and physics objects, with the master's coupling delays; in the linear regime (linear force law,
bidirectional coil currents, ideal converters) the two must agree to rounding, far inside the 1 % RMS the
issue asks for. Communication step 200 us = the controller period.
"""

import control
import numpy as np
import pytest

from orchestrator.linear_providers import loop_from_system
from orchestrator.master import load_system, simulate

H = 2e-4
LINEAR = {"amplifier.force_law": "linear", "amplifier.coil_current_min": -3.75,
          "controller.quantization": False, **{f"rotor.initial.{s}.x": 0.0 for s in
                                                     ("AMB_DE", "AMB_NDE", "sensor_DE", "sensor_NDE")}}
SIGNALS = {
    "step": lambda t: 0.1 * (t >= 0.01),
    "sine": lambda t: 0.1 * np.sin(2 * np.pi * 70.0 * t),
}


def _compare(example, algorithm, signal, stop_time):
    system = load_system(example, overrides=LINEAR)
    n = int(round(stop_time / H))
    t = np.arange(n + 1) * H
    cosim = simulate(system, stop_time=stop_time, step_size=H, algorithm=algorithm,
                     inputs={"exc_NDE_x": SIGNALS[signal]})
    ss = loop_from_system(system, step_size=H, algorithm=algorithm).state_space()
    u = np.zeros((len(ss.input_labels), n + 1))
    u[list(ss.input_labels).index("exc_NDE_x")] = SIGNALS[signal](t)
    _, y = control.forced_response(ss, T=t, U=u)
    system.close()
    return {name: (cosim[name], y[k]) for k, name in enumerate(ss.output_labels)}


def _rel_rms(a, b):
    return np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2))


@pytest.mark.parametrize("signal", ["step", "sine"])
def test_gauss_seidel_cosimulation_equals_analytic_closed_loop(built_examples, signal):
    for name, (cosim, analytic) in _compare(built_examples / "hmbtr", "gauss_seidel", signal, 0.3).items():
        assert np.abs(analytic).max() > 1e-4, name  # the excitation really moves the rotor
        assert _rel_rms(cosim, analytic) < 1e-9, name


def test_jacobi_cosimulation_equals_analytic_closed_loop_while_linear(built_examples):
    # Jacobi at 200 us is unstable for this loop (next test); compare over the first 60 ms, where the
    # growth is still far from any limit.
    for name, (cosim, analytic) in _compare(built_examples / "hmbtr", "jacobi", "step", 0.06).items():
        assert _rel_rms(cosim, analytic) < 1e-9, name


def test_jacobi_delays_destabilize_the_478_hz_mode_at_200_us(built_examples):
    """Jacobi adds one macro step on each of the three loop connections (sensor, command, force); the
    analytic model predicts a growing mode near the 478 Hz bending mode, Gauss-Seidel has none."""
    system = load_system(built_examples / "hmbtr", overrides=LINEAR)
    ev_j = np.linalg.eigvals(loop_from_system(system, step_size=H, algorithm="jacobi").state_space().A)
    ev_g = np.linalg.eigvals(loop_from_system(system, step_size=H, algorithm="gauss_seidel").state_space().A)
    system.close()
    unstable = ev_j[np.abs(ev_j) > 1]
    assert unstable.size == 2
    f = abs(np.angle(unstable[0])) / (2 * np.pi * H)
    assert 440 < f < 500
    assert np.abs(ev_g).max() < 1.0


def test_run_levitates_the_rotor_from_an_offset(built_examples):
    """Nominal (nonlinear force law, current limits, 16-bit converters) from 0.1 mm off centre."""
    system = load_system(built_examples / "hmbtr", parameter_set="levitation")
    r = simulate(system, stop_time=0.5, step_size=H, algorithm="gauss_seidel")
    system.close()
    y = np.column_stack([r["y_DE_x"], r["y_NDE_x"]]) / 8000.0  # sensor volts -> m
    assert np.abs(y[0]).max() > 5e-5          # it did start off centre
    assert np.abs(y[-250:]).max() < 5e-6      # last 50 ms within 5 um of centre

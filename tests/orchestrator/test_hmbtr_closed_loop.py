"""The HMBTR closed loop co-simulated from examples/hmbtr against its analytic model.

The analytic model (orchestrator.linear_providers + linear_system) is built from the same SSP parameter
values and physics objects, with the master's coupling timing and the controller's sampled-data
convention (fmus/controller/sampled.py); in the linear regime (linear force law, bidirectional coil
currents, ideal converters) the two must agree to rounding, far inside the 1 % RMS the issue asks for.
Communication steps: 200 us = the controller period, and 50 us = Ts/4 (the controller then samples every
4th macro step: an N-periodic loop, simulated by ``LoopSpec.periodic_system``).
"""

from dataclasses import replace

import numpy as np
import pytest

from orchestrator.linear_providers import loop_from_system
from orchestrator.master import execution_order, load_system, simulate

TS = 2e-4
LINEAR = {"amplifier.force_law": "linear", "amplifier.coil_current_min": -3.75,
          "controller.quantization": False, **{f"rotor.initial.{s}.x": 0.0 for s in
                                                     ("AMB_DE", "AMB_NDE", "sensor_DE", "sensor_NDE")}}
SIGNALS = {
    "step": lambda t: 0.1 * (t >= 0.01),
    "sine": lambda t: 0.1 * np.sin(2 * np.pi * 70.0 * t),
}


def _compare(example, algorithm, signal, stop_time, h=TS):
    system = load_system(example, overrides=LINEAR)
    n = int(round(stop_time / h))
    t = np.arange(n + 1) * h
    cosim = simulate(system, stop_time=stop_time, step_size=h, algorithm=algorithm,
                     inputs={"exc_NDE_x": SIGNALS[signal]})
    ps = loop_from_system(system, step_size=h, algorithm=algorithm).periodic_system()
    u = np.zeros((len(ps.inputs), n + 1))
    u[list(ps.inputs).index("exc_NDE_x")] = SIGNALS[signal](t)
    y = ps.simulate(u)
    system.close()
    assert ps.period == round(TS / h)
    return {name: (cosim[name], y[k]) for k, name in enumerate(ps.outputs)}


def _rel_rms(a, b):
    return np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2))


@pytest.mark.parametrize(("signal", "h", "stop"), [("step", TS, 0.3), ("sine", TS, 0.3), ("sine", TS / 4, 0.1)])
def test_gauss_seidel_cosimulation_equals_analytic_closed_loop(built_examples, signal, h, stop):
    for name, (cosim, analytic) in _compare(built_examples / "hmbtr", "gauss_seidel", signal, stop, h).items():
        assert np.abs(analytic).max() > 1e-4, name  # the excitation really moves the rotor
        assert _rel_rms(cosim, analytic) < 1e-9, name


@pytest.mark.parametrize("h", [TS, TS / 4])
def test_jacobi_cosimulation_equals_analytic_closed_loop_while_linear(built_examples, h):
    # Jacobi at 200 us is unstable for this loop (next test); compare over the first 60 ms, where the
    # growth is still far from any limit.
    for name, (cosim, analytic) in _compare(built_examples / "hmbtr", "jacobi", "step", 0.06, h).items():
        assert _rel_rms(cosim, analytic) < 1e-9, name


def test_the_sampled_controller_steps_first_under_gauss_seidel(built_examples):
    """The controller FMU declares itself sampled-data (VendorAnnotation): whatever the SSD order, it is
    first, so it samples the rotor output of the step's start (the ADC at t_k)."""
    system = load_system(built_examples / "hmbtr")
    try:
        # without the SSD's explicit order (next test) the master computes it
        computed = execution_order(replace(system, structure=replace(system.structure, order=None)))
        declared = execution_order(system)
    finally:
        system.close()
    assert computed == ("controller", "rotor", "amplifier")
    assert declared == ("controller", "amplifier", "rotor")  # examples/hmbtr/SystemStructure.ssd


def _poles_hz(loop, h):
    p = loop.poles()
    s = np.log(p[np.abs(p) > 1e-9]) / h  # the zero poles of shift registers have no frequency
    return s, np.abs(s.imag) / (2 * np.pi), -s.real / np.abs(s)


def test_jacobi_delays_destabilize_the_loop_at_200_us(built_examples):
    """Jacobi adds one macro step on each of the three loop connections (sensor, command, force) on top
    of the physical loop: at 200 us the loop is unstable (a growing mode near 250 Hz, where the PID's
    phase lead is spent). Gauss-Seidel with the controller first keeps only the plant's own coupling
    error, so the 479 Hz bending mode's damping ratio is within 3e-4 of its fine-step value."""
    system = load_system(built_examples / "hmbtr", overrides=LINEAR)
    jac = loop_from_system(system, step_size=TS, algorithm="jacobi")
    gs = loop_from_system(system, step_size=TS, algorithm="gauss_seidel")
    fine = loop_from_system(system, step_size=TS / 16, algorithm="gauss_seidel")
    system.close()
    p = jac.poles()
    k = np.argmax(np.abs(p))
    assert np.abs(p[k]) > 1.0005 and 200 < abs(np.angle(p[k])) / (2 * np.pi * TS) < 300
    assert np.abs(gs.poles()).max() < 1.0

    def bending(loop, h):
        _, f, z = _poles_hz(loop, h)
        return z[(f > 440) & (f < 520)].min()

    assert abs(bending(gs, TS) - bending(fine, TS / 16)) < 3e-4


def test_gauss_seidel_converges_at_second_order_as_the_step_shrinks(built_examples):
    """The bending mode's damping ratio at h = Ts/N for N = 1, 2, 4, 8: with the controller first and the
    amplifier's step-averaged force (axis_k.F_mean) into the rotor the coupling error falls as h^2 (ratio
    of successive differences ~ 4)."""
    system = load_system(built_examples / "hmbtr", overrides=LINEAR)
    zetas = []
    for N in (1, 2, 4, 8):
        _, f, z = _poles_hz(loop_from_system(system, step_size=TS / N, algorithm="gauss_seidel"), TS / N)
        zetas.append(z[(f > 440) & (f < 520)].min())
    system.close()
    d = np.diff(zetas)
    ratios = d[:-1] / d[1:]
    assert np.all((ratios > 3.0) & (ratios < 5.0)), zetas


def test_run_levitates_the_rotor_from_an_offset(built_examples):
    """Nominal (nonlinear force law, current limits, 16-bit converters) from 0.1 mm off centre, with the
    example's declared scheme, order and step (Ts/4)."""
    system = load_system(built_examples / "hmbtr", parameter_set="levitation")
    h = system.structure.step_size
    assert abs(h - TS / 4) < 1e-12 and system.structure.algorithm == "gauss_seidel"
    r = simulate(system, stop_time=0.5, step_size=h, algorithm="gauss_seidel")
    system.close()
    y = np.column_stack([r["y_DE_x"], r["y_NDE_x"]]) / 8000.0  # sensor volts -> m
    assert np.abs(y[0]).max() > 5e-5          # it did start off centre
    assert np.abs(y[-500:]).max() < 5e-6      # last 50 ms within 5 um of centre

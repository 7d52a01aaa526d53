"""examples/hmbtr_modal: the modal controller (thesis eqs. 32-39) levitates the Appendix B rotor, and its
analytic loop equals its co-simulation (the pattern of tests/orchestrator/test_hmbtr_closed_loop.py: in the
linear regime the two must agree to rounding)."""

import json
import tomllib
from pathlib import Path

import control
import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.amplifier import AmplifierParameters, linear_gains
from orchestrator.analysis import system_loop
from orchestrator.analysis.loop import spectral_radius
from orchestrator.linear_providers import loop_from_system
from orchestrator.master import load_system, simulate
from orchestrator.ssp import read_ssp

ROOT = Path(__file__).resolve().parents[2]
H = 2e-4
LINEAR = {"amplifier.force_law": "linear", "amplifier.coil_current_min": -3.75, "controller.quantization": False}


def _law_and_amplifier():
    s = read_ssp(ROOT / "examples" / "hmbtr_modal")
    try:
        ctl = {k: getattr(v, "value", v) for k, v in s.parameters["controller"].items()}
        amp = {k: getattr(v, "value", v) for k, v in s.parameters["amplifier"].items()}
    finally:
        s.cleanup()
    return json.loads(ctl["law"]), amp


def test_modal_law_uses_the_rotor_metadata_distances_and_the_amplifier_gains():
    law, amp = _law_and_amplifier()
    meta = tomllib.loads((ROOT / "examples" / "hmbtr" / "rotor.toml").read_text())["metadata"]
    assert law["kind"] == "modal"
    assert law["amb_distances"] == [meta["L_AMB_DE_m"], meta["L_AMB_NDE_m"]]
    assert law["sensor_distances"] == [meta["L_sens_DE_m"], meta["L_sens_NDE_m"]]
    # The k_x compensation must cancel this amplifier's own linearized negative stiffness.
    k_i, k_x = linear_gains(AmplifierParameters.from_fmu_parameters(amp))
    comp = law["kx_compensation"]
    assert_allclose([comp["k_i"], comp["k_x"], comp["k_a"]], [k_i, k_x, amp["amplifier_gain"]], rtol=1e-12)


def test_analytic_modal_loop_is_stable(built_examples):
    loop = system_loop(built_examples / "hmbtr_modal")
    assert loop.algorithm == "gauss_seidel"
    assert spectral_radius(loop) < 0.999


@pytest.mark.parametrize("signal", ["step", "sine"])
def test_cosimulation_equals_analytic_modal_loop(built_examples, signal):
    fn = {"step": lambda t: 0.1 * (t >= 0.01), "sine": lambda t: 0.1 * np.sin(2 * np.pi * 70.0 * t)}[signal]
    system = load_system(built_examples / "hmbtr_modal", overrides=LINEAR)
    n = 1500
    t = np.arange(n + 1) * H
    cosim = simulate(system, stop_time=n * H, step_size=H, algorithm="gauss_seidel", inputs={"exc_DE_x": fn})
    ss = loop_from_system(system, step_size=H, algorithm="gauss_seidel").state_space()
    system.close()
    u = np.zeros((len(ss.input_labels), n + 1))
    u[list(ss.input_labels).index("exc_DE_x")] = fn(t)
    _, y = control.forced_response(ss, T=t, U=u)
    for k, name in enumerate(ss.output_labels):
        assert np.abs(y[k]).max() > 1e-3, name  # the excitation moves both sensors (MIMO law)
        rel = np.sqrt(np.mean((cosim[name] - y[k]) ** 2) / np.mean(y[k] ** 2))
        assert rel < 1e-9, name


def test_modal_controller_levitates_the_rotor_from_an_offset(built_examples):
    """Nominal nonlinear actuator, current limits, 16-bit converters, 0.1 mm off centre."""
    system = load_system(built_examples / "hmbtr_modal", parameter_set="levitation")
    r = simulate(system, stop_time=0.5, step_size=H, algorithm="gauss_seidel")
    system.close()
    y = np.column_stack([r["y_DE_x"], r["y_NDE_x"]]) / 8000.0  # sensor volts -> m
    assert np.abs(y[0]).max() > 5e-5
    assert np.abs(y[-250:]).max() < 5e-6

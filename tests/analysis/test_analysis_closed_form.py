"""Sensitivity, compliance and unbalance response of a SISO loop against the closed forms (tests/analysis/
_toy_siso.py): the analyses only add system connectors to the loop, so they must agree to rounding."""

import numpy as np
import pytest
from _toy_siso import closed_form, toy_loop
from numpy.testing import assert_allclose

from orchestrator.analysis import (
    analytic_compliance,
    analytic_sensitivity,
    command_path,
    frequency_grid,
    nyquist_hz,
    unbalance_response,
)
from orchestrator.errors import RotorcosimError, WiringError
from orchestrator.iso14839 import sensitivity_zone, unbalance_force

F = np.geomspace(0.5, 499.0, 400)


def test_command_path_follows_the_exc_to_u_rule():
    path = command_path(toy_loop(), "exc")
    assert path.excitation == ("controller", "ch_1.exc")
    assert path.command == ("controller", "ch_1.u")


def test_sensitivity_equals_one_over_one_plus_loop_gain():
    r = analytic_sensitivity(toy_loop(), frequency_hz=F)
    S, _ = closed_form(F)
    assert r.channels == ("exc",)
    assert_allclose(r.S[:, 0], S, rtol=1e-12, atol=1e-14)


def test_default_grid_finds_the_closed_form_peak_and_zone():
    # k P has its phase crossover at Nyquist for this first-order loop, so |S| grows to Nyquist:
    # the grid must reach (just below) it and the peak is the closed form's there.
    loop = toy_loop(k=40.0)
    r = analytic_sensitivity(loop)
    S_nyq = abs(closed_form(nyquist_hz(loop) * (1 - 1e-6), k=40.0)[0])
    assert_allclose(r.peak[0], S_nyq, rtol=1e-6)
    assert r.zones[0] == sensitivity_zone(S_nyq)
    assert r.frequency_hz.max() < nyquist_hz(loop)


def test_compliance_equals_plant_over_one_plus_loop_gain():
    c = analytic_compliance(
        toy_loop(), force_input=("plant", "F"), displacement_outputs={"x": ("plant", "x")}, frequency_hz=F
    )
    _, C = closed_form(F)
    assert_allclose(c.H[:, 0], C, rtol=1e-12, atol=1e-16)
    assert_allclose(c.peak[0], np.abs(C).max(), rtol=1e-12)


def test_unbalance_response_is_compliance_times_m_e_omega_squared():
    speeds = np.linspace(1.0, 400.0, 50)
    me = 2.16e-5
    u = unbalance_response(
        toy_loop(),
        speed_hz=speeds,
        unbalance_kg_m=me,
        force_input=("plant", "F"),
        displacement_outputs={"x": ("plant", "x")},
        actuator_outputs={"x": ("controller", "ch_1.u")},
        clearance_min_m=1.0,
        peak_capacity_n=1.0,
    )
    S, C = closed_form(speeds)
    force = unbalance_force(speeds, unbalance_kg_m=me)
    assert_allclose(u.force_n, me * (2 * np.pi * speeds) ** 2, rtol=1e-14)
    assert_allclose(u.displacement_m[:, 0], C * force, rtol=1e-12)
    # The command's response to a force at the plant input is -k times the displacement.
    assert_allclose(u.actuator_force_n[:, 0], -4.0 * C * force, rtol=1e-12)
    assert_allclose(u.displacement_check.peak[0], np.abs(C * force).max(), rtol=1e-12)
    assert u.displacement_check.limit == pytest.approx(0.3)


def test_unstable_loop_is_refused():
    # a - k b = 0.95 - 100 * 0.02 = -1.05: the closed-loop pole is outside the unit circle.
    with pytest.raises(RotorcosimError, match="unstable"):
        analytic_sensitivity(toy_loop(k=100.0), frequency_hz=F)


def test_input_without_an_exc_target_is_refused():
    loop = toy_loop()
    with pytest.raises(WiringError, match="no input 'nope'"):
        command_path(loop, "nope")
    from dataclasses import replace

    bad = replace(loop, system_inputs={"F_in": ((("plant", "F"), 1.0),)})
    with pytest.raises(WiringError, match=r"exactly one '\*\.exc'"):
        command_path(bad, "F_in")


def test_frequency_grid_stays_below_nyquist_and_is_sorted():
    f = frequency_grid(2500.0, points=1000)
    assert f[0] == pytest.approx(0.5) and f[-1] < 2500.0
    assert np.all(np.diff(f) > 0)

"""ISO 14839-3 zones, sensitivity from closed-loop data, unbalance and actuator-load limits."""

from __future__ import annotations

import control
import numpy as np
import pytest
from _exp_helpers import closed_loop_multisine, controller, frf, plant, split_y_u

from orchestrator.experiments import OZ_IN_TO_KG_M
from orchestrator.frf import FrfEstimate
from orchestrator.iso14839 import (
    actuator_load_check,
    sensitivity_from_closed_loop,
    sensitivity_report,
    sensitivity_zone,
    unbalance_force,
    unbalance_response_check,
)


@pytest.mark.parametrize(
    ("peak", "zone"),
    [
        (0.0, "A"),
        (1.0, "A"),
        (np.nextafter(3.0, 0.0), "A"),
        (3.0, "B"),
        (np.nextafter(4.0, 0.0), "B"),
        (4.0, "C"),
        (4.06, "C"),
        (np.nextafter(5.0, 0.0), "C"),
        (5.0, "D"),
        (1e6, "D"),
    ],
)
def test_zone_boundaries_are_exact(peak, zone):
    # HMBTR: the SISO PID's predicted 4.06 is "beyond zone B", i.e. zone C.
    assert sensitivity_zone(peak) == zone


@pytest.mark.parametrize("bad", [-0.1, np.nan, np.inf])
def test_zone_of_invalid_peak_is_refused(bad):
    with pytest.raises(ValueError, match="peak sensitivity must be a finite number"):
        sensitivity_zone(bad)


@pytest.fixture(scope="module")
def measured():
    est = closed_loop_multisine()
    T_ye, T_ue = split_y_u(est)
    return est, T_ye, T_ue


def _yonly(est, T_ye):
    return FrfEstimate(est.frequency_hz, T_ye, est.coherence[:, :2, :], est.inputs, est.outputs[:2])


def test_input_sensitivity_from_T_ye_equals_the_measured_command_response(measured):
    """S_i = I - K T_ye must equal T_ue, the actuator command per excitation, measured directly."""
    est, T_ye, T_ue = measured
    K = frf(controller(), est.frequency_hz)
    report = sensitivity_from_closed_loop(_yonly(est, T_ye), K)
    np.testing.assert_allclose(report.S, np.diagonal(T_ue, axis1=1, axis2=2), rtol=1e-6, atol=1e-9)
    assert report.channels == ("e1", "e2")


def test_sensitivity_matches_python_control_model_and_is_graded(measured):
    est, T_ye, _ = measured
    f = est.frequency_hz
    S_model = control.feedback(
        control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), plant().dt),
        controller() * plant(),
    )
    ref = np.diagonal(frf(S_model, f), axis1=1, axis2=2)
    report = sensitivity_from_closed_loop(_yonly(est, T_ye), frf(controller(), f))
    np.testing.assert_allclose(report.S, ref, rtol=1e-6)
    i = np.argmax(np.abs(ref), axis=0)
    np.testing.assert_allclose(report.peak, np.abs(ref[i, [0, 1]]), rtol=1e-6)
    np.testing.assert_allclose(report.peak_frequency_hz, f[i])
    assert report.zones == tuple(sensitivity_zone(p) for p in np.abs(ref).max(axis=0))
    d = report.as_dict()
    assert d["zone"] == report.zone and d["channels"][0]["channel"] == "e1"
    assert d["channels"][0]["peak_db"] == pytest.approx(20 * np.log10(report.peak[0]))


def test_siso_input_and_output_sensitivity_are_the_same():
    f = np.linspace(1.0, 100.0, 50)
    G = (1.0 / (1 - (f / 30.0) ** 2 + 0.1j * f / 30.0))[:, None, None]
    K = np.full((f.size, 1, 1), 2.0 + 0.5j)
    T = G / (1 + K * G)
    est = FrfEstimate(f, T, np.ones_like(f)[:, None, None], ["e"], ["y"])
    si = sensitivity_from_closed_loop(est, K, side="input")
    so = sensitivity_from_closed_loop(est, K, side="output")
    np.testing.assert_allclose(si.S, so.S, rtol=1e-12)
    np.testing.assert_allclose(si.S[:, 0], 1 / (1 + K[:, 0, 0] * G[:, 0, 0]), rtol=1e-12)
    with pytest.raises(ValueError, match="side must be"):
        sensitivity_from_closed_loop(est, K, side="both")


def test_worst_zone_over_channels():
    f = np.array([1.0, 2.0, 3.0])
    report = sensitivity_report(f, np.array([[1.0, 1.0], [2.5, 4.2], [1.0, 1.0]]), ["a", "b"])
    assert report.zones == ("A", "C") and report.zone == "C"
    np.testing.assert_allclose(report.peak_frequency_hz, [2.0, 2.0])


def test_hmbtr_unbalance_force_and_load_check():
    """0.03 oz in at 10,000 rpm: F = m e w^2 = 23.7 N, below the 20 lbf (88.96 N) peak capacity."""
    me = 0.03 * OZ_IN_TO_KG_M
    speed = np.linspace(10.0, 10000.0 / 60.0, 200)
    force = unbalance_force(speed, unbalance_kg_m=me)
    assert force[-1] == pytest.approx(2.16023e-5 * (2 * np.pi * 10000 / 60) ** 2, rel=1e-4)
    check = actuator_load_check(speed, force, peak_capacity_n=20 * 4.4482216152605)
    assert check.passed
    assert check.peak[0] == pytest.approx(force[-1]) and check.peak_speed_hz[0] == pytest.approx(speed[-1])
    assert check.margin[0] == pytest.approx(1 - force[-1] / 88.964432305)
    assert not actuator_load_check(speed, force, peak_capacity_n=20.0).passed


def test_unbalance_response_check_against_03_cmin():
    c_min = 0.015 * 0.0254  # HMBTR backup-bearing clearance, 0.381 mm
    speed = np.linspace(10, 200, 20)
    amp = np.column_stack([np.full(20, 50e-6), np.full(20, 50e-6)])
    amp[7, 1] = 0.3 * c_min  # exactly at the limit: passes
    check = unbalance_response_check(speed, amp, clearance_min_m=c_min, channels=["x", "y"])
    assert check.limit == pytest.approx(0.3 * c_min) and check.passed
    np.testing.assert_allclose(check.margin, [1 - 50e-6 / (0.3 * c_min), 0.0], atol=1e-12)
    assert check.peak_speed_hz[1] == pytest.approx(speed[7])
    amp[7, 1] *= 1.01
    assert not unbalance_response_check(speed, amp, clearance_min_m=c_min).passed
    # Outside the operating range the excursion does not count.
    assert unbalance_response_check(speed, amp, clearance_min_m=c_min, speed_range_hz=(100, 200)).passed
    with pytest.raises(ValueError, match="limit must be a positive number"):
        unbalance_response_check(speed, amp, clearance_min_m=-1.0)
    with pytest.raises(ValueError, match="no speed in the range"):
        unbalance_response_check(speed, amp, clearance_min_m=c_min, speed_range_hz=(500, 600))


def test_sensitivity_from_plant_model_equals_the_one_from_closed_loop_data(measured):
    from orchestrator.iso14839 import sensitivity_from_plant

    est, T_ye, _ = measured
    f = est.frequency_hz
    model = sensitivity_from_plant(
        f, frf(plant(), f), frf(controller(), f), inputs=["e1", "e2"], outputs=["y1", "y2"]
    )
    data = sensitivity_from_closed_loop(_yonly(est, T_ye), frf(controller(), f))
    np.testing.assert_allclose(model.S, data.S, rtol=1e-6)
    assert model.zones == data.zones and model.channels == data.channels

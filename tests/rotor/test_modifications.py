"""Dormant rotor modifications against closed forms on a free rigid mass."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.linear import LinearRotorModel
from fmus.rotor.modifications import add_pedestal, add_point_mass, apply_modifications, scale_modal_damping

M = 4.0


def free_mass() -> LinearRotorModel:
    """x'' = F / M at station 'brg', outputs x and vx there."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    return LinearRotorModel(A, np.zeros((2, 2)), np.array([[0.0], [1.0 / M]]), np.eye(2), np.zeros((2, 1)),
                            ("brg.Fx",), ("brg.x", "brg.vx"))


def _frf(model, w):
    return np.array([(model.C @ np.linalg.solve(1j * wi * np.eye(model.n_states) - model.A0, model.B))[0, 0]
                     for wi in w])


def test_pedestal_relative_receptance_is_rotor_plus_housing_compliance():
    mh, fh, zh = 20.0, 30.0, 0.04
    wn = 2 * np.pi * fh
    model = add_pedestal(free_mass(), "brg", mass=mh, frequency_hz=fh, damping_ratio=zh, mounted=["brg"])
    w = 2 * np.pi * np.array([3.0, 17.0, 29.0, 55.0, 400.0])
    expected = -1 / (M * w ** 2) + 1 / (mh * (wn ** 2 - w ** 2 + 2j * zh * wn * w))
    assert_allclose(_frf(model, w), expected, rtol=1e-12)


def test_added_mass_lowers_the_inertance_as_one_over_total_mass():
    model = add_point_mass(free_mass(), "brg", 1.5)
    w = 2 * np.pi * np.array([5.0, 50.0])
    assert_allclose(_frf(model, w), -1 / ((M + 1.5) * w ** 2), rtol=1e-12)


def test_modal_damping_scale_scales_decay_rates():
    wn, z = 2 * np.pi * 100, 0.02
    A = np.array([[0.0, 1.0], [-wn ** 2, -2 * z * wn]])
    m = LinearRotorModel(A, np.zeros((2, 2)), np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1)),
                         ("s.Fx",), ("s.x", "s.vx"))
    lam = np.linalg.eigvals(scale_modal_damping(m, 3.0).A0)
    assert_allclose(-lam.real, 3 * z * wn, rtol=1e-12)


def test_neutral_parameters_leave_the_model_unchanged():
    m = free_mass()
    out = apply_modifications(m, {"pedestal.brg.mass": 0.0, "added_mass.brg": 0.0})
    assert out.A0.shape == m.A0.shape
    assert_allclose(out.A0, m.A0)

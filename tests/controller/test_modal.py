"""Modal transformation (HMBTR eqs. 32-39): round trips and k_x compensation."""

import json

import numpy as np
from numpy.testing import assert_allclose

from fmus.controller import ControllerParameters, controller_discrete_ss
from fmus.controller.modal import compensation_gain, modal_stiffness, transformation

L_DE, L_NDE, LS_DE, LS_NDE = 0.12, 0.21, 0.10, 0.23


def test_transformation_round_trips_displacements_and_forces():
    T = transformation(L_DE, L_NDE)
    rng = np.random.default_rng(1)
    q = rng.standard_normal(2)
    assert_allclose(np.linalg.solve(T, T @ q), q, rtol=1e-12)
    f = rng.standard_normal(2)
    Q = T.T @ f  # modal force and moment
    assert_allclose(Q, [f.sum(), -L_DE * f[0] + L_NDE * f[1]], rtol=1e-12)
    assert_allclose(np.linalg.solve(T.T, Q), f, rtol=1e-12)


def test_modal_stiffness_maps_back_to_equal_bearing_stiffness():
    T = transformation(L_DE, L_NDE)
    K = modal_stiffness(-1581.0, T)
    assert_allclose(np.linalg.inv(T.T) @ K @ np.linalg.inv(T), -1581.0 * np.eye(2), rtol=1e-12, atol=1e-9)
    assert_allclose(K[0, 1], -1581.0 * (L_NDE - L_DE), rtol=1e-12)  # the asymmetry coupling of eq. 38


def test_compensation_cancels_negative_stiffness_force():
    T, Ts = transformation(L_DE, L_NDE), transformation(LS_DE, LS_NDE)
    k_x, k_a, k_i, k_s = -1581.0, 0.6, 2.6, 8000.0
    q = np.array([1e-5, 2e-4])
    v = k_s * Ts @ q  # sensor volts of a rigid displacement
    u = compensation_gain(k_x, k_a, k_i, k_s, T, Ts) @ v
    assert_allclose(k_i * k_a * u - k_x * (T @ q), 0.0, atol=1e-12)


def test_modal_law_static_gains_equal_the_transformed_product():
    law = {
        "kind": "modal",
        "channels": [1, 2],
        "amb_distances": [L_DE, L_NDE],
        "sensor_distances": [LS_DE, LS_NDE],
        "translation": [{"type": "gain", "k": 5.0}],
        "tilt": [{"type": "gain", "k": 0.5}],
        "kx_compensation": {"k_x": -1581.0, "k_i": 2.6, "k_a": 0.6},
    }
    p = ControllerParameters(law=json.dumps(law), quantization=False)
    A, B, C, D, Ts = controller_discrete_ss(p)
    T, Tsm = transformation(L_DE, L_NDE), transformation(LS_DE, LS_NDE)
    G = np.linalg.inv(T).T @ np.diag([5.0, 0.5]) @ np.linalg.inv(Tsm)
    K = compensation_gain(-1581.0, 0.6, 2.6, 8000.0, T, Tsm)
    assert_allclose(D, -(G - K), rtol=1e-12)

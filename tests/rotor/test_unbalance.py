"""Unbalance response of a damped Jeffcott rotor against the closed form."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.assembly import assemble
from fmus.rotor.elements import Disk, bearing, diagonal_connection
from fmus.rotor.timoshenko import cowper_shear_coefficient
from fmus.rotor.unbalance import unbalance_response


def test_damped_jeffcott_unbalance_response_is_forward_circular_closed_form(shaft_builder):
    """x + i y = m e W^2 / (k - m W^2 + i c W) e^{i p}: a forward circular orbit (massless shaft, disk at
    midspan so it does not tilt and gyroscopics do not enter)."""
    L, d, md, c, me, phase = 0.8, 0.02, 10.0, 50.0, 1e-4, 0.3
    E, nu = 2.1e11, 0.3
    sh = shaft_builder(8, L, d, E=E, nu=nu, rho=0.0)
    m = assemble(
        sh,
        disks=[Disk(4, md, 0.05, 0.1)],
        connections=[
            bearing(0, kxx=1e15, kyy=1e15),
            bearing(8, kxx=1e15, kyy=1e15),
            diagonal_connection(4, {}, {"x": c, "y": c}),
        ],
        stations={"disk": 4},
    )
    G = E / (2 * (1 + nu))
    A, Iy = np.pi * d**2 / 4, np.pi * d**4 / 64
    k = 1 / (L**3 / (48 * E * Iy) + L / (4 * cowper_shear_coefficient(d, 0.0, nu) * G * A))
    wn = np.sqrt(k / md)
    speeds = np.array([0.3, 0.9, 1.0, 1.1, 3.0]) * wn
    res = unbalance_response(m, speeds, unbalances=[(4, me, phase)], stations=["disk"])
    exact = me * speeds**2 / (k - md * speeds**2 + 1j * c * speeds) * np.exp(1j * phase)
    assert_allclose(res.x[:, 0], exact, rtol=1e-6)
    assert_allclose(res.y[:, 0], -1j * exact, rtol=1e-6)  # y lags x by 90 deg: forward whirl
    assert_allclose(res.major[:, 0], np.abs(exact), rtol=1e-6)

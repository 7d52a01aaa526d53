"""Campbell diagram: Ritz-basis solution against the full problem; critical speed of a symmetric
Jeffcott-like rotor; forward/backward labels."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.assembly import assemble
from fmus.rotor.campbell import campbell
from fmus.rotor.elements import Disk, bearing


def overhung(shaft_builder):
    sh = shaft_builder(12, 1.2, 0.04)
    return assemble(
        sh,
        disks=[Disk.from_geometry(12, outer_d=0.3, inner_d=0.04, thickness=0.05, density=7800.0)],
        connections=[
            bearing(0, kxx=2e7, kyy=3e7, cxx=200.0, cyy=300.0),
            bearing(8, kxx=2e7, kyy=3e7, cxx=200.0, cyy=300.0),
        ],
    )


def test_ritz_basis_campbell_equals_full_solution_for_low_modes(shaft_builder):
    m = overhung(shaft_builder)
    speeds = np.linspace(0, 6000, 13) * np.pi / 30
    full = campbell(m, speeds, n_modes=6, n_basis=None)
    ritz = campbell(m, speeds, n_modes=6, n_basis=40)
    assert_allclose(ritz.frequency_hz, full.frequency_hz, rtol=1e-3)
    assert_allclose(ritz.critical_speeds_rpm, full.critical_speeds_rpm, rtol=1e-3)


def test_cantilever_disk_forward_critical_speed_matches_synchronous_analytic(shaft_builder):
    """Synchronous forward whirl (w = Omega) of a disk on a massless cantilever: the disk's effective
    rotational inertia is Id - Ip, so (k11 - m W^2)(k22 - (Id - Ip) W^2) - k12^2 = 0 (Euler-Bernoulli)."""
    from fmus.rotor.elements import diagonal_connection

    L, d, E = 0.5, 0.03, 2.1e11
    md, Id, Ip = 5.0, 0.02, 0.03
    sh = shaft_builder(1, L, d, E=E, rho=0.0)
    m = assemble(
        sh,
        disks=[Disk(1, md, Id, Ip)],
        shear=False,
        connections=[diagonal_connection(0, {"x": 1e15, "y": 1e15, "theta_x": 1e13, "theta_y": 1e13})],
    )
    Iy = np.pi * d**4 / 64
    k11, k12, k22 = 12 * E * Iy / L**3, -6 * E * Iy / L**2, 4 * E * Iy / L
    # quadratic in W^2
    a, b, c = md * (Id - Ip), -(k11 * (Id - Ip) + md * k22), k11 * k22 - k12**2
    W2 = np.roots([a, b, c])
    W = np.sqrt(W2[W2 > 0].min())
    res = campbell(m, np.linspace(0.5, 1.5, 201) * W, n_modes=4)
    assert_allclose(res.critical_speeds_rpm[0], W * 30 / np.pi, rtol=1e-4)


def test_modes_in_ritz_basis_equal_full_solution_for_low_modes(shaft_builder):
    from fmus.rotor.modal import modes

    sh = shaft_builder(60, 1.8, 0.05)
    m = assemble(
        sh,
        disks=[Disk.from_geometry(40, outer_d=0.3, inner_d=0.05, thickness=0.05, density=7800.0)],
        connections=[
            bearing(3, kxx=3e7, kyy=5e7, kxy=1e6, cxx=300.0, cyy=500.0),
            bearing(57, kxx=3e7, kyy=5e7),
        ],
    )
    w = 5000 * np.pi / 30
    full = modes(m, w)
    fast = modes(m, w, n_modes=10)
    assert fast.frequency_hz.size == 10
    assert_allclose(fast.frequency_hz, full.frequency_hz[:10], rtol=1e-3)
    assert_allclose(fast.damping_ratio, full.damping_ratio[:10], rtol=1e-2, atol=1e-5)
    assert fast.whirl == full.whirl[:10]

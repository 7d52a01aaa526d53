"""Known answers of the shaft element: Euler-Bernoulli and Timoshenko closed forms, Jeffcott rotor,
gyroscopic splitting of a disk on a massless cantilever."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.assembly import assemble
from fmus.rotor.elements import Disk, bearing
from fmus.rotor.modal import modes
from fmus.rotor.timoshenko import cowper_shear_coefficient, element_matrices

RIGID = 1e15  # N/m: pinned support stiff enough that the support flexibility is below 1e-6 of the beam's


def pinned_pinned(shaft, **kw):
    n = shaft.length.size
    return assemble(
        shaft, connections=[bearing(0, kxx=RIGID, kyy=RIGID), bearing(n, kxx=RIGID, kyy=RIGID)], **kw
    )


def test_euler_bernoulli_pinned_beam_first_four_frequencies_within_half_percent(shaft_builder):
    L, d, E, rho = 1.0, 0.02, 2.1e11, 7800.0
    m = pinned_pinned(shaft_builder(20, L, d, E=E, rho=rho), shear=False, rotary_inertia=False)
    f = modes(m, 0.0).frequency_hz[::2][:4]  # x and y planes are degenerate at standstill
    A, Iy = np.pi * d**2 / 4, np.pi * d**4 / 64
    exact = (np.arange(1, 5) * np.pi / L) ** 2 * np.sqrt(E * Iy / (rho * A)) / (2 * np.pi)
    assert_allclose(f, exact, rtol=5e-3)
    # 20 cubic elements are in fact much better than the required 0.5 %
    assert_allclose(f, exact, rtol=2e-4)


def timoshenko_pinned_exact(k, L, E, G, rho, A, Iy, kappa):
    """Lower root of the Timoshenko pinned-pinned frequency equation for mode k [Hz]."""
    a = np.pi * k / L
    c4 = rho**2 * Iy / (kappa * G)
    c2 = -(rho * A + rho * Iy * a**2 * (1 + E / (kappa * G)))
    c0 = E * Iy * a**4
    w2 = (-c2 - np.sqrt(c2**2 - 4 * c4 * c0)) / (2 * c4)
    return np.sqrt(w2) / (2 * np.pi)


def test_thick_beam_shear_and_rotary_inertia_lower_frequencies_as_timoshenko_closed_form(shaft_builder):
    L, d, E, nu, rho = 0.5, 0.1, 2.1e11, 0.3, 7800.0  # L/d = 5: shear matters
    G = E / (2 * (1 + nu))
    m = pinned_pinned(shaft_builder(40, L, d, E=E, nu=nu, rho=rho))
    f = modes(m, 0.0).frequency_hz[::2][:3]
    A, Iy = np.pi * d**2 / 4, np.pi * d**4 / 64
    kappa = cowper_shear_coefficient(d, 0.0, nu)
    exact = np.array([timoshenko_pinned_exact(k, L, E, G, rho, A, Iy, kappa) for k in (1, 2, 3)])
    eb = (np.arange(1, 4) * np.pi / L) ** 2 * np.sqrt(E * Iy / (rho * A)) / (2 * np.pi)
    assert_allclose(f, exact, rtol=2e-3)
    assert (exact < 0.97 * eb).all()  # the effect checked is real: > 3 % below Euler-Bernoulli


def test_jeffcott_rotor_critical_speed_is_sqrt_k_over_m(shaft_builder):
    L, d, md = 0.8, 0.02, 10.0
    shaft = shaft_builder(8, L, d, rho=0.0)  # massless shaft
    disk = Disk(4, md, 0.05, 0.1)
    n = 8
    m = assemble(
        shaft, disks=[disk], connections=[bearing(0, kxx=RIGID, kyy=RIGID), bearing(n, kxx=RIGID, kyy=RIGID)]
    )
    E, nu = 2.1e11, 0.3
    G = E / (2 * (1 + nu))
    A, Iy = np.pi * d**2 / 4, np.pi * d**4 / 64
    kappa = cowper_shear_coefficient(d, 0.0, nu)
    k = 1 / (L**3 / (48 * E * Iy) + L / (4 * kappa * G * A))  # bending + shear flexibility at midspan
    f = modes(m, 300.0).frequency_hz[:2]  # symmetric: disk does not tilt, no gyroscopic effect
    assert_allclose(f, np.sqrt(k / md) / (2 * np.pi), rtol=1e-6)


def test_disk_on_cantilever_gyroscopic_forward_backward_split_matches_analytic(shaft_builder):
    L, d = 0.5, 0.03
    E = 2.1e11
    md, Id, Ip = 5.0, 0.02, 0.04
    shaft = shaft_builder(1, L, d, E=E, rho=0.0)
    clamp = {"x": RIGID, "y": RIGID}
    from fmus.rotor.elements import diagonal_connection

    m = assemble(
        shaft,
        disks=[Disk(1, md, Id, Ip)],
        shear=False,
        connections=[diagonal_connection(0, {**clamp, "theta_x": RIGID * 1e-2, "theta_y": RIGID * 1e-2})],
    )
    Iy = np.pi * d**4 / 64
    k11, k12, k22 = 12 * E * Iy / L**3, -6 * E * Iy / L**2, 4 * E * Iy / L
    speed = 3000.0
    res = modes(m, speed)
    for sign, kind in ((1, "forward"), (-1, "backward")):
        g = sign * Ip * speed
        poly = [md * Id, -md * g, -(k11 * Id + md * k22), k11 * g, k11 * k22 - k12**2]
        roots = np.roots(poly)
        exact = np.sort(roots[(np.abs(roots.imag) < 1e-6 * np.abs(roots)) & (roots.real > 0)].real) / (
            2 * np.pi
        )
        got = np.sort(res.frequency_hz[np.array(res.whirl) == kind])
        assert_allclose(got, exact, rtol=1e-5)
    assert res.frequency_hz[res.whirl.index("forward")] > res.frequency_hz[res.whirl.index("backward")]


def test_element_matrices_are_symmetric_and_gyroscopic_skew():
    M, G, K = element_matrices(
        [0.1, 0.2], [0.05, 0.04], [0.0, 0.01], 2e11, 8e10, 7800, 0.3, axial_torsion=True
    )
    assert_allclose(M, M.transpose(0, 2, 1), atol=1e-15)
    assert_allclose(K, K.transpose(0, 2, 1), rtol=1e-12, atol=1e-3)
    assert_allclose(G, -G.transpose(0, 2, 1), atol=1e-15)
    # total translational mass of an element = rho A L (rigid translation in x)
    ex = np.zeros(12)
    ex[[0, 6]] = 1.0
    assert_allclose(ex @ M[0] @ ex, 7800 * np.pi / 4 * 0.05**2 * 0.1, rtol=1e-12)

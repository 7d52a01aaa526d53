"""Point elements: disk inertia from geometry, speed-dependent bearing tables, coupling to a second node."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.assembly import assemble
from fmus.rotor.elements import RPM, Disk, bearing, diagonal_connection


def test_disk_from_geometry_matches_cylinder_formulas():
    d = Disk.from_geometry(0, outer_d=0.3, inner_d=0.1, thickness=0.05, density=7800.0)
    m = 7800 * np.pi * (0.15**2 - 0.05**2) * 0.05
    assert_allclose(d.mass, m, rtol=1e-12)
    assert_allclose(d.Ip, m * (0.15**2 + 0.05**2) / 2, rtol=1e-12)
    assert_allclose(d.Id, m * (3 * (0.15**2 + 0.05**2) + 0.05**2) / 12, rtol=1e-12)


def test_speed_dependent_bearing_interpolates_linearly_and_clamps():
    b = bearing(0, kxx=[1e6, 2e6, 4e6], kyy=[1e6, 1e6, 1e6], kxy=[0.0, 1e5, 3e5], speeds=[0.0, 100.0, 200.0])
    k, _ = b.coefficients(150.0)
    assert_allclose(k, [[3e6, 2e5], [0.0, 1e6]])
    assert_allclose(b.coefficients(500.0)[0][0, 0], 4e6)
    assert_allclose(b.coefficients(-1.0)[0][0, 0], 1e6)


def test_speed_dependent_bearing_from_toml_in_rpm_changes_global_stiffness(tmp_path):
    from fmus.rotor import load_rotor

    p = tmp_path / "r.toml"
    p.write_text(
        'kind = "fe"\n[[materials]]\nname = "s"\nyoungs_modulus = 2e11\npoisson = 0.3\ndensity = 7800.0\n'
        '[[shaft]]\nlength = 0.5\nouter_diameter = 0.04\nmaterial = "s"\nn_elements = 2\n'
        "[[bearings]]\nnode = 0\nspeeds_rpm = [0.0, 6000.0]\nkxx = [1e7, 3e7]\nkyy = 1e7\n"
    )
    m = load_rotor(p).model()
    K = m.matrices(3000 * RPM)[3]
    K0 = m.matrices(0.0)[3]
    assert_allclose(K[0, 0] - K0[0, 0], 1e7, rtol=1e-9)  # halfway: 2e7 - 1e7


def test_connection_between_two_nodes_acts_on_relative_motion(shaft_builder):
    sh = shaft_builder(2, 0.2, 0.02)
    m = assemble(sh, connections=[diagonal_connection(0, {"x": 5e5}, node2=2, kind="coupling")])
    free = assemble(sh)
    dK = m.K0 - free.K0
    i, j = m.dof(0, "x"), m.dof(2, "x")
    assert_allclose(dK[np.ix_([i, j], [i, j])], 5e5 * np.array([[1, -1], [-1, 1]]))
    assert_allclose(np.abs(dK).sum(), 4 * 5e5)


def test_six_dof_free_free_shaft_axial_and_torsion_frequencies_match_closed_form(shaft_builder):
    """Free-free bar and shaft: f_n = n / (2 L) sqrt(E / rho) (axial), n / (2 L) sqrt(G / rho) (torsion).
    40 linear consistent-mass elements are within 0.15 % (dispersion error ~ (n pi h / L)^2 / 24) and equal
    the exact discrete solution w = (c / h) sqrt(6 (1 - cos t) / (2 + cos t)), t = n pi / N, to 1e-9."""
    from fmus.rotor.modal import modes

    L, E, nu, rho = 1.0, 2.1e11, 0.3, 7800.0
    m = assemble(shaft_builder(40, L, 0.02, E=E, nu=nu, rho=rho), six_dof=True)
    res = modes(m, 0.0)
    assert res.n_rigid == 6  # 2 translations, 2 tilts, axial, torsion
    kind = np.array(res.kind)
    G = E / (2 * (1 + nu))
    n = np.arange(1, 3)
    h, t = L / 40, n * np.pi / 40
    for k, wave_speed in (("axial", np.sqrt(E / rho)), ("torsion", np.sqrt(G / rho))):
        f = res.frequency_hz[kind == k][:2]
        assert_allclose(f, n / (2 * L) * wave_speed, rtol=1.5e-3)
        discrete = wave_speed / h * np.sqrt(6 * (1 - np.cos(t)) / (2 + np.cos(t))) / (2 * np.pi)
        assert_allclose(f, discrete, rtol=1e-9)
    assert set(np.array(res.whirl)[kind != "lateral"]) == {"none"}


def test_point_mass_adds_translational_mass_only(shaft_builder):
    from fmus.rotor.elements import PointMass

    sh = shaft_builder(3, 0.3, 0.02)
    base = assemble(sh)
    m = assemble(sh, point_masses=[PointMass(2, 0.7)])
    dM = m.M - base.M
    assert_allclose(np.diag(dM)[m.dof(2, "x")], 0.7)
    assert_allclose(np.diag(dM)[m.dof(2, "y")], 0.7)
    assert_allclose(np.abs(dM).sum(), 1.4)


def test_campbell_with_speed_table_equals_constant_bearings_at_each_speed(shaft_builder):
    from fmus.rotor.campbell import campbell
    from fmus.rotor.modal import modes

    sh = shaft_builder(8, 0.8, 0.03)
    speeds = np.array([0.0, 300.0, 600.0])
    k = np.array([1e6, 3e6, 2e6])

    def rotor(kk, sp=None):
        return assemble(
            sh, connections=[bearing(0, kxx=kk, kyy=kk, speeds=sp), bearing(8, kxx=kk, kyy=kk, speeds=sp)]
        )

    table = campbell(rotor(k, speeds), speeds, n_modes=4, n_basis=None)
    for i, w in enumerate(speeds):
        assert_allclose(np.sort(table.frequency_hz[i]), modes(rotor(k[i]), w).frequency_hz[:4], rtol=1e-10)

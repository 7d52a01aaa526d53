"""PMB rotor of seed 000 in the frequency domain (fmus/support/pmb_rotor.py): closed forms, then the seed system.

Tolerances: closed forms of the same linear algebra agree to rounding (1e-9 relative); the Ritz cubic
cantilever is a known upper bound 0.48 % above Euler-Bernoulli; the seed-system checks are qualitative
(stability, the band the shaft geometry was chosen for, the direction of the Section 6 effects).
"""

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.errors import DefinitionError
from fmus.support.element import ViscoelasticSupport, complex_stiffness
from fmus.support.material import Material
from fmus.support.pmb_rotor import (
    RPM,
    FlexibleShaft,
    MagneticSpring,
    PmbSystem,
    RigidRotor,
    RingMount,
    Stator,
    Unbalance,
    dynamic_stiffness,
    load_system,
    load_unbalances,
    modes,
    state_matrix,
    unbalance_response,
)
from fmus.support.prony import PronySeries
from fmus.support.ring import RingGeometry
from fmus.support.temperature import WLFShift

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "pmb_viscoelastic"
ROTOR = RigidRotor(mass=0.474, polar_inertia=1.1e-4, diametral_inertia=4.74e-3, z_cm=0.045)
RIGID_STATOR = Stator(mass=0.373, diametral_inertia=8.2e-4)


def rotor_on_springs(k1, z1, k2, z2, rotor=ROTOR):
    """The rotor on two springs to a grounded stator."""
    springs = (MagneticSpring("a", k1, z1), MagneticSpring("b", k2, z2))
    return PmbSystem(rotor, RIGID_STATOR, springs, planes=(("a", z1), ("b", z2)), fixed_stator=True)


def spring_matrices(k1, a1, k2, a2):
    """2-DOF stiffness of two springs at lever arms a1, a2 from the centre of mass."""
    return k1 + k2, k1 * a1 + k2 * a2, k1 * a1**2 + k2 * a2**2


def test_rigid_rotor_on_two_springs_has_the_two_closed_form_modes():
    k1, z1, k2, z2 = 25.7e3, 0.106, 38.1e3, -0.015
    k11, k12, k22 = spring_matrices(k1, z1 - ROTOR.z_cm, k2, z2 - ROTOR.z_cm)
    m, j = ROTOR.mass, ROTOR.diametral_inertia
    # det(K - w^2 M) = 0: m j w^4 - (k11 j + k22 m) w^2 + (k11 k22 - k12^2) = 0
    w2 = np.roots([m * j, -(k11 * j + k22 * m), k11 * k22 - k12**2])
    expected = np.sort(np.sqrt(w2)) / (2 * np.pi)
    res = modes(rotor_on_springs(k1, z1, k2, z2), 0.0)
    assert_allclose(np.sort(res.frequency_hz[res.forward()]), expected, rtol=1e-9)
    assert_allclose(res.damping_ratio, 0.0, atol=1e-9)


def test_gyroscopics_split_the_tilt_mode_as_the_closed_form_forward_and_backward_roots():
    a, k, speed_rpm = 0.06, 30e3, 30000.0  # symmetric springs: translation and tilt decouple
    sysm = rotor_on_springs(k, ROTOR.z_cm + a, k, ROTOR.z_cm - a)
    kt, jd, jp, om = 2 * k * a**2, ROTOR.diametral_inertia, ROTOR.polar_inertia, speed_rpm * RPM
    root = np.sqrt((jp * om) ** 2 + 4 * jd * kt)
    forward, backward = (jp * om + root) / (2 * jd), (root - jp * om) / (2 * jd)  # J_d w^2 -+ J_p Om w = k_t
    translation = np.sqrt(2 * k / ROTOR.mass)
    res = modes(sysm, speed_rpm)
    w = 2 * np.pi * res.frequency_hz
    fw, bw = w[res.forward()], w[np.array(res.whirl) == "backward"]
    assert_allclose(np.sort(fw), np.sort([translation, forward]), rtol=1e-9)
    assert_allclose(np.sort(bw), np.sort([translation, backward]), rtol=1e-9)
    assert forward > np.sqrt(kt / jd) > backward  # forward whirl is stiffened


def test_unbalance_response_on_frequency_independent_springs_equals_the_2dof_solution():
    k1, z1, k2, z2 = 25.7e3, 0.106, 38.1e3, -0.015
    u = Unbalance("top", 20e-6, 0.20)
    a1, a2, au = z1 - ROTOR.z_cm, z2 - ROTOR.z_cm, u.z - ROTOR.z_cm
    k11, k12, k22 = spring_matrices(k1, a1, k2, a2)
    speeds = np.array([1000.0, 2500.0, 7000.0, 30000.0])
    res = unbalance_response(rotor_on_springs(k1, z1, k2, z2), speeds, unbalance=u)
    om = speeds * RPM
    # synchronous forward whirl: Z = K - Om^2 diag(m, J_d - J_p), f = U Om^2 (1, a_u); Cramer's rule
    z11 = k11 - om**2 * ROTOR.mass
    z22 = k22 - om**2 * (ROTOR.diametral_inertia - ROTOR.polar_inertia)
    det = z11 * z22 - k12**2
    f1, f2 = u.amount * om**2, u.amount * om**2 * au
    x = (f1 * z22 - k12 * f2) / det
    phi = (z11 * f2 - k12 * f1) / det
    assert_allclose(res.dofs[:, 0], x, rtol=1e-10)
    assert_allclose(res.dofs[:, 1], phi, rtol=1e-10)
    assert_allclose(res.relative["a"], np.abs(x + a1 * phi), rtol=1e-10)  # grounded stator: relative = absolute
    # far above both modes the rotor spins about its centre of mass: |x| -> U/m
    far = unbalance_response(rotor_on_springs(k1, z1, k2, z2), [3e6], unbalance=Unbalance("c", 20e-6, ROTOR.z_cm))
    assert_allclose(abs(far.dofs[0, 0]), 20e-6 / ROTOR.mass, rtol=1e-4)


def elastic_only_ring(name, e0, z, height=0.005):
    """A ring whose material has no Maxwell term strength: a frequency-independent spring g E0."""
    mat = Material(
        "spring",
        PronySeries(e0, np.array([0.0]), np.array([1e-3])),
        WLFShift(8.61, 200.4, 298.15),
        None,
        use_kinetic_factor=False,
    )
    return RingMount(name, ViscoelasticSupport(mat, RingGeometry.from_values(0.036, 0.023, height)), z, 298.15)


def test_rigid_stator_on_two_frequency_independent_rings_has_the_closed_form_modes():
    rings = (elastic_only_ring("upper", 2e6, -0.032), elastic_only_ring("lower", 8e6, -0.097))
    sysm = PmbSystem(ROTOR, RIGID_STATOR, springs=(), rings=rings)
    kr1, kt1 = rings[0].support.factors[[0, 2]] * 2e6
    kr2, kt2 = rings[1].support.factors[[0, 2]] * 8e6
    k11, k12, k22 = spring_matrices(kr1, -0.032, kr2, -0.097)
    k22 += kt1 + kt2  # the rings also resist tilt directly
    m, j = RIGID_STATOR.mass, RIGID_STATOR.diametral_inertia
    w2 = np.roots([m * j, -(k11 * j + k22 * m), k11 * k22 - k12**2])
    res = modes(sysm, 10000.0)
    fw = np.sort(res.frequency_hz[res.forward()])
    assert_allclose(fw[-2:], np.sort(np.sqrt(w2)) / (2 * np.pi), rtol=1e-9)


def test_ritz_cubic_cantilever_is_a_half_percent_upper_bound_of_euler_bernoulli():
    shaft = FlexibleShaft(0.0, 0.116, 0.012, 0.0, 210e9, 7850.0, tip_mass=0.0)
    exact = 1.875104**2 * np.sqrt(shaft.youngs_modulus * shaft.second_moment / (shaft.density * shaft.area)) / 0.116**2
    ratio = shaft.clamped_first_mode_omega() / exact
    assert 1.0 < ratio < 1.005  # Ritz with xi^2, xi^3: 3.5327 vs 3.5160
    assert_allclose(ratio, 3.53273 / 3.51602, rtol=1e-4)


def test_shaft_mass_coupling_integrals_match_closed_forms_and_a_too_heavy_shaft_is_rejected():
    sh = FlexibleShaft(-0.01, 0.116, 0.012, 0.0, 210e9, 7850.0, tip_mass=0.02)
    mi, mb, tip = sh.mass_integrals(), sh.beam_mass, sh.root_z + sh.length
    assert_allclose(mi["c_x"], [mb / 3 + 0.02, mb / 4 + 0.02], rtol=1e-12)
    assert_allclose(mi["c_phi"][0], mb * (sh.root_z / 3 + sh.length / 4) + 0.02 * tip, rtol=1e-12)
    assert_allclose(mi["m_qq"], mb * np.array([[1 / 5, 1 / 6], [1 / 6, 1 / 7]]) + 0.02, rtol=1e-12)
    with pytest.raises(DefinitionError, match="no positive rigid remainder"):
        Stator(mass=0.05, diametral_inertia=8.2e-4, shaft=sh)


def test_state_space_eigenvalues_make_the_prony_dynamic_stiffness_singular():
    sysm = load_system(EXAMPLE / "system.toml")
    speed_rpm = 20000.0
    res = modes(sysm, speed_rpm)
    for lam, v in zip(res.eigenvalues, res.shapes, strict=True):
        z = dynamic_stiffness(sysm, lam, speed_rpm * RPM)
        assert np.linalg.norm(z @ v) < 1e-9 * np.linalg.norm(z, 2) * np.linalg.norm(v)


def test_ring_stiffness_on_the_imaginary_axis_is_the_support_complex_stiffness():
    sysm = load_system(EXAMPLE / "system.toml")
    from fmus.support.pmb_rotor import ring_stiffness

    w = 2 * np.pi * np.array([10.0, 40.0, 200.0])
    for ring in sysm.rings:
        k = ring_stiffness(ring, 1j * w)
        assert_allclose(k[0], complex_stiffness(ring.support, w, ring.temperature), rtol=1e-12)
        assert_allclose(k[1], complex_stiffness(ring.support, w, ring.temperature, direction="tilt"), rtol=1e-12)


def test_seed_design_system_is_stable_with_three_rigid_modes_and_stator_bending_in_the_seed_band():
    sysm = load_system(EXAMPLE / "system.toml")
    for rpm in (0.0, 10000.0, 30000.0):
        a, _ = state_matrix(sysm, rpm * RPM)
        assert np.linalg.eigvals(a).real.max() < 0
    res = modes(sysm, 0.0)
    fw = res.forward()
    flex = res.energy_share[fw, 2]
    assert np.sum(flex < 0.2) == 3  # Fig. 8a-c: three rigid-body modes
    bending = res.frequency_hz[fw][flex >= 0.2][0]
    assert 400.0 < bending < 500.0  # the band the ASSUMED shaft diameter was chosen for (Section 4)


def test_section6_effects_lower_every_rigid_mode_of_the_verification_rotor():
    before = modes(load_system(EXAMPLE / "system.toml", parameter_set="verification"), 0.0)
    after = modes(load_system(EXAMPLE / "system.toml", parameter_set="verification_adjusted"), 0.0)
    fb, fa = (r.frequency_hz[r.forward()][:3] for r in (before, after))
    assert np.all(fa < fb)  # seed: the measured modes lay lower; 20 % weaker PMBs and a warmer damper explain it


def test_unbalance_cases_load_in_si_and_the_response_scales_linearly():
    cases = load_unbalances(EXAMPLE / "system.toml", parameter_set="verification")
    assert [(c.name, c.amount) for c in cases] == [("upper_plane", 7.6e-6), ("lower_plane", 5.6e-6)]
    sysm = load_system(EXAMPLE / "system.toml", parameter_set="verification")
    u = cases[0]
    r1 = unbalance_response(sysm, [5000.0], unbalance=u)
    r2 = unbalance_response(sysm, [5000.0], unbalance=Unbalance("x", 2 * u.amount, u.z))
    assert_allclose(r2.relative["lower_pmb"], 2 * r1.relative["lower_pmb"], rtol=1e-12)


def test_unknown_parameter_set_is_rejected():
    with pytest.raises(DefinitionError, match="no parameter set 'nope'"):
        load_system(EXAMPLE / "system.toml", parameter_set="nope")


def test_reproduce_prints_the_seed_rows():
    from orchestrator.reproduce import reproduce

    rows = reproduce(EXAMPLE).rows
    by = {r["quantity"]: r for r in rows}
    assert all(set(r) >= {"quantity", "source", "seed", "model", "unit", "note"} for r in rows)
    op = next(r for q, r in by.items() if q.startswith("max relative deflection") and "10,000" in q)
    assert op["seed"] == 160.0 and 0 < op["model"] < 500.0
    assert any(r["seed"] == "see Fig. 8" for r in rows)


def test_runup_plot_is_written(tmp_path):
    from fmus.support.plot_pmb import plot_runup

    sysm = load_system(EXAMPLE / "system.toml")
    res = [unbalance_response(sysm, [3000.0, 12000.0], unbalance=u) for u in load_unbalances(EXAMPLE / "system.toml")]
    out = plot_runup(res, tmp_path / "runup.png")
    assert out.stat().st_size > 1000


def test_refined_peak_of_a_coarse_runup_equals_the_peak_of_a_fine_one():
    from fmus.support.pmb_rotor import peak_response

    sysm = load_system(EXAMPLE / "system.toml")
    u = load_unbalances(EXAMPLE / "system.toml")[1]
    coarse = unbalance_response(sysm, np.linspace(2000.0, 3000.0, 6), unbalance=u)
    fine = unbalance_response(sysm, np.linspace(2400.0, 2600.0, 4001), unbalance=u)
    amp, plane, rpm = peak_response(sysm, coarse)
    assert plane == fine.maximum()[1]
    assert_allclose(amp, fine.maximum()[0], rtol=1e-5)  # fine grid step 0.05 rpm, 2 % damped peak
    assert amp >= coarse.maximum()[0]

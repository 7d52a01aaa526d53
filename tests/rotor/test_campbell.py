"""Campbell diagram: Ritz-basis solution against the full problem (also on ROSS's heavily damped
compressor example); critical speed of a symmetric Jeffcott-like rotor; forward/backward labels; critical
speeds that are genuine 1X resonances and do not move with the speed grid."""

import numpy as np
import pytest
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


# --- ROSS's heavily damped compressor example (seals with damping ratios up to 0.35) -----------------

RPM = np.pi / 30


@pytest.fixture(scope="module")
def compressor():
    rs = pytest.importorskip("ross")
    import warnings

    from ross_convert import from_ross

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return from_ross(rs.compressor_example())


@pytest.mark.slow
def test_ross_compressor_conversion_matches_ross_at_a_table_speed(compressor):
    """The converted model is ROSS's: at 6000 rpm (a point of every bearing/seal table) the lowest 12
    frequencies agree with ROSS's run_modal (ROSS interpolates its tables by spline, hence 1e-4)."""
    import warnings

    import ross as rs

    from fmus.rotor._threads import single_thread_blas
    from fmus.rotor.modal import modes

    w = 6000 * RPM
    with warnings.catch_warnings(), single_thread_blas():  # ROSS's threaded eig is 10x slower here
        warnings.simplefilter("ignore")
        theirs = rs.compressor_example().run_modal(speed=w, num_modes=40)
    wd = np.sort(theirs.wd[theirs.wd > 1.0]) / (2 * np.pi)
    assert_allclose(modes(compressor, w).frequency_hz[:12], wd[:12], rtol=1e-4)


def test_ritz_modes_of_the_compressor_meet_the_documented_accuracy(compressor):
    """The plain 60-mode Ritz solve was 0.8 % / 0.03 in damping ratio off on modes 9-12 here; the
    residual-enlarged solve must be within 0.1 % (documented) and its error estimate must hold."""
    from fmus.rotor.modal import modes

    for rpm in (0.0, 2750.0, 9000.0):
        w = rpm * RPM
        full = modes(compressor, w)
        fast = modes(compressor, w, n_modes=12)
        assert_allclose(fast.frequency_hz, full.frequency_hz[:12], rtol=1e-3)
        assert_allclose(fast.damping_ratio, full.damping_ratio[:12], atol=1e-3)
        true = np.abs(fast.eigenvalues - full.eigenvalues[:12]) / np.abs(full.eigenvalues[:12])
        assert true.max() < 1e-5  # the solver's tolerance, which its estimate claims


def test_compressor_campbell_equals_full_solve_and_has_no_phantom_critical_speed(compressor):
    """Each tracked mode equals a mode of the full solve (0.1 % in frequency, 1e-3 in damping ratio);
    every critical speed is a genuine 1X resonance of a forward mode in the full solve (the plain Ritz
    diagram with eigenvalue tracking had phantoms where a track jumped to an overdamped pair)."""
    from fmus.rotor.modal import modes

    speeds = np.array([0.0, 6000.0, 12000.0]) * RPM
    ritz = campbell(compressor, speeds, n_modes=12)
    assert np.nanmax(ritz.error_estimate) < 1e-5
    for i, w in enumerate(speeds):
        full = modes(compressor, w)
        ok = np.isfinite(ritz.frequency_hz[i])
        assert ok.sum() >= 10  # tracks without a mode at a speed are NaN
        f = ritz.frequency_hz[i, ok]
        j = np.argmin(np.abs(full.frequency_hz[None, :] - f[:, None]), axis=1)
        assert_allclose(f, full.frequency_hz[j], rtol=1e-3)
        assert_allclose(ritz.damping_ratio[i, ok], full.damping_ratio[j], atol=1e-3)
    assert ritz.critical_speeds_rpm.size >= 1
    for c in ritz.critical_speeds_rpm:
        res = modes(compressor, c * RPM)
        fw = res.frequency_hz[np.array(res.whirl) == "forward"]
        assert np.min(np.abs(fw - c / 60)) < 1e-4 * c / 60


def test_critical_speeds_do_not_move_with_the_speed_grid(compressor):
    a = campbell(compressor, np.linspace(0, 12000, 25) * RPM, n_modes=12)
    b = campbell(compressor, np.linspace(300, 12000, 17) * RPM, n_modes=12)
    assert a.critical_speeds_rpm.size == b.critical_speeds_rpm.size >= 1
    assert_allclose(a.critical_speeds_rpm, b.critical_speeds_rpm, rtol=1e-4)
    assert_allclose(a.backward_crossings_rpm, b.backward_crossings_rpm, rtol=1e-4)


@pytest.mark.slow
def test_ross_amb_rotor_critical_speeds_are_genuine():
    """ROSS's AMB rotor example: the plain Ritz diagram with eigenvalue tracking reported a phantom at
    1357 rpm; each critical speed must now be a forward 1X resonance of the full solve."""
    import warnings

    rs = pytest.importorskip("ross")
    from ross_convert import from_ross

    from fmus.rotor.modal import modes

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = from_ross(rs.rotor_amb_example())
    res = campbell(m, np.linspace(0, 10000, 21) * RPM, n_modes=12)
    assert res.critical_speeds_rpm.size >= 1
    assert not np.any(np.abs(res.critical_speeds_rpm - 1357.1) < 100)
    for c in np.concatenate([res.critical_speeds_rpm, res.backward_crossings_rpm]):
        full = modes(m, c * RPM)
        assert np.min(np.abs(full.frequency_hz - c / 60)) < 1e-4 * c / 60

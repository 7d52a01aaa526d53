"""Moving-base terms of the FE rotor (fmus/rotor/moving_base.py) against closed-form rigid-body mechanics."""

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from numpy.testing import assert_allclose

from fmus.rotor import load_linear_model, load_rotor
from fmus.rotor.assembly import RotorModel, assemble
from fmus.rotor.linear import etdrk2_correction, phi_matrices, zoh_discretize
from fmus.rotor.moving_base import coefficients, frame_point_kinematics, second_order_terms
from fmus.rotor.timoshenko import LATERAL_DOFS

SHIP_ROTOR = Path(__file__).resolve().parents[2] / "examples" / "ship_rotor" / "rotor.toml"


def _first_order(M, C, K):
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ C]])


def _frame_system(model, speed, w, alpha=(0.0, 0.0, 0.0)):
    """(M, C, K, f) of the FE model in a frame with constant rates ``w`` [rad/s]."""
    t = second_order_terms(model)
    M, C, G, K = model.matrices(speed)
    c, d = coefficients(w, alpha, speed)
    Kb = K + sum(c[k] * t.stiffness[k] for k in t.stiffness)
    Cb = C + speed * G + c["wz"] * t.Cz
    f = sum(d[k] * t.product_loads[k] for k in t.product_loads)
    return M, Cb, Kb, f


def test_roll_about_the_spin_axis_shifts_the_undamped_spectrum_by_the_roll_rate():
    """A frame turning at wz about the axis of an isotropic undamped rotor is a rotating observer: every
    eigenvalue is an inertial one (spin Omega + wz) shifted by -/+ j wz."""
    model = load_rotor(SHIP_ROTOR).model()
    speed, wz = 100.0, 7.0
    M, Cb, Kb, _ = _frame_system(model, speed, (0.0, 0.0, wz))
    lam = np.linalg.eigvals(_first_order(M, Cb, Kb))
    _, C, G, K = model.matrices(0.0)
    lam_in = np.linalg.eigvals(_first_order(M, C + (speed + wz) * G, K))
    candidates = np.concatenate([lam_in - 1j * wz, lam_in + 1j * wz])
    mismatch = max(np.min(np.abs(candidates - v)) / abs(v) for v in lam)
    assert mismatch < 1e-9


def test_pitch_rate_of_the_frame_gives_the_gyroscopic_moment_ip_omega_w():
    """A steady frame rate w_y across a rotor spinning at Omega needs the moment Ip Omega w_y about x
    (d/dt of the angular momentum Ip Omega z turned by w_y): the bearings' couple must supply it."""
    model = load_rotor(SHIP_ROTOR).model()
    speed, wy = 100.0, 0.3
    _, _, Kb, f = _frame_system(model, speed, (0.0, wy, 0.0))
    q = np.linalg.solve(Kb, f)
    # Bearing forces on the rotor (10 MN/m at nodes 0 and 4, z = 0 and 1.0 m) along y.
    Fy = [-1e7 * q[model.dof(n, "y")] for n in (0, 4)]
    moment_x = -(model.node_z[0] * Fy[0] + model.node_z[4] * Fy[1])  # M_x = y F_z - z F_y
    disk_mass = 7810 * np.pi / 4 * (0.35**2 - 0.05**2) * 0.07
    Ip = 0.5 * disk_mass * (0.175**2 + 0.025**2) + 7810 * np.pi / 32 * 0.05**4 * 1.5  # disk + shaft
    assert abs(Fy[0] + Fy[1]) < 1e-9 * abs(Fy[0])  # a pure couple
    assert_allclose(moment_x, Ip * speed * wy, rtol=1e-3)  # 1e-3: the shaft's polar inertia is consistent-mass


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 35.0])
def test_disk_on_springs_in_a_frame_turning_about_a_lateral_axis(direction_deg):
    """Rigid disk (m, Id, Ip) on springs k, k_theta at the frame origin, not spinning, frame rate w across
    its axis. Newton in the rotating frame: translation across w softens to k/m - w^2, along w unchanged.
    Lagrange with T = 1/2 [Id (theta'^2 + w^2 cos^2 theta) + Ip w^2 sin^2 theta]: the tilt about the axis
    across w has (k_theta - (Ip - Id) w^2)/Id, the tilt about w itself k_theta/Id."""
    m, Id, Ip, k, kt = 12.0, 0.05, 0.09, 4e5, 3e3
    M = np.diag([m, m, Id, Id])
    G = np.zeros((4, 4))
    G[2, 3], G[3, 2] = Ip, -Ip
    model = RotorModel(np.array([0.0]), LATERAL_DOFS, M, G, np.diag([k, k, kt, kt]), np.zeros((4, 4)),
                       M_rot=np.diag([0.0, 0.0, Id, Id]))
    w = 9.0
    ang = np.radians(direction_deg)
    _, Cb, Kb, _ = _frame_system(model, 0.0, (w * np.cos(ang), w * np.sin(ang), 0.0))
    freqs = np.sort(np.abs(np.linalg.eigvals(_first_order(M, Cb, Kb)).imag))[::2]
    expected = np.sort(np.sqrt([k / m, k / m - w**2, kt / Id, (kt - (Ip - Id) * w**2) / Id]))
    assert_allclose(freqs, expected, rtol=1e-12)


def test_rotary_inertia_matrix_is_what_the_rotary_inertia_option_adds(shaft_builder):
    shaft = shaft_builder(8, 0.8, 0.04)
    with_r = assemble(shaft, rotary_inertia=True)
    without = assemble(shaft, rotary_inertia=False)
    assert_allclose(with_r.M_rot, with_r.M - without.M, atol=1e-15)
    assert np.abs(with_r.M_rot).max() > 0


def _held_reference(A, B, u, dA_seq, b_seq, h):
    """Exact solution of x' = (A + dA_k) x + B u + b_k with everything held over each step (augmented expm)."""
    n = A.shape[0]
    x = np.zeros(n)
    out = [x]
    for dA, b in zip(dA_seq, b_seq, strict=True):
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = (A + dA) * h
        aug[:n, n] = (B * u + b) * h
        x = sla.expm(aug)[:n] @ np.append(x, 1.0)
        out.append(x)
    return np.array(out)


def _etdrk2(A, B, u, dA_seq, b_seq, h):
    Ad, Bd = zoh_discretize(A, B[:, None], h)
    P1, P2 = phi_matrices(A, h)
    x = np.zeros(A.shape[0])
    out = [x]
    for dA, b in zip(dA_seq, b_seq, strict=True):
        x = etdrk2_correction(Ad @ x + Bd[:, 0] * u, x, P1, P2, dA, b)
        out.append(x)
    return np.array(out)


def test_etdrk2_step_is_second_order_and_close_to_the_exact_held_solution():
    """The ship rotor at 1000 rpm with the frame pitching, yawing and rolling at 1 rad/s amplitude (ten
    times a ship's): ETDRK2 against the exact solution of the same held-input problem."""
    lin = load_linear_model(SHIP_ROTOR)
    speed = 1000 * np.pi / 30
    A = lin.A(speed)
    B = lin.B[:, lin.input_index("base.ay")]
    errors = []
    for h in (1e-3, 5e-4):
        t = np.arange(int(round(0.4 / h))) * h
        dA_seq, b_seq = [], []
        for tk in t:
            w = np.array([np.sin(2 * np.pi * 2 * tk), np.cos(2 * np.pi * 3 * tk), 0.8 * np.sin(2 * np.pi * 5 * tk)])
            alpha = np.array([0.0, 0.0, 0.8 * 2 * np.pi * 5 * np.cos(2 * np.pi * 5 * tk)])
            c, d = coefficients(w, alpha, speed)
            dA_seq.append(lin.base.state_matrix(c))
            b_seq.append(lin.base.forcing_vector(d))
        ref = _held_reference(A, B, 2.0, dA_seq, b_seq, h)
        got = _etdrk2(A, B, 2.0, dA_seq, b_seq, h)
        errors.append(np.abs(got - ref).max() / np.abs(ref).max())
    assert errors[1] < 5e-4  # measured 2.6e-4 (9.5e-4 at 1 ms)
    assert errors[0] / errors[1] > 3.5  # second order: halving h divides the error by 4 (measured 3.7, 3.9 next)


def test_rotation_about_a_point_off_the_axis_gives_the_origin_its_centripetal_acceleration():
    """Frame turning at constant w about z through I = (0.3, 0, 0): O is 0.3 m from the axis -> a = w^2 r
    towards I; an angular acceleration adds alpha x r."""
    w, alpha = np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 5.0])
    a = frame_point_kinematics(np.zeros(3), w, alpha, [-0.3, 0.0, 0.0])
    assert_allclose(a, [4.0 * 0.3, 5.0 * -0.3, 0.0], atol=1e-15)

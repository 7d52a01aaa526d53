"""Mount-point kinematics against the exact rigid-body motion."""

import numpy as np
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from fmus.ship.kinematics import gravity_in_ship_axes, mount_point_motion
from fmus.ship.seakeeping import ShipMotion


def test_linear_kinematics_match_exact_rotation_to_second_order():
    """Small rotation theta(t) = eps sin(w t) (1, -0.5, 0.3): the exact point acceleration from
    R(theta(t)) r (central differences) vs a_G + alpha x r; the difference is O(eps^2)."""
    rng = np.random.default_rng(5)
    r = np.array([-150.0, 4.0, -13.0])
    g = np.array([0.0, 0.0, 8.3])
    direction = np.array([1.0, -0.5, 0.3])
    w, t0, dt = 0.5, 1.3, 1e-3
    lin = rng.normal(size=3)
    for eps in (1e-3, 1e-2):
        def pos(t, eps=eps):
            theta = eps * np.sin(w * t) * direction
            return g + lin * np.sin(w * t) + Rotation.from_rotvec(theta).apply(r)

        acc_exact = (pos(t0 + dt) - 2 * pos(t0) + pos(t0 - dt)) / dt**2
        motion = ShipMotion(
            position=np.r_[lin * np.sin(w * t0), eps * np.sin(w * t0) * direction],
            velocity=np.r_[lin * w * np.cos(w * t0), eps * w * np.cos(w * t0) * direction],
            acceleration=np.r_[-lin * w**2 * np.sin(w * t0), -eps * w**2 * np.sin(w * t0) * direction])
        m = mount_point_motion(motion, g + r, g)
        err = np.linalg.norm(m.acceleration - acc_exact)
        scale = eps * w**2 * np.linalg.norm(r)
        assert err < 3 * eps * scale + 1e-6   # second order in eps
        assert_allclose(m.angular_velocity, eps * w * np.cos(w * t0) * direction, rtol=1e-12)


def test_pure_pitch_moves_the_bow_down():
    """Pitch is positive bow down (right-handed, x forward, z up): alpha_y > 0 at x > 0 gives a_z < 0."""
    motion = ShipMotion(np.zeros(6), np.zeros(6), np.array([0, 0, 0, 0, 1e-3, 0.0]))
    m = mount_point_motion(motion, [100.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert_allclose(m.acceleration, [0.0, 0.0, -0.1], atol=1e-15)


def test_gravity_in_ship_axes_matches_exact_rotation():
    """Ship axes rotated by roll phi about x then pitch theta about y (small): g_ship = R^T (0, 0, -g)."""
    for roll, pitch in ((0.01, 0.0), (0.0, 0.02), (0.005, -0.01)):
        rot = Rotation.from_euler("xyz", [roll, pitch, 0.0])
        exact = rot.inv().apply([0.0, 0.0, -9.81])
        # first order: the neglected terms are g (roll^2 + pitch^2) / 2 at most
        assert_allclose(gravity_in_ship_axes(roll, pitch), exact, rtol=0, atol=9.81 * (roll**2 + pitch**2))

"""Base motion at a mount point of the ship (where the rotor sits), from the motion of the centre of gravity.

Small-angle linear kinematics, consistent with the linear seakeeping model: with ``r = P - G`` the mount
point relative to the centre of gravity in ship coordinates [m], ``theta = (roll, pitch, yaw)``::

    x_P = x_G + theta x r,   v_P = v_G + omega x r,   a_P = a_G + alpha x r

where ``omega = theta'`` (Euler-angle rates equal body rates to first order) and ``alpha = theta''``. The
centripetal term ``omega x (omega x r)`` is second order and left out, as is gravity: the accelerations
are kinematic (what an accelerometer would read minus the gravity it sees); the angles themselves are
outputs of the ship, from which a user adds gravity, ``g_ship ~= g (pitch, -roll, -1)`` in ship axes to first
order (an accelerometer at P reads ``a_P - g_ship``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmus.ship.seakeeping import ShipMotion


@dataclass(frozen=True)
class MountMotion:
    """Motion of the mount point, ship coordinates.

    Attributes
    ----------
    displacement : (3,) ndarray  [m]
    velocity : (3,) ndarray  [m/s]
    acceleration : (3,) ndarray  [m/s^2] linear acceleration (kinematic, no gravity)
    angular_velocity : (3,) ndarray  [rad/s]
    angular_acceleration : (3,) ndarray  [rad/s^2]
    """

    displacement: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray


def gravity_in_ship_axes(roll: float, pitch: float, *, g: float = 9.81) -> np.ndarray:
    """Gravity vector in ship axes [m/s^2] to first order in the angles: ``g (pitch, -roll, -1)``.

    Bow down (pitch > 0) tilts it forward, port side up (roll > 0) tilts it to starboard. (3,) ndarray.
    """
    return g * np.array([pitch, -roll, -1.0])


def mount_point_motion(motion: ShipMotion, mount_point, centre_of_gravity) -> MountMotion:
    """Motion of the point ``mount_point`` (3,) [m, ship frame] of the hull; see module docstring.

    Parameters
    ----------
    motion : ShipMotion
        Motion at the centre of gravity.
    mount_point, centre_of_gravity : (3,) array_like  [m]
    """
    r = np.asarray(mount_point, dtype=float) - np.asarray(centre_of_gravity, dtype=float)
    x, v, a = motion.position, motion.velocity, motion.acceleration
    return MountMotion(
        displacement=x[:3] + np.cross(x[3:], r),
        velocity=v[:3] + np.cross(v[3:], r),
        acceleration=a[:3] + np.cross(a[3:], r),
        angular_velocity=v[3:].copy(),
        angular_acceleration=a[3:].copy(),
    )

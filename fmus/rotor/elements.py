"""Point elements of the FE rotor: rigid disks, point masses and linear connections (bearings, supports,
couplings, added rotational stiffness).

All elements act on the node DOFs named in :mod:`fmus.rotor.timoshenko` (``x, y, theta_x, theta_y`` and,
in 6-DOF models, ``z, theta_z``). SI units throughout.

A :class:`Connection` is the one general linear element: stiffness and damping matrices over a list of DOF
names of one node, to ground (``node2 is None``) or to a second node (relative motion), optionally
tabulated against spin speed. Bearings with the full 2x2 cross-coupled coefficients, Briend-style
couplings (one stiffness per DOF) and the added angular stiffness at disk seats are all connections.

Speed tables are interpolated per coefficient, ``interpolation`` = "linear" (default; piecewise linear
between the table points) or "cubic" (:class:`scipy.interpolate.CubicSpline`, not-a-knot end conditions:
exact for coefficients that are cubic polynomials of the speed, a straight line through two points, a
parabola through three). Outside the table, ``extrapolation`` = "clamp" (default: the end values),
"extrapolate" (the end segment's line, or the end polynomial of the spline) or "error" (a
:class:`~fmus.errors.DefinitionError` naming the element).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from fmus.errors import DefinitionError

RPM = 2 * np.pi / 60  # rad/s per rpm
INTERPOLATIONS = ("linear", "cubic")
EXTRAPOLATIONS = ("clamp", "extrapolate", "error")


@dataclass(frozen=True)
class Disk:
    """Rigid disk at ``node``: mass [kg], diametral ``Id`` and polar ``Ip`` inertia [kg m^2]."""

    node: int
    mass: float
    Id: float
    Ip: float
    name: str = ""

    @classmethod
    def from_geometry(cls, node, *, outer_d, inner_d, thickness, density, name=""):
        """Disk of a hollow cylinder: diameters and thickness [m], density [kg/m^3]."""
        ro, ri = outer_d / 2, inner_d / 2
        mass = density * np.pi * (ro**2 - ri**2) * thickness
        Ip = 0.5 * mass * (ro**2 + ri**2)
        Id = 0.25 * mass * (ro**2 + ri**2) + mass * thickness**2 / 12
        return cls(node, float(mass), float(Id), float(Ip), name)


@dataclass(frozen=True)
class PointMass:
    """Lumped translational mass [kg] at ``node`` (all translations of the node)."""

    node: int
    mass: float
    name: str = ""


@dataclass(frozen=True)
class Connection:
    """Linear spring-damper on named DOFs of ``node``, to ground or to ``node2``.

    Attributes
    ----------
    node : int
    dofs : tuple of str
        DOF names (see :mod:`fmus.rotor.timoshenko`), defining the rows/columns of the tables.
    stiffness : ndarray, shape (s, k, k)
        Stiffness [N/m, N/rad, N m/rad] at each tabulated speed (``s = 1`` for constant coefficients).
    damping : ndarray, shape (s, k, k)
        Damping [N s/m, ...].
    speeds : ndarray, shape (s,)
        Spin speeds of the table [rad/s] (ignored when ``s = 1``).
    node2 : int or None
        Second node; the element then acts on the relative DOF ``q(node) - q(node2)``.
    kind, name : str
        Informational ("bearing", "coupling", "rotational_spring", "support").
    interpolation : str
        "linear" or "cubic" between the table speeds (module docstring).
    extrapolation : str
        "clamp", "extrapolate" or "error" outside the table.
    source : tuple of (str or None, str or None)
        File and dotted field the element came from, for the "error" extrapolation's message.
    """

    node: int
    dofs: tuple[str, ...]
    stiffness: np.ndarray
    damping: np.ndarray
    speeds: np.ndarray
    node2: int | None = None
    kind: str = "support"
    name: str = ""
    interpolation: str = "linear"
    extrapolation: str = "clamp"
    source: tuple = (None, None)

    def __post_init__(self):
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be one of {INTERPOLATIONS}, got {self.interpolation!r}")
        if self.extrapolation not in EXTRAPOLATIONS:
            raise ValueError(f"extrapolation must be one of {EXTRAPOLATIONS}, got {self.extrapolation!r}")

    def coefficients(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damping (k, k) at spin speed ``speed`` [rad/s], interpolated in the speed table."""
        if self.stiffness.shape[0] == 1:
            return self.stiffness[0], self.damping[0]
        lo, hi = self.speeds[0], self.speeds[-1]
        s = float(speed)
        if not lo <= s <= hi:
            if self.extrapolation == "error":
                raise DefinitionError(
                    self.source[0], self.source[1],
                    f"speed {s / RPM:g} rpm is outside the speed table {lo / RPM:g}..{hi / RPM:g} rpm "
                    "(extrapolation = 'error')",
                )
            if self.extrapolation == "clamp":
                s = min(max(s, lo), hi)
        if self.interpolation == "cubic":
            # not-a-knot spline of each coefficient; beyond the table its end polynomials (extrapolate)
            k = CubicSpline(self.speeds, self.stiffness, axis=0, extrapolate=True)(s)
            c = CubicSpline(self.speeds, self.damping, axis=0, extrapolate=True)(s)
            return k, c
        # linear; outside the table (extrapolate) the end segment's line, w outside [0, 1]
        j = int(np.clip(np.searchsorted(self.speeds, s) - 1, 0, len(self.speeds) - 2))
        w = (s - self.speeds[j]) / (self.speeds[j + 1] - self.speeds[j])
        return (
            (1 - w) * self.stiffness[j] + w * self.stiffness[j + 1],
            (1 - w) * self.damping[j] + w * self.damping[j + 1],
        )

    def table_summary(self) -> dict:
        """How the speed table is read: element, speed range [rpm], interpolation, extrapolation."""
        lo, hi = self.speed_range or (0.0, 0.0)
        return {
            "element": self.source[1] or f"{self.kind} on node {self.node}",
            "name": self.name,
            "node": self.node,
            "speed_range_rpm": [lo / RPM, hi / RPM],
            "n_speeds": int(self.speeds.size),
            "interpolation": self.interpolation,
            "extrapolation": self.extrapolation,
        }

    @property
    def speed_range(self) -> tuple[float, float] | None:
        """``(lowest, highest)`` table speed [rad/s], None for constant coefficients."""
        return (float(self.speeds[0]), float(self.speeds[-1])) if self.speed_dependent else None

    @property
    def speed_dependent(self) -> bool:
        return self.stiffness.shape[0] > 1


def bearing(
    node, *, kxx, kyy, kxy=0.0, kyx=0.0, cxx=0.0, cyy=0.0, cxy=0.0, cyx=0.0, speeds=None, node2=None, name="",
    interpolation="linear", extrapolation="clamp", source=(None, None),
):
    """Lateral bearing/support with the full 2x2 stiffness [N/m] and damping [N s/m] matrices.

    Each coefficient is a scalar or an array over ``speeds`` [rad/s] (same length for all arrays);
    ``interpolation`` and ``extrapolation`` as in :class:`Connection`.
    """
    vals = [np.atleast_1d(np.asarray(v, float)) for v in (kxx, kxy, kyx, kyy, cxx, cxy, cyx, cyy)]
    s = max(v.size for v in vals)
    vals = [np.broadcast_to(v, (s,)) for v in vals]
    K = np.stack([np.stack([vals[0], vals[1]], -1), np.stack([vals[2], vals[3]], -1)], -2)
    C = np.stack([np.stack([vals[4], vals[5]], -1), np.stack([vals[6], vals[7]], -1)], -2)
    sp = np.zeros(1) if speeds is None else np.asarray(speeds, float)
    return Connection(node, ("x", "y"), K, C, sp, node2, "bearing", name, interpolation, extrapolation, source)


def diagonal_connection(
    node, stiffness: dict, damping: dict | None = None, *, node2=None, kind="support", name=""
):
    """Connection with one stiffness (and damping) per DOF name, e.g. a flexible coupling."""
    damping = damping or {}
    dofs = tuple(dict.fromkeys([*stiffness, *damping]))
    k = np.diag([float(stiffness.get(d, 0.0)) for d in dofs])[None]
    c = np.diag([float(damping.get(d, 0.0)) for d in dofs])[None]
    return Connection(node, dofs, k, c, np.zeros(1), node2, kind, name)

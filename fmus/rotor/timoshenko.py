"""Timoshenko shaft element: mass, stiffness and gyroscopic matrices, vectorized over elements.

Frame and conventions (used by the whole FE rotor package)
-----------------------------------------------------------
Spin axis ``z`` from drive end to non-drive end; ``x``, ``y`` lateral, right-handed; spin ``Omega`` > 0
about ``+z``. Per node the lateral DOFs are ordered ``[x, y, theta_x, theta_y]`` (translations [m],
small rotations about the ``x`` and ``y`` axes [rad]); the 6-DOF option appends ``[z, theta_z]`` (axial
translation, torsion), so a node is ``[x, y, theta_x, theta_y, z, theta_z]``.

With these signs the slopes are ``dx/dz = +theta_y`` and ``dy/dz = -theta_x``: the ``x-z`` plane uses
``(x, theta_y)`` like a textbook planar beam ``(w, w')``, the ``y-z`` plane uses ``(y, -theta_x)``.

Equation of motion ``M q'' + (C + Omega G) q' + K q = f``; ``G`` is skew-symmetric. For a rigid disk of
polar inertia ``Ip`` it gives ``Id theta_x'' + Ip Omega theta_y' = M_x`` and
``Id theta_y'' - Ip Omega theta_x' = M_y`` (angular momentum ``Ip Omega`` along the tilted axis
``(theta_y, -theta_x, 1)``), so forward-whirl frequencies rise with speed.

Element matrices: Friswell et al., *Dynamics of Rotating Machines* (2010), sect. 5.4: Timoshenko beam with
shear parameter ``phi = 12 E I / (kappa G A L^2)``, consistent translational and rotary inertia, the
gyroscopic matrix equal to ``2 x`` the rotary-inertia matrix arranged skew between the planes. Shear
coefficient after Cowper (1966) for hollow circular sections.
"""

from __future__ import annotations

import numpy as np

LATERAL_DOFS = ("x", "y", "theta_x", "theta_y")
AXIAL_TORSION_DOFS = ("z", "theta_z")

# Local element DOF order: node 1 then node 2, each node's DOFs in the order above.
# Planar (w, psi) DOF indices inside the 8 lateral element DOFs, for the two planes; the y-plane
# rotation is -theta_x, handled by the sign vector.
_XPLANE = np.array([0, 3, 4, 7])  # x1, theta_y1, x2, theta_y2
_YPLANE = np.array([1, 2, 5, 6])  # y1, theta_x1, y2, theta_x2
_YSIGN = np.array([1.0, -1.0, 1.0, -1.0])  # (y, -theta_x)


def cowper_shear_coefficient(outer_d, inner_d, poisson):
    """Cowper's shear coefficient of a hollow circular section.

    Parameters
    ----------
    outer_d, inner_d : array_like
        Outer and inner diameters [m] (``inner_d = 0`` for a solid shaft).
    poisson : array_like
        Poisson's ratio [-].

    Returns
    -------
    ndarray
        ``kappa`` [-]; ``6 (1 + nu) / (7 + 6 nu)`` for a solid section.
    """
    m2 = (np.asarray(inner_d, float) / np.asarray(outer_d, float)) ** 2
    nu = np.asarray(poisson, float)
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def section_properties(outer_d, inner_d):
    """Area [m^2] and second moment of area [m^4] of hollow circular sections (arrays of shape (n,))."""
    do = np.asarray(outer_d, float)
    di = np.asarray(inner_d, float)
    area = np.pi / 4 * (do**2 - di**2)
    inertia = np.pi / 64 * (do**4 - di**4)
    return area, inertia


def planar_matrices(length, EI, rhoA, rhoI, phi):
    """Planar Timoshenko beam matrices in ``(w1, psi1, w2, psi2)``, vectorized.

    Parameters
    ----------
    length : array_like, shape (n,)
        Element length [m].
    EI : array_like, shape (n,)
        Bending stiffness [N m^2].
    rhoA, rhoI : array_like, shape (n,)
        Mass per length [kg/m] and rotary inertia per length [kg m].
    phi : array_like, shape (n,)
        Shear parameter ``12 E I / (kappa G A L^2)`` [-]; zero gives Euler-Bernoulli.

    Returns
    -------
    M_t, M_r, K : ndarray, shape (n, 4, 4)
        Translational mass, rotary inertia and stiffness matrices (SI; rows N, N m).
    """
    L = np.asarray(length, float)[:, None, None]
    EI, rhoA, rhoI, phi = (
        np.broadcast_to(np.asarray(v, float), L.shape[:1])[:, None, None] for v in (EI, rhoA, rhoI, phi)
    )
    o = np.ones_like(L)

    def mat(rows):
        return np.concatenate([np.concatenate(r, axis=2) for r in rows], axis=1)

    K = (
        EI
        / (L**3 * (1 + phi))
        * mat(
            [
                [12 * o, 6 * L, -12 * o, 6 * L],
                [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
                [-12 * o, -6 * L, 12 * o, -6 * L],
                [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2],
            ]
        )
    )
    m1 = 312 + 588 * phi + 280 * phi**2
    m2 = (44 + 77 * phi + 35 * phi**2) * L
    m3 = 108 + 252 * phi + 140 * phi**2
    m4 = (26 + 63 * phi + 35 * phi**2) * L
    m5 = (8 + 14 * phi + 7 * phi**2) * L**2
    m6 = (6 + 14 * phi + 7 * phi**2) * L**2
    M_t = (
        rhoA
        * L
        / (840 * (1 + phi) ** 2)
        * mat(
            [
                [m1, m2, m3, -m4],
                [m2, m5, m4, -m6],
                [m3, m4, m1, -m2],
                [-m4, -m6, -m2, m5],
            ]
        )
    )
    m7 = (3 - 15 * phi) * L
    m8 = (4 + 5 * phi + 10 * phi**2) * L**2
    m9 = (1 + 5 * phi - 5 * phi**2) * L**2
    M_r = (
        rhoI
        / (30 * L * (1 + phi) ** 2)
        * mat(
            [
                [36 * o, m7, -36 * o, m7],
                [m7, m8, -m7, -m9],
                [-36 * o, -m7, 36 * o, -m7],
                [m7, -m9, -m7, m8],
            ]
        )
    )
    return M_t, M_r, K


def lateral_from_planar(P, *, skew=False):
    """Place planar (n, 4, 4) matrices into the two lateral planes of (n, 8, 8) element matrices.

    With ``skew=False`` the same planar matrix acts in both planes (mass, stiffness). With ``skew=True``
    it couples them skew-symmetrically as the gyroscopic matrix does: ``G[x-plane, y-plane] = P``,
    ``G[y-plane, x-plane] = -P`` in planar coordinates (see the module docstring for the derivation).
    """
    n = P.shape[0]
    out = np.zeros((n, 8, 8))
    Py = P * _YSIGN[None, :, None] * _YSIGN[None, None, :]
    if not skew:
        out[:, _XPLANE[:, None], _XPLANE[None, :]] = P
        out[:, _YPLANE[:, None], _YPLANE[None, :]] = Py
    else:
        out[:, _XPLANE[:, None], _YPLANE[None, :]] = P * _YSIGN[None, None, :]
        out[:, _YPLANE[:, None], _XPLANE[None, :]] = -P * _YSIGN[None, :, None]
    return out


def element_matrices(
    length,
    outer_d,
    inner_d,
    E,
    G,
    rho,
    poisson,
    *,
    shear=True,
    rotary_inertia=True,
    axial_torsion=False,
    stiffness_outer_d=None,
):
    """Mass, gyroscopic and stiffness matrices of shaft elements in the global node DOF order.

    Parameters
    ----------
    length, outer_d, inner_d : array_like, shape (n,)
        Element length and diameters [m].
    E, G, rho, poisson : array_like, shape (n,) or scalar
        Material: Young's modulus [Pa], shear modulus [Pa], density [kg/m^3], Poisson's ratio [-].
    shear, rotary_inertia : bool, keyword-only
        Timoshenko effects (both off gives the Euler-Bernoulli element with translational inertia only).
    axial_torsion : bool, keyword-only
        Return 12 x 12 matrices with the axial bar and torsion shaft DOFs appended per node.
    stiffness_outer_d : array_like, optional
        Outer diameter used for stiffness [m] when it differs from the one used for mass (a laminated
        stack or shrink-fitted sleeve adds mass but little bending stiffness). Defaults to ``outer_d``.

    Returns
    -------
    M, Gy, K : ndarray, shape (n, d, d)
        ``d = 8`` (4 lateral DOFs per node) or ``12``; ``Gy`` is per unit spin speed [kg m^2].
    """
    length = np.atleast_1d(np.asarray(length, float))
    n = length.size
    outer_d = np.broadcast_to(np.asarray(outer_d, float), (n,))
    inner_d = np.broadcast_to(np.asarray(inner_d, float), (n,))
    k_d = (
        outer_d if stiffness_outer_d is None else np.broadcast_to(np.asarray(stiffness_outer_d, float), (n,))
    )
    E, G, rho, nu = (np.broadcast_to(np.asarray(v, float), (n,)) for v in (E, G, rho, poisson))
    area_m, inertia_m = section_properties(outer_d, inner_d)
    area_k, inertia_k = section_properties(k_d, inner_d)
    kappa = cowper_shear_coefficient(k_d, inner_d, nu)
    # Shear parameter from the stiffness section, used consistently in the mass shape functions.
    phi = 12 * E * inertia_k / (kappa * G * area_k * length**2) if shear else np.zeros(n)
    M_t4, M_r4, K4 = planar_matrices(length, E * inertia_k, rho * area_m, rho * inertia_m, phi)
    M4 = M_t4 + (M_r4 if rotary_inertia else 0.0)
    M = lateral_from_planar(M4)
    K = lateral_from_planar(K4)
    # Distributed polar inertia rho*Ip = 2 rho I: gyroscopic = 2 x rotary-inertia matrix, skew.
    Gy = lateral_from_planar(2.0 * M_r4, skew=True)
    if not axial_torsion:
        return M, Gy, K
    M12, G12, K12 = (np.zeros((n, 12, 12)) for _ in range(3))
    lat = np.array([0, 1, 2, 3, 6, 7, 8, 9])
    for big, small in ((M12, M), (G12, Gy), (K12, K)):
        big[:, lat[:, None], lat[None, :]] = small
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    cons = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    polar_k = 2 * inertia_k
    polar_m = 2 * inertia_m
    for idx, stiff, mass in (
        (np.array([4, 10]), E * area_k / length, rho * area_m * length),  # axial bar
        (np.array([5, 11]), G * polar_k / length, rho * polar_m * length),  # torsion (St-Venant, circular)
    ):
        K12[:, idx[:, None], idx[None, :]] = stiff[:, None, None] * bar
        M12[:, idx[:, None], idx[None, :]] = mass[:, None, None] * cons
    return M12, G12, K12

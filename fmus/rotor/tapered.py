"""Tapered Timoshenko shaft element: diameters varying linearly from the left (DE) to the right end.

The element uses the shape functions of the uniform Timoshenko element of :mod:`fmus.rotor.timoshenko`
(Friswell et al. 2010, sect. 5.4; interdependent interpolation, shear parameter ``phi``) and integrates the
varying section properties along it by Gauss-Legendre quadrature:

- stiffness ``K = int E I(z) psi'^T psi' dz + int kappa G A(z) gamma^T gamma dz`` with the rotation
  shape functions ``psi`` and the (constant) shear strain ``gamma = w' - psi`` of the element;
- translational mass ``int rho A(z) N^T N dz``, rotary inertia ``int rho I(z) psi^T psi dz``; gyroscopic
  matrix twice the rotary-inertia matrix, arranged skew between the planes as in the uniform element;
- 6-DOF models: axial bar ``int E A(z)`` / ``int rho A(z)`` and torsion ``int G J(z)`` / ``int rho J(z)``
  with linear shape functions.

``A(z)`` is quadratic and ``I(z)`` quartic in ``z`` for linearly varying diameters, so 6 Gauss points
integrate every term exactly (polynomials up to degree 8). The element's ``phi`` (which fixes the shape
functions) and ``kappa`` are taken, as in ROSS's tapered ``ShaftElement``, from the mid-length section
(``phi = 12 E I_mid / (kappa G A_mid L^2)``) and from Cowper's coefficient of the mean diameters; this
choice only affects how fast a mesh converges (a uniform element is recovered exactly, and the shear term
integrates ``kappa G A(z)``).
"""

from __future__ import annotations

import numpy as np

from fmus.rotor.timoshenko import cowper_shear_coefficient, lateral_from_planar, section_properties

N_GAUSS = 6  # exact for the degree-8 integrands of linearly tapered sections


def _planar_shapes(xi, L, phi):
    """Displacement ``N`` and rotation ``P`` shape functions and their z-derivatives at ``xi`` in [0, 1].

    Returns arrays of shape (q, 4) for the planar DOFs ``(w1, psi1, w2, psi2)`` (``psi = dw/dz`` in the
    Euler-Bernoulli limit ``phi = 0``).
    """
    x = xi[:, None]
    d = 1.0 + phi
    N = np.hstack([
        1 - 3 * x**2 + 2 * x**3 + phi * (1 - x),
        L * (x - 2 * x**2 + x**3 + phi / 2 * (x - x**2)),
        3 * x**2 - 2 * x**3 + phi * x,
        L * (-(x**2) + x**3 + phi / 2 * (x**2 - x)),
    ]) / d
    dN = np.hstack([
        -6 * x + 6 * x**2 - phi,
        L * (1 - 4 * x + 3 * x**2 + phi / 2 * (1 - 2 * x)),
        6 * x - 6 * x**2 + phi,
        L * (-2 * x + 3 * x**2 + phi / 2 * (2 * x - 1)),
    ]) / (d * L)
    P = np.hstack([
        6 * (x**2 - x) / L,
        1 - 4 * x + 3 * x**2 + phi * (1 - x),
        -6 * (x**2 - x) / L,
        -2 * x + 3 * x**2 + phi * x,
    ]) / d
    dP = np.hstack([
        6 * (2 * x - 1) / L,
        -4 + 6 * x - phi,
        -6 * (2 * x - 1) / L,
        -2 + 6 * x + phi,
    ]) / (d * L)
    return N, dN, P, dP


def tapered_element_matrices(
    length,
    outer_d_left,
    outer_d_right,
    inner_d_left,
    inner_d_right,
    E,
    G,
    rho,
    poisson,
    *,
    shear=True,
    rotary_inertia=True,
    axial_torsion=False,
):
    """Mass, gyroscopic and stiffness matrices of linearly tapered shaft elements.

    Parameters
    ----------
    length : array_like, shape (n,)
        Element lengths [m].
    outer_d_left, outer_d_right, inner_d_left, inner_d_right : array_like, shape (n,)
        Diameters at the element's left (lower ``z``) and right ends [m].
    E, G, rho, poisson : array_like, shape (n,) or scalar
        Young's modulus [Pa], shear modulus [Pa], density [kg/m^3], Poisson's ratio [-].
    shear, rotary_inertia, axial_torsion : bool, keyword-only
        As in :func:`fmus.rotor.timoshenko.element_matrices`.

    Returns
    -------
    M, Gy, K : ndarray, shape (n, d, d)
        ``d = 8`` or ``12``, global node DOF order; ``Gy`` per unit spin speed [kg m^2].
    """
    L = np.atleast_1d(np.asarray(length, float))
    n = L.size
    odl, odr, idl, idr, E, G, rho, nu = (
        np.broadcast_to(np.asarray(v, float), (n,))
        for v in (outer_d_left, outer_d_right, inner_d_left, inner_d_right, E, G, rho, poisson)
    )
    xi, wq = np.polynomial.legendre.leggauss(N_GAUSS)
    xi, wq = 0.5 * (xi + 1.0), 0.5 * wq  # on [0, 1]
    # section properties at the quadrature points, (n, q)
    do = odl[:, None] + (odr - odl)[:, None] * xi[None, :]
    di = idl[:, None] + (idr - idl)[:, None] * xi[None, :]
    Az, Iz = section_properties(do, di)
    a_mid, i_mid = section_properties(0.5 * (odl + odr), 0.5 * (idl + idr))
    kappa = cowper_shear_coefficient(0.5 * (odl + odr), 0.5 * (idl + idr), nu)
    phi = 12 * E * i_mid / (kappa * G * a_mid * L**2) if shear else np.zeros(n)
    M4, Mr4, K4 = (np.zeros((n, 4, 4)) for _ in range(3))
    for e in range(n):
        N, dN, P, dP = _planar_shapes(xi, L[e], phi[e])
        gam = dN - P  # shear strain per DOF; constant along the element
        w = wq * L[e]
        M4[e] = np.einsum("q,qi,qj->ij", w * rho[e] * Az[e], N, N)
        Mr4[e] = np.einsum("q,qi,qj->ij", w * rho[e] * Iz[e], P, P)
        K4[e] = np.einsum("q,qi,qj->ij", w * E[e] * Iz[e], dP, dP)
        if shear:
            K4[e] += np.einsum("q,qi,qj->ij", w * kappa[e] * G[e] * Az[e], gam, gam)
    Mlat = lateral_from_planar(M4 + (Mr4 if rotary_inertia else 0.0))
    Klat = lateral_from_planar(K4)
    Glat = lateral_from_planar(2.0 * Mr4, skew=True)
    if not axial_torsion:
        return Mlat, Glat, Klat
    M12, G12, K12 = (np.zeros((n, 12, 12)) for _ in range(3))
    lat = np.array([0, 1, 2, 3, 6, 7, 8, 9])
    for big, small in ((M12, Mlat), (G12, Glat), (K12, Klat)):
        big[:, lat[:, None], lat[None, :]] = small
    lin = np.stack([1.0 - xi, xi], axis=1)  # (q, 2) linear shape functions
    dlin = np.array([-1.0, 1.0])
    for idx, stiff, mass in (
        (np.array([4, 10]), E[:, None] * Az, rho[:, None] * Az),  # axial bar
        (np.array([5, 11]), G[:, None] * 2 * Iz, rho[:, None] * 2 * Iz),  # torsion, J = 2 I (circular)
    ):
        ks = (stiff * wq[None, :]).sum(1) / L  # int EA dz * (dN/dz)^2 = mean(EA) / L
        ms = np.einsum("eq,qi,qj->eij", mass * wq[None, :] * L[:, None], lin, lin)
        K12[:, idx[:, None], idx[None, :]] = ks[:, None, None] * np.outer(dlin, dlin)[None]
        M12[:, idx[:, None], idx[None, :]] = ms
    return M12, G12, K12

"""Capytaine as we use it (3.0 API), on a floating hemisphere with known answers.

References
----------
- omega -> inf: the free surface acts as phi = 0, the odd image of the heaving hemisphere is a whole sphere
  in translation, so A33 = (1/2) rho (4/3 pi a^3) / 2 = 0.5 rho (2/3 pi a^3) exactly.
- omega -> 0: Hulme (1982, J. Fluid Mech. 121, Table 1) gives A33 / (rho 2/3 pi a^3) = 0.8310.
- finite omega: Haskind's relation (energy conservation; independent of the radiation solution, it uses the
  diffraction problem): B33 = w k |X3|^2 / (2 rho g^2) for an axisymmetric body in deep water.

Tolerance: flat panels converge at first order at the waterline; with 400 panels the measured errors are
2-3 % (A33) and < 4 % (Haskind), and they shrink when the mesh is refined (checked below), so 4 % / 5 %.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

cpt = pytest.importorskip("capytaine")

RHO, G, A = 1000.0, 9.81, 1.0
NORM = RHO * 2 / 3 * np.pi * A**3


def _hemisphere(resolution, *, lid=False):
    mesh = cpt.mesh_sphere(radius=A, resolution=resolution).immersed_part()
    lid_mesh = mesh.generate_lid(z=-0.05 * A) if lid else None
    body = cpt.FloatingBody(mesh=mesh, lid_mesh=lid_mesh, dofs=cpt.rigid_body_dofs())
    return body.with_only_dofs(["Heave"])


@pytest.fixture(scope="module")
def solver():
    return cpt.BEMSolver()


def _a33(solver, body, omega):
    res = solver.solve(cpt.RadiationProblem(body=body, radiating_dof="Heave", omega=omega, rho=RHO, g=G),
                       keep_details=False)
    return res.added_mass["Heave"] / NORM


def test_hemisphere_heave_added_mass_limits(solver):
    fine, coarse = _hemisphere((20, 40)), _hemisphere((10, 20))
    a_inf, a_0 = _a33(solver, fine, np.inf), _a33(solver, fine, 0.0)
    assert_allclose(a_inf, 0.5, rtol=0.04)
    assert_allclose(a_0, 0.8310, rtol=0.04)
    # the error decreases with refinement (first-order convergence of flat panels)
    assert abs(_a33(solver, coarse, np.inf) - 0.5) > abs(a_inf - 0.5)
    assert abs(_a33(solver, coarse, 0.0) - 0.8310) > abs(a_0 - 0.8310)


@pytest.mark.parametrize("ka", [0.5, 1.0, 2.0])
def test_hemisphere_heave_damping_obeys_haskind(solver, ka):
    from capytaine.bem.airy_waves import froude_krylov_force

    body = _hemisphere((20, 40), lid=True)
    omega = np.sqrt(ka * G / A)
    rad = solver.solve(cpt.RadiationProblem(body=body, radiating_dof="Heave", omega=omega, rho=RHO, g=G),
                       keep_details=False)
    dif = solver.solve(cpt.DiffractionProblem(body=body, wave_direction=0.0, omega=omega, rho=RHO, g=G),
                       keep_details=False)
    x3 = dif.forces["Heave"] + froude_krylov_force(dif)["Heave"]
    k = omega**2 / G
    assert_allclose(rad.radiation_damping["Heave"], omega * k * abs(x3) ** 2 / (2 * RHO * G**2), rtol=0.05)

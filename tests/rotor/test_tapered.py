"""Tapered Timoshenko shaft element (fmus/rotor/tapered.py): uniform limit, mesh convergence, ROSS, TOML.

Reference for convergence: a very fine mesh of uniform steps (midpoint diameters, 200 and 400 elements,
Richardson-extrapolated for the staircase's h^2 error; the extrapolation is checked against 100/200 to
1e-7), solved sparse in one plane.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import sparse
from scipy.sparse.linalg import eigsh

from fmus.errors import DefinitionError
from fmus.rotor import load_rotor
from fmus.rotor.assembly import ShaftElements, assemble
from fmus.rotor.modal import modes
from fmus.rotor.tapered import tapered_element_matrices
from fmus.rotor.timoshenko import element_matrices

E, G, RHO = 211e9, 81.2e9, 7810.0
NU = E / (2 * G) - 1
# free-free hollow cone frustum, L/d ~ 10: shear and rotary inertia matter
L_BEAM, ODL, ODR, IDL, IDR = 1.0, 0.12, 0.05, 0.02, 0.03


def _shaft(n, *, tapered):
    f = lambda v: np.full(n, v)  # noqa: E731
    if tapered:
        x = np.linspace(0, 1, n + 1)
        od, i_d = ODL + (ODR - ODL) * x, IDL + (IDR - IDL) * x
        return ShaftElements(f(L_BEAM / n), od[:-1], i_d[:-1], f(E), f(G), f(RHO), f(NU), od[:-1],
                             outer_d_right=od[1:], inner_d_right=i_d[1:])
    x = (np.arange(n) + 0.5) / n  # uniform steps with the midpoint diameters
    od, i_d = ODL + (ODR - ODL) * x, IDL + (IDR - IDL) * x
    return ShaftElements(f(L_BEAM / n), od, i_d, f(E), f(G), f(RHO), f(NU), od)


def _free_free_hz(shaft, k=4, **kw):
    """Lowest ``k`` bending frequencies [Hz] in the x-z plane (the two rigid-body modes dropped)."""
    model = assemble(shaft, **kw)
    M, _, _, K = model.matrices(0.0)
    ix = (np.arange(model.n_nodes)[:, None] * 4 + np.array([0, 3])[None]).ravel()
    w2 = eigsh(sparse.csc_matrix(K[np.ix_(ix, ix)]), k=2 + k, M=sparse.csc_matrix(M[np.ix_(ix, ix)]),
               sigma=-1.0, return_eigenvectors=False)
    return np.sqrt(np.sort(w2)[2:]) / (2 * np.pi)


@pytest.mark.parametrize("six", [False, True])
@pytest.mark.parametrize("shear", [True, False])
def test_taper_with_equal_ends_is_the_uniform_element(six, shear):
    lengths, od, i_d = [0.1, 0.3, 0.05], [0.05, 0.2, 0.03], [0.0, 0.05, 0.01]
    uni = element_matrices(lengths, od, i_d, E, G, RHO, NU, shear=shear, rotary_inertia=shear, axial_torsion=six)
    tap = tapered_element_matrices(lengths, od, od, i_d, i_d, E, G, RHO, NU, shear=shear, rotary_inertia=shear,
                                   axial_torsion=six)
    for a, b in zip(uni, tap, strict=True):
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()


@pytest.mark.parametrize("timoshenko", [True, False])
def test_tapered_free_free_beam_converges_to_the_fine_uniform_step_mesh(timoshenko):
    kw = {} if timoshenko else {"shear": False, "rotary_inertia": False}
    s0, s1, s2 = (_free_free_hz(_shaft(n, tapered=False), **kw) for n in (100, 200, 400))
    ref = s2 + (s2 - s1) / 3  # staircase error is O(h^2)
    assert_allclose(s1 + (s1 - s0) / 3, ref, rtol=2e-7)  # the reference itself is good to ~1e-8
    err = {n: _free_free_hz(_shaft(n, tapered=True), **kw) / ref - 1 for n in (8, 16, 32)}
    stair8 = _free_free_hz(_shaft(8, tapered=False), **kw) / ref - 1
    if timoshenko:
        # constant shear strain per element (ROSS's formulation): O(h^2), from above (Rayleigh-Ritz bound)
        # measured: mode 1: 4.9e-3, 1.8e-3, 5.1e-4; mode 4: 3.1e-2, 8.9e-3, 2.3e-3
        assert np.all(err[32] > 0) and np.all(err[32] < [1e-3, 1.5e-3, 2.5e-3, 4.6e-3])
        assert np.all(err[16] / err[32] > 3.0)
        # better than uniform steps with the same number of elements in the lowest two modes
        assert np.all(np.abs(err[8][:2]) < 0.7 * np.abs(stair8[:2]))
    else:
        # Euler-Bernoulli: exact integration of the cubic element, O(h^4); measured mode 1: 8e-5, 5.6e-6, 3.8e-7
        assert np.all(err[32] > 0) and np.all(err[32] < [1e-6, 6e-6, 2.1e-5, 6e-5])
        assert np.all(err[16] / err[32] > 12.0)
        assert np.all(np.abs(err[8][:2]) < 0.05 * np.abs(stair8[:2]))  # 8e-5 vs 1.6e-2
        assert np.all(np.abs(err[8]) < 0.5 * np.abs(stair8))


def test_tapered_rotor_matches_ross():
    rs = pytest.importorskip("ross")
    steel = rs.Material(name="taper_steel", rho=RHO, E=E, G_s=G)
    geo = [(0.15, 0.05, 0.05, 0.0, 0.0), (0.25, 0.05, 0.09, 0.01, 0.03), (0.25, 0.09, 0.06, 0.03, 0.02),
           (0.15, 0.06, 0.06, 0.02, 0.02)]
    el = [rs.ShaftElement(L=L, odl=a, odr=b, idl=c, idr=d, material=steel, shear_effects=True,
                          rotary_inertia=True, gyroscopic=True) for L, a, b, c, d in geo]
    # lateral element matrices: identical formulation (ROSS DOFs [x, y, z, alpha, beta, theta])
    perm = np.array([0, 1, 3, 4, 6, 7, 9, 10])  # ROSS indices of our 8 lateral DOFs
    ours = tapered_element_matrices(*np.array(geo).T, E, G, RHO, NU)
    for e, r in enumerate(el):
        for a, b in zip(ours, (r.M(), r.G(), r.K()), strict=True):
            b = b[np.ix_(perm, perm)]
            assert np.abs(a[e] - b).max() <= 1e-12 * np.abs(b).max()
    disk = rs.DiskElement(n=2, m=8.0, Id=0.04, Ip=0.07)
    brg = [rs.BearingElement(n=0, kxx=2e7, cxx=300.0), rs.BearingElement(n=4, kxx=1e7, cxx=300.0)]
    rotor = rs.Rotor(el, [disk], brg)
    from fmus.rotor.elements import Disk, bearing

    sh = ShaftElements(*(np.array(geo)[:, i] for i in (0, 1, 3)), np.full(4, E), np.full(4, G), np.full(4, RHO),
                       np.full(4, NU), np.array(geo)[:, 1], outer_d_right=np.array(geo)[:, 2],
                       inner_d_right=np.array(geo)[:, 4])
    model = assemble(sh, disks=[Disk(2, 8.0, 0.04, 0.07)],
                     connections=[bearing(0, kxx=2e7, kyy=2e7, cxx=300.0, cyy=300.0),
                                  bearing(4, kxx=1e7, kyy=1e7, cxx=300.0, cyy=300.0)])
    for rpm in (0.0, 5000.0):
        w = rpm * np.pi / 30
        # ROSS's own state matrix (run_modal would add a numba compile of its orbit plots, ~20 s)
        lam = np.linalg.eigvals(rotor.A(speed=w))
        wd = np.sort(lam.imag[lam.imag > 1.0])
        mine = modes(model, w).frequency_hz[:8] * 2 * np.pi
        # ROSS's axial/torsion modes interleave (its tapered bar uses the end-average area; ours integrates
        # A(z)): match each lateral mode to the nearest ROSS frequency
        nearest = wd[np.argmin(np.abs(wd[None, :] - mine[:, None]), axis=1)]
        assert_allclose(mine, nearest, rtol=1e-6)


def _toml(tmp_path, section, name="t.toml"):
    p = tmp_path / name
    p.write_text('kind = "fe"\n[[materials]]\nname = "s"\nyoungs_modulus = 211e9\ndensity = 7810\n'
                 f'shear_modulus = 81.2e9\n[[shaft]]\nlength = 0.4\nmaterial = "s"\n{section}\n')
    return p


def test_toml_taper_is_split_linearly_over_its_elements(tmp_path):
    d = load_rotor(_toml(tmp_path, "outer_diameter = [0.08, 0.04]\ninner_diameter = [0.0, 0.02]\nn_elements = 4"))
    sh = d.shaft
    assert_allclose(sh.outer_d, [0.08, 0.07, 0.06, 0.05], rtol=1e-14)
    assert_allclose(sh.outer_d_right, [0.07, 0.06, 0.05, 0.04], rtol=1e-14)
    assert_allclose(sh.inner_d, [0.0, 0.005, 0.01, 0.015], atol=1e-16)
    assert_allclose(sh.inner_d_right, [0.005, 0.01, 0.015, 0.02], atol=1e-16)
    # the file's model is the directly assembled tapered shaft (mass: frustum volume, closed form)
    M = d.model().M
    x = M[0::4, 0::4].sum()  # total translational mass seen by a rigid x translation
    vol = np.pi * 0.4 / 12 * ((0.08**2 + 0.08 * 0.04 + 0.04**2) - (0.0 + 0.0 + 0.02**2))
    assert x == pytest.approx(7810 * vol, rel=1e-12)
    uniform = load_rotor(_toml(tmp_path, "outer_diameter = 0.08\nn_elements = 4", "u.toml"))
    assert uniform.shaft.outer_d_right is None  # untapered files keep the uniform element untouched


@pytest.mark.parametrize(
    "section, field, message",
    [
        ("outer_diameter = [0.08, -0.04]", "shaft[0].outer_diameter[1]", "must be > 0"),
        ("outer_diameter = [0.08, 0.04]\ninner_diameter = [0.0, -0.01]", "shaft[0].inner_diameter[1]",
         "must be >= 0"),
        ("outer_diameter = [0.08, 0.04]\ninner_diameter = [0.02, 0.04]", "shaft[0].inner_diameter",
         "right end"),
        ("outer_diameter = [0.03, 0.08]\ninner_diameter = 0.03", "shaft[0].inner_diameter", "left end"),
        ("outer_diameter = [0.08, 0.04, 0.02]", "shaft[0].outer_diameter", "two numbers"),
        ("outer_diameter = [0.08, 0.04]\nstiffness_diameter = 0.05", "shaft[0].stiffness_diameter",
         "tapered"),
        ('outer_diameter = [0.08, "a"]', "shaft[0].outer_diameter[1]", "must be a number"),
    ],
)
def test_bad_taper_is_refused_with_file_and_field(tmp_path, section, field, message):
    p = _toml(tmp_path, section)
    with pytest.raises(DefinitionError) as exc:
        load_rotor(p)
    assert exc.value.field == field and message in exc.value.message and str(p) in str(exc.value)

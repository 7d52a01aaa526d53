"""Peer comparison with ROSS 2.3 on identical rotors: natural frequencies within 0.5 %.

ROSS is built in the test from the same numbers (Timoshenko elements with shear, rotary inertia and
gyroscopics; Cowper shear coefficient in both).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from fmus.rotor.assembly import ShaftElements, assemble
from fmus.rotor.elements import Disk, bearing
from fmus.rotor.modal import modes

rs = pytest.importorskip("ross")

E, G, RHO = 211e9, 81.2e9, 7810.0


def build_both(lengths, diameters, disks, bearings):
    """disks: (node, od, width, id); bearings: (node, k, c). Returns (ours, ross)."""
    steel = rs.Material(name="peer_steel", rho=RHO, E=E, G_s=G)
    n = len(lengths)
    nu = E / (2 * G) - 1
    sh = ShaftElements(
        np.array(lengths),
        np.array(diameters),
        np.zeros(n),
        np.full(n, E),
        np.full(n, G),
        np.full(n, RHO),
        np.full(n, nu),
        np.array(diameters),
    )
    ours = assemble(
        sh,
        disks=[
            Disk.from_geometry(nd, outer_d=od, inner_d=i_d, thickness=w, density=RHO)
            for nd, od, w, i_d in disks
        ],
        connections=[bearing(nd, kxx=k, kyy=k, cxx=c, cyy=c) for nd, k, c in bearings],
    )
    ross_rotor = rs.Rotor(
        [
            rs.ShaftElement(
                L=L, idl=0.0, odl=d, material=steel, shear_effects=True, rotary_inertia=True, gyroscopic=True
            )
            for L, d in zip(lengths, diameters, strict=True)
        ],
        [
            rs.DiskElement.from_geometry(n=nd, material=steel, width=w, i_d=i_d, o_d=od)
            for nd, od, w, i_d in disks
        ],
        [rs.BearingElement(n=nd, kxx=k, cxx=c) for nd, k, c in bearings],
    )
    return ours, ross_rotor


@pytest.mark.parametrize("speed_rpm", [0.0, 3000.0])
def test_overhung_disk_rotor_matches_ross(speed_rpm):
    ours, ross_rotor = build_both(
        [0.25] * 6, [0.05] * 6, [(6, 0.35, 0.07, 0.05)], [(0, 1e7, 0.0), (4, 1e7, 0.0)]
    )
    w = speed_rpm * np.pi / 30
    mine = modes(ours, w).frequency_hz[:6]
    theirs = np.sort(ross_rotor.run_modal(speed=w, num_modes=24).wd / (2 * np.pi))
    theirs = theirs[theirs > 1.0][:6]  # drop ROSS's axial/torsion rigid-body zeros
    assert_allclose(mine, theirs, rtol=5e-3)


def test_stepped_two_disk_rotor_with_damped_bearings_matches_ross():
    lengths = [0.1, 0.1, 0.15, 0.15, 0.15, 0.15, 0.1, 0.1]
    diameters = [0.04, 0.05, 0.05, 0.06, 0.06, 0.05, 0.05, 0.04]
    ours, ross_rotor = build_both(
        lengths, diameters, [(2, 0.25, 0.04, 0.05), (6, 0.3, 0.05, 0.05)], [(0, 5e7, 500.0), (8, 5e7, 500.0)]
    )
    w = 4000 * np.pi / 30
    res = modes(ours, w)
    theirs = ross_rotor.run_modal(speed=w, num_modes=24)
    wd = np.sort(theirs.wd[theirs.wd > 2 * np.pi]) / (2 * np.pi)
    # ROSS has 6 DOF per node: its axial/torsion modes interleave; match each lateral mode to its nearest
    nearest = wd[np.argmin(np.abs(wd[None, :] - res.frequency_hz[:6, None]), axis=1)]
    assert_allclose(res.frequency_hz[:6], nearest, rtol=5e-3)
    assert_allclose(res.frequency_hz[:4], wd[:4], rtol=5e-3)

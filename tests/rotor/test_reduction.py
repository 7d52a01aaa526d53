"""Reduced linear models reproduce the full FE receptance at low frequency; station names."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor.assembly import assemble
from fmus.rotor.elements import Disk, bearing
from fmus.rotor.frf import receptance
from fmus.rotor.modal import modes
from fmus.rotor.reduction import guyan_reduction, modal_reduction


def rotor(shaft_builder):
    sh = shaft_builder(16, 0.8, 0.03)
    return assemble(
        sh,
        disks=[Disk.from_geometry(8, outer_d=0.2, inner_d=0.03, thickness=0.03, density=7800.0)],
        connections=[
            bearing(2, kxx=1e6, kyy=1e6, cxx=100.0, cyy=100.0),
            bearing(14, kxx=1e6, kyy=1e6, cxx=100.0, cyy=100.0),
        ],
        stations={"B1": 2, "disk": 8, "B2": 14},
    )


def test_modal_reduction_matches_full_receptance_below_first_mode(shaft_builder):
    m = rotor(shaft_builder)
    lin = modal_reduction(m, ["B1", "B2"], ["B1", "disk", "B2"], n_modes=16)
    assert lin.inputs == ("B1.Fx", "B1.Fy", "B2.Fx", "B2.Fy", "base.ax", "base.ay", "base.alphax", "base.alphay")
    assert "disk.vy" in lin.outputs
    f1 = modes(m).frequency_hz[0]
    f = np.linspace(0.1, 0.8, 5) * f1
    full = receptance(m, f, inputs=["B1.Fx", "B2.Fy"], outputs=["disk.x", "disk.y"]).H
    red = receptance(lin, f, inputs=["B1.Fx", "B2.Fy"], outputs=["disk.x", "disk.y"]).H
    assert_allclose(red, full, rtol=2e-2, atol=1e-3 * np.abs(full).max())


def test_reduced_models_keep_first_eigenvalues_at_speed(shaft_builder):
    m = rotor(shaft_builder)
    w = 3000 * np.pi / 30
    ref = modes(m, w).eigenvalues[:4]
    lin = modal_reduction(m, ["B1"], ["disk"], n_modes=20)
    assert_allclose(modes(lin, w).eigenvalues[:4], ref, rtol=1e-3)
    g = guyan_reduction(m, ["B1", "B2"], ["disk"])
    assert_allclose(modes(g, w).frequency_hz[:2], modes(m, w).frequency_hz[:2], rtol=2e-2)

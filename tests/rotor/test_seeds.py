"""Seed FE builds: what is defensible to assert, with the tolerance justified per case.

The full side-by-side numbers are in ``rotorcosim reproduce`` (docs/VALIDATION.md); these tests guard the
parts that do not depend on lost figures.
"""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor import campbell, load_linear_model, modes

EX = Path(__file__).resolve().parents[2] / "examples"
RPM = np.pi / 30


def test_onboard_rotor_axial_and_first_torsion_modes_match_briend_table4():
    """Axial (4.22 Hz, 4.93 %) and first torsion (10.40 Hz, 1.16 %) modes depend only on the coupling
    (Table 2), shaft and disks, not on the lost node figure: 1 % on frequency, 2 % relative on damping."""
    res = modes(EX / "onboard_rotor" / "rotor.toml", 1700 * RPM)
    kind = np.array(res.kind)
    axial = kind == "axial"
    torsion = kind == "torsion"
    assert_allclose(res.frequency_hz[axial][0], 4.22, rtol=1e-2)
    assert_allclose(res.frequency_hz[torsion][0], 10.40, rtol=1e-2)
    assert_allclose(res.damping_ratio[axial][0], 0.0493, rtol=2e-2)
    assert_allclose(res.damping_ratio[torsion][0], 0.0116, rtol=2e-2)
    assert set(np.array(res.whirl)[~(axial | torsion)][:4]) == {"forward", "backward"}


def test_ship_rotor_first_critical_speed_near_950_rpm():
    """Soni et al. read ~950 rpm off a Campbell figure; with the assumed bearing span the model gives
    892 rpm. 10 % brackets the figure-reading and the bearing-position assumption."""
    res = campbell(EX / "ship_rotor" / "rotor.toml", np.linspace(0, 3000, 61) * RPM)
    assert_allclose(res.critical_speeds_rpm[0], 950.0, rtol=0.1)


def test_hmbtr_fe_reduction_gives_named_linear_model():
    lin = load_linear_model(EX / "hmbtr" / "rotor_fe.toml")
    assert lin.inputs == ("AMB_DE.Fx", "AMB_DE.Fy", "AMB_NDE.Fx", "AMB_NDE.Fy", "base.ax", "base.ay", "base.alphax",
                          "base.alphay")
    assert "sensor_NDE.vy" in lin.outputs
    assert lin.n_states == 24

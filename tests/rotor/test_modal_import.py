"""HMBTR Appendix B modal model (seed 002) against its own Table 6, and the SI conversion."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor import load_linear_model, modes, receptance

ROTOR = Path(__file__).resolve().parents[2] / "examples" / "hmbtr" / "rotor.toml"
LBF, INCH = 4.4482216152605, 0.0254


def test_appendix_b_reproduces_table6_eigenvalues():
    """Table 6: -7.0 +/- 703.0i, -15.4 +/- 1537.4i, -30.0 +/- 3002.5i rad/s (112, 245, 478 Hz).

    Tolerance 1 %: the thesis prints the modal stiffnesses rounded to two digits (4.9e5, 2.4e6, 9.0e6), so
    sqrt(2.4e6) = 1549.2 differs from Table 6's 1537.4 by 0.77 %; the model cannot do better.
    """
    res = modes(load_linear_model(ROTOR))
    assert res.n_rigid == 2
    assert_allclose(res.eigenvalues.imag, [703.0, 1537.4, 3002.5], rtol=1e-2)
    assert_allclose(res.eigenvalues.real, [-7.0, -15.4, -30.0], rtol=1e-2)
    assert_allclose(res.frequency_hz, [112.0, 245.0, 478.0], rtol=1e-2)


def test_appendix_b_names_and_si_static_compliance_of_rigid_translation():
    lin = load_linear_model(ROTOR)
    assert lin.inputs == ("AMB_DE.Fx", "AMB_NDE.Fx")
    assert lin.outputs[:4] == ("sensor_DE.x", "AMB_DE.x", "AMB_NDE.x", "sensor_NDE.x")
    assert lin.outputs[4:] == ("sensor_DE.vx", "AMB_DE.vx", "AMB_NDE.vx", "sensor_NDE.vx")
    # Far above the rigid modes and below the first bending mode the response to a force is the
    # rigid-body mass line: x = -F / (m w^2) in translation, m = 1 / 6.4^2 lbf s^2/in (the rotor mass).
    m_si = (1 / 6.4**2) * LBF / INCH  # kg
    f = 5.0
    H = receptance(lin, [f], inputs=["AMB_DE.Fx"], outputs=["AMB_DE.x"]).H[0, 0, 0]
    w = 2 * np.pi * f
    rigid = -(6.4 * 6.4 + 6.9 * 6.9) * INCH / LBF / w**2  # translation + tilt rigid modes
    flex = sum(c * c * INCH / LBF / (k - w**2) for c, k in ((3.3, 4.9e5), (5.4, 2.4e6), (9.0, 9.0e6)))
    assert_allclose(H.real, rigid + flex, rtol=1e-3)
    assert_allclose(m_si, 0.0244 * LBF / INCH, rtol=3e-3)
    assert_allclose(m_si / 0.45359237, 9.43, rtol=2e-3)  # lbm: the thesis' 9.3 lbm rotor


def test_truncation_keeps_first_modes():
    lin = load_linear_model(ROTOR, n_modes=3)
    assert lin.n_states == 6
    assert_allclose(modes(lin).eigenvalues.imag, [np.sqrt(4.9e5 - 7.05**2)], rtol=1e-12)


def test_station_distances_in_metadata_follow_the_rigid_tilt_mode():
    """The stated L distances are |phi_2| sqrt(J_t): their ratios must be those of C's tilt column."""
    meta = load_linear_model(ROTOR).metadata
    L = np.array([meta[k] for k in ("L_sens_DE_m", "L_AMB_DE_m", "L_AMB_NDE_m", "L_sens_NDE_m")])
    assert_allclose(L / L[1], np.array([7.9, 6.9, 1.4, 2.3]) / 6.9, rtol=1e-4)
    pos = meta["station_positions_from_cg_m"]
    assert pos["AMB_DE"] < 0 < pos["AMB_NDE"]

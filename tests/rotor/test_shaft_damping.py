"""Proportional (Rayleigh) damping of shaft sections, ``C_e = alpha M_e + beta K_e``: on a free-free shaft
(no other stiffness, so the damping is classical) every flexible mode has the closed-form damping ratio
``zeta_n = alpha / (2 w_n) + beta w_n / 2`` and damped frequency ``w_n sqrt(1 - zeta_n^2)``."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor import load_rotor, modes

ROTOR = """kind = "fe"
[[materials]]
name = "steel"
youngs_modulus = 2.1e11
poisson = 0.3
density = 7800.0
[[shaft]]
length = 0.6
outer_diameter = 0.04
material = "steel"
n_elements = 10
{extra}
[[shaft]]
length = 0.6
outer_diameter = 0.04
material = "steel"
n_elements = 10
{extra}
"""


def test_rayleigh_damping_of_a_free_free_shaft_matches_the_closed_form(tmp_path):
    alpha, beta = 3.0, 2e-5
    p0, p1 = tmp_path / "undamped.toml", tmp_path / "damped.toml"
    p0.write_text(ROTOR.format(extra=""))
    p1.write_text(ROTOR.format(extra=f"damping_alpha = {alpha}\ndamping_beta = {beta}"))
    wn = 2 * np.pi * modes(p0).frequency_hz[:8]  # undamped: classify keeps one per repeated root pair
    res = modes(load_rotor(p1))
    zeta = alpha / (2 * wn) + beta * wn / 2
    assert zeta.max() > 0.05  # the damping is not negligible for the test
    assert_allclose(res.damping_ratio[:8], zeta, rtol=1e-7)
    assert_allclose(2 * np.pi * res.frequency_hz[:8], wn * np.sqrt(1 - zeta**2), rtol=1e-7)
    # rigid-body modes are damped by alpha M alone: real eigenvalues -alpha, not modes
    assert_allclose(res.real_eigenvalues[np.abs(res.real_eigenvalues + alpha) < 1e-3 * alpha], -alpha, rtol=1e-6)


def test_damping_keys_are_validated(tmp_path, capsys):
    from orchestrator.cli import main

    p = tmp_path / "bad.toml"
    p.write_text(ROTOR.format(extra="damping_beta = -1e-5"))
    assert main(["modes", str(p)]) == 2
    assert "shaft[0].damping_beta: must be >= 0" in capsys.readouterr().err

"""Frame (base) translation of an FE rotor: the reduced model's base.ax/base.ay inputs."""

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor import load_linear_model

ROTOR = """
kind = "fe"
name = "stiff_shaft_on_springs"
[[materials]]
name = "steel"
youngs_modulus = 210e9
shear_modulus = 81e9
density = 7850.0
[[shaft]]
length = 0.5
outer_diameter = 0.05
material = "steel"
n_elements = 10
[[bearings]]
name = "B1"
node = 0
kxx = 1e4
kyy = 1e4
[[bearings]]
name = "B2"
node = 10
kxx = 1e4
kyy = 1e4
[stations]
B1 = 0
mid = 5
B2 = 10
[reduction]
inputs = ["mid"]
outputs = ["B1", "mid", "B2"]
n_modes = 12
"""


def _static(model, u):
    """Static outputs under constant inputs: 0 = A x + B u."""
    x = np.linalg.solve(model.A0, -model.B @ u)
    return model.C @ x


def test_steady_frame_acceleration_sags_a_rigid_rotor_by_m_a_over_k(tmp_path: Path):
    """Shaft 4000x stiffer than its springs: a frame accelerating at a in x moves the rotor by -m a / (2 k)
    relative to the frame, the same at both bearings (rigid bounce), and nothing in y."""
    path = tmp_path / "rotor.toml"
    path.write_text(ROTOR)
    model = load_linear_model(path)
    assert "base.ax" in model.inputs and "base.ay" in model.inputs
    mass = 7850.0 * np.pi / 4 * 0.05 ** 2 * 0.5
    u = np.zeros(len(model.inputs))
    u[model.input_index("base.ax")] = 9.81
    y = _static(model, u)
    for st in ("B1", "mid", "B2"):
        assert_allclose(y[model.output_index(f"{st}.x")], -mass * 9.81 / 2e4, rtol=2e-3)
        assert abs(y[model.output_index(f"{st}.y")]) < 1e-12


def test_frame_acceleration_equals_the_inertial_forces_it_stands_for(tmp_path: Path):
    """Harmonic frame acceleration = every node loaded by -m_i a: compare with a force at 'mid' scaled by
    the rotor mass in the rigid-body limit (low frequency), through the model's own FRF."""
    path = tmp_path / "rotor.toml"
    path.write_text(ROTOR)
    model = load_linear_model(path)
    mass = 7850.0 * np.pi / 4 * 0.05 ** 2 * 0.5
    w = 2 * np.pi * 2.0  # below the bounce mode (~8 Hz) and far below bending
    n = model.n_states
    H = model.C @ np.linalg.solve(1j * w * np.eye(n) - model.A0, model.B)
    by_base = H[model.output_index("mid.x"), model.input_index("base.ax")]
    by_force = H[model.output_index("mid.x"), model.input_index("mid.Fx")] * (-mass)
    assert_allclose(by_base, by_force, rtol=0.02)

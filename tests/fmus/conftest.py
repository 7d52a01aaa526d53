"""Build the FMUs once per test session (pythonfmu needs no compiler: ~1 s each)."""

import numpy as np
import pytest

from fmus.build import build_fmu
from fmus.rotor.linear import LinearRotorModel


def synthetic_rotor() -> LinearRotorModel:
    """Two stations, 2 masses on springs coupled by a shaft spring, gyroscopic-like skew A1 (per rad/s)."""
    m = np.array([2.0, 3.0])  # kg
    K = np.array([[3e5 + 1e5, -1e5], [-1e5, 2e5 + 1e5]])  # N/m
    Cd = 1e-4 * K  # N s/m, light stiffness-proportional damping
    n = 2
    A0 = np.block([[np.zeros((n, n)), np.eye(n)], [-K / m[:, None], -Cd / m[:, None]]])
    A1 = np.zeros((2 * n, 2 * n))
    A1[n:, n:] = [[0.0, 1e-3], [-1e-3, 0.0]]
    B = np.vstack([np.zeros((n, n)), np.diag(1 / m)])
    C = np.eye(2 * n)
    D = np.zeros((2 * n, n))
    return LinearRotorModel(
        A0=A0,
        A1=A1,
        B=B,
        C=C,
        D=D,
        inputs=("AMB_DE.Fx", "AMB_NDE.Fx"),
        outputs=("AMB_DE.x", "AMB_NDE.x", "AMB_DE.vx", "AMB_NDE.vx"),
        description="synthetic 2-mass test rotor",
    )


@pytest.fixture(scope="session")
def rotor_model():
    return synthetic_rotor()


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory, rotor_model):
    out = tmp_path_factory.mktemp("fmus")
    return {
        "amplifier": build_fmu("amplifier", out),
        "controller": build_fmu("controller", out),
        "rotor": build_fmu("rotor", out, rotor_definition=rotor_model, name="test_rotor"),
    }

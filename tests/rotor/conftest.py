"""Shared builders for the rotor tests (SI units)."""

import numpy as np
import pytest

from fmus.rotor.assembly import ShaftElements


def uniform_shaft(n, length, d, *, E=2.1e11, nu=0.3, rho=7800.0, inner=0.0):
    """``n`` equal elements of a uniform steel shaft of total ``length`` [m], diameter ``d`` [m]."""
    G = E / (2 * (1 + nu))
    f = np.full
    return ShaftElements(
        f(n, length / n), f(n, d), f(n, inner), f(n, E), f(n, G), f(n, rho), f(n, nu), f(n, d)
    )


@pytest.fixture
def shaft_builder():
    return uniform_shaft

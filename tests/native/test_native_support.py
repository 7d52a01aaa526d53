"""The native viscoelastic support (fmus/native/c/prony.c) against its pythonfmu twin."""

from __future__ import annotations

import numpy as np
import pytest
from twin import outputs_of, relative_error, run

TOL = 1e-12
INPUTS = ["x", "y", "tilt_x", "tilt_y", "vx", "vy", "tilt_rate_x", "tilt_rate_y"]
CASES = {
    "WLF": None,
    "Arrhenius + kinetic factor + other ring": {"shift_law": 1, "kinetic_factor": True, "height": 0.012,
                                                 "inner_diameter": 0.02, "activation_energy": 1.5e5},
    "3 terms": {"modulus_4": 0.0, "modulus_5": 0.0, "modulus_6": 0.0, "modulus_7": 0.0, "modulus_8": 0.0,
                "modulus_2": 2e6, "relaxation_time_2": 3e-4, "equilibrium_modulus": 1e6},
}


def _schedule(rng, n=400):
    """Random displacements/velocities; the temperature steps 300 K -> 320 K -> 345 K (beyond the fitted
    range: the warning path) during the run."""
    rows = []
    for k in range(n):
        row = {name: rng.normal() * (1e-5 if name in INPUTS[:2] else 1e-3) for name in INPUTS}
        row["temperature"] = 300.0 if k < n // 3 else 320.0 if k < 2 * n // 3 else 345.0
        rows.append(row)
    return rows


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("h", [1e-4, 5e-3])
def test_support_equals_its_pythonfmu_twin(native_support, twin_support, case, h):
    """Both branches of the Hermite weights (h/tau below and above 1) at two step sizes."""
    rng = np.random.default_rng(7)
    sched = _schedule(rng)
    outs = outputs_of(native_support)
    a = run(native_support, sched, outs, parameters=CASES[case], h=h)
    b = run(twin_support, sched, outs, parameters=CASES[case], h=h)
    assert np.abs(b).max() > 1.0
    assert relative_error(a, b) < TOL


def test_temperature_reaches_the_c_model(native_support):
    rng = np.random.default_rng(8)
    sched = _schedule(rng, n=60)
    outs = outputs_of(native_support)
    hot = [dict(r, temperature=330.0) for r in sched]
    assert relative_error(run(native_support, hot, outs), run(native_support, sched, outs)) > 1e-2

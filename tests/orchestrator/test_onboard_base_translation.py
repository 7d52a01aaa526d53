"""Briend et al. base-translation test in co-simulation (examples/onboard_rotor): against the monolithic
solution of the same linear model, and each spectral line against the model's steady-state FRF."""

import numpy as np
from numpy.testing import assert_allclose

from fmus.rotor import load_linear_model
from orchestrator.runners.onboard import onboard_base_translation

ME = 2.37e-3 * 0.057
W = 1700 * 2 * np.pi / 60


def _steady(model, inputs: dict, w):
    """Complex steady-state outputs of ``model`` for complex input amplitudes ``inputs`` at ``w`` [rad/s]."""
    H = model.C @ np.linalg.solve(1j * w * np.eye(model.n_states) - model.A(W), model.B)
    u = np.zeros(len(model.inputs), complex)
    for name, value in inputs.items():
        u[model.input_index(name)] = value
    return H @ u


def test_cosimulation_equals_monolithic_and_lines_match_steady_state(built_examples):
    example = built_examples / "onboard_rotor"
    r = onboard_base_translation(example, stop_time=5.0, settle_s=3.0)  # modes near 1X settle slowly
    assert r["cosim_vs_monolithic"] < 1e-9
    model = load_linear_model(example / "rotor.toml")
    # 1X: the rotating unbalance force (Fy lags Fx by 90 deg).
    y1 = _steady(model, {"disk2.Fx": ME * W ** 2, "disk2.Fy": -1j * ME * W ** 2}, W)
    assert_allclose(r["lines_um"]["probe15_x"]["1X"], abs(y1[model.output_index("probe15.x")]) * 1e6, rtol=0.02)
    # 1.5X and 2X: frame accelerations -w^2 X0 along x and -w^2 Z0 along y.
    wx, wy = 2 * np.pi * 42.5, 2 * np.pi * 56.7
    yx = _steady(model, {"base.ax": wx ** 2 * 15e-6}, wx)
    yy = _steady(model, {"base.ay": wy ** 2 * 15e-6}, wy)
    assert_allclose(r["lines_um"]["probe15_x"]["1_5X"], abs(yx[model.output_index("probe15.x")]) * 1e6, rtol=0.02)
    assert_allclose(r["lines_um"]["probe19_y"]["2X"], abs(yy[model.output_index("probe19.y")]) * 1e6, rtol=0.02)
    assert r["lines_um"]["probe15_x"]["1_5X"] > 1.0 and r["lines_um"]["probe19_y"]["2X"] > 1.0

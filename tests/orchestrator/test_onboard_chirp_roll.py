"""Briend et al. Section 3.4 chirp roll in co-simulation (examples/onboard_rotor) against the monolithic
solution of the same linear time-varying model (scipy Radau, continuous roll)."""

import numpy as np

from fmus.rotor import load_linear_model
from orchestrator.analysis.base_excitation import ChirpRoll
from orchestrator.runners.onboard import onboard_chirp_roll


def test_chirp_rates_are_the_derivatives_of_the_roll_angle():
    chirp = ChirpRoll(speed=0.0)
    t = np.linspace(1.0, 15.0, 200001)
    angle, rate, accel = chirp.motion(t)
    # tolerances: the central differences' own error (w dt)^2/6 = 3e-5
    assert np.abs(np.gradient(angle, t) - rate)[5:-5].max() < 1e-4 * np.abs(rate).max()
    assert np.abs(np.gradient(rate, t) - accel)[5:-5].max() < 1e-3 * np.abs(accel).max()
    assert abs(np.abs(accel).max() - np.radians(1200.0)) < 0.1 * np.radians(1200.0)  # about A0 throughout


def test_chirp_roll_twist_cosimulation_matches_monolithic_near_the_second_torsion_mode(built_examples):
    example = built_examples / "onboard_rotor"
    r = onboard_chirp_roll(example, start_s=13.6, stop_s=14.8)
    assert r["cosim_vs_monolithic"] < 3e-3  # midpoint-held inputs at 4096 Hz; measured 9e-4 on 12-15.5 s
    model = load_linear_model(example / "rotor.toml")
    lam = np.linalg.eigvals(model.A(1700 * np.pi / 30))
    torsion2 = 96.26  # the model's second torsion mode [Hz] (seed 92.5), checked here:
    assert np.min(np.abs(np.abs(lam.imag) / (2 * np.pi) - torsion2)) < 0.05
    assert abs(r["peak_frequency_hz"] - torsion2) < 6.0  # the sweep passes the mode; its peak lags slightly
    assert r["peak_twist_mrad"] > 0.01

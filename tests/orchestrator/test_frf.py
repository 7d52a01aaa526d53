"""FRF helpers: harmonic correlation, H1, discrete FRF evaluation and the closed-loop algebra."""

from __future__ import annotations

import control
import numpy as np
import pytest
from _exp_helpers import (
    H,
    closed_loop,
    closed_loop_multisine,
    closed_loop_simulator,
    controller,
    db_deg_errors,
    frf,
    plant,
    split_y_u,
)
from scipy import signal

from orchestrator.experiments import parse_experiment, run_experiment
from orchestrator.frf import (
    FrfEstimate,
    closed_loop_from_plant,
    discrete_frf,
    h1_estimate,
    harmonic_fit,
    input_sensitivity_from_closed_loop,
    magnitude_db,
    output_sensitivity_from_closed_loop,
    peak_magnitude,
    phase_deg,
    plant_from_closed_loop,
)


def test_harmonic_fit_is_exact_on_a_window_that_is_not_whole_periods():
    f, h, start = 37.3, 1e-4, 1234
    k = start + np.arange(5000)  # 18.65 periods
    X = 0.7 * np.exp(1j * 0.9)
    x = np.real(X * np.exp(2j * np.pi * f * h * k)) + 0.25
    amp, frac = harmonic_fit(x, f, h, start_index=start)
    assert amp == pytest.approx(X, rel=1e-12)
    assert frac == pytest.approx(1.0, abs=1e-12)


def test_harmonic_fit_share_drops_with_noise_and_columns_are_fitted_independently():
    rng = np.random.default_rng(1)
    f, h = 50.0, 1e-3
    k = np.arange(2000)
    clean = np.cos(2 * np.pi * f * h * k)
    # Signal power 0.5, noise power 0.5 -> share 0.5.
    x = np.column_stack([clean, clean + rng.normal(0, np.sqrt(0.5), k.size)])
    amp, frac = harmonic_fit(x, f, h)
    assert amp[0] == pytest.approx(1.0, abs=1e-12) and frac[0] == pytest.approx(1.0, abs=1e-12)
    # 2000 samples: amplitude error ~ sqrt(2 * 0.5 / 2000) = 0.022 rms.
    assert amp[1] == pytest.approx(1.0, abs=0.07) and frac[1] == pytest.approx(0.5, abs=0.05)


def test_h1_of_an_fir_filter_matches_freqz():
    rng = np.random.default_rng(2)
    b = np.array([0.5, -0.3, 0.2, 0.1])
    u = rng.normal(size=2**15)
    y = signal.lfilter(b, [1.0], u)
    f, Hest, coh = h1_estimate(u, y, fs=1000.0, nperseg=512)
    _, Href = signal.freqz(b, worN=f, fs=1000.0)
    np.testing.assert_allclose(Hest, Href, atol=2e-3)
    assert coh.min() > 0.99


def test_h1_with_a_two_dimensional_output_returns_one_column_per_output():
    rng = np.random.default_rng(3)
    u = rng.normal(size=4096)
    Y = np.column_stack([2.0 * u, -u])
    _, Hest, coh = h1_estimate(u, Y, fs=100.0, nperseg=256)
    np.testing.assert_allclose(Hest, np.broadcast_to([2.0, -1.0], Hest.shape), atol=1e-12)
    np.testing.assert_allclose(coh, 1.0, atol=1e-12)


def test_discrete_frf_of_matrices_equals_python_control():
    G = plant()
    f = np.geomspace(1.0, 3000.0, 50)
    mats = tuple(np.asarray(m) for m in (G.A, G.B, G.C, G.D))
    np.testing.assert_allclose(discrete_frf(mats, f, H), frf(G, f), rtol=1e-9)
    np.testing.assert_allclose(discrete_frf(G, f, H), frf(G, f), rtol=1e-12)


def test_one_sample_delay_is_minus_w_h_in_phase():
    delay = control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], H)
    f = np.array([10.0, 100.0, 1000.0])
    np.testing.assert_allclose(discrete_frf(delay, f, H)[:, 0, 0], np.exp(-2j * np.pi * f * H), rtol=1e-12)


@pytest.fixture
def random_loop():
    rng = np.random.default_rng(4)
    n_f, n_out, n_in = 7, 3, 2
    G = rng.normal(size=(n_f, n_out, n_in)) + 1j * rng.normal(size=(n_f, n_out, n_in))
    K = rng.normal(size=(n_f, n_in, n_out)) + 1j * rng.normal(size=(n_f, n_in, n_out))
    return G, K


def test_closed_loop_algebra_identities(random_loop):
    G, K = random_loop
    T = closed_loop_from_plant(G, K)
    # T = G (I + K G)^-1, the push-through form, computed independently.
    np.testing.assert_allclose(T, G @ np.linalg.inv(np.eye(2) + K @ G), rtol=1e-10)
    np.testing.assert_allclose(plant_from_closed_loop(T, K), G, rtol=1e-10)
    np.testing.assert_allclose(
        input_sensitivity_from_closed_loop(T, K), np.linalg.inv(np.eye(2) + K @ G), rtol=1e-10
    )
    np.testing.assert_allclose(
        output_sensitivity_from_closed_loop(T, K), np.linalg.inv(np.eye(3) + G @ K), rtol=1e-10
    )


def test_loop_shape_mismatch_is_refused(random_loop):
    G, K = random_loop
    with pytest.raises(ValueError, match=r"K \(n_f, n_in, n_out\)"):
        plant_from_closed_loop(G, G)


def test_plant_recovered_from_closed_loop_multisine_matches_open_loop_model():
    est = closed_loop_multisine()
    T_ye, _ = split_y_u(est)
    K = frf(controller(), est.frequency_hz)
    G_est = plant_from_closed_loop(T_ye, K)
    e_db, e_deg = db_deg_errors(G_est, frf(plant(), est.frequency_hz))
    assert np.abs(e_db).max() < 0.5 and np.abs(e_deg).max() < 3.0


def test_plant_recovered_from_closed_loop_stepped_sine_matches_open_loop_model():
    text = f"""
[experiment]
kind = "stepped_sine"
inputs = ["e1", "e2"]
outputs = ["y1", "y2"]
amplitude = 0.1
step_size = {H!r}
[stepped_sine]
frequencies_hz = {{ start = 5.0, stop = 1000.0, points = 12 }}
settle_cycles = 10
settle_s = 0.15
measure_cycles = 5
"""
    est = run_experiment(parse_experiment(text), closed_loop_simulator(), scheduler="serial", progress=False)
    assert est.coherence.min() > 0.95
    G_est = plant_from_closed_loop(est.H, frf(controller(), est.frequency_hz))
    e_db, e_deg = db_deg_errors(G_est, frf(plant(), est.frequency_hz))
    assert np.abs(e_db).max() < 0.5 and np.abs(e_deg).max() < 3.0
    # The closed loop itself, against python-control's feedback():
    e_db, e_deg = db_deg_errors(est.H, frf(closed_loop(), est.frequency_hz))
    assert np.abs(e_db).max() < 0.5 and np.abs(e_deg).max() < 3.0


def test_magnitude_phase_and_peak_helpers():
    Hs = np.array([1.0, 10j, -100.0, -1000j])
    np.testing.assert_allclose(magnitude_db(Hs), [0.0, 20.0, 40.0, 60.0])
    np.testing.assert_allclose(phase_deg(Hs), [0.0, 90.0, 180.0, 270.0])
    np.testing.assert_allclose(phase_deg(Hs, unwrap=False), [0.0, 90.0, 180.0, -90.0])
    peak, at = peak_magnitude([1.0, 2.0, 3.0, 4.0], np.column_stack([Hs, Hs[::-1]]))
    np.testing.assert_allclose(peak, [1000.0, 1000.0])
    np.testing.assert_allclose(at, [4.0, 1.0])


def test_frf_estimate_checks_shapes_and_is_read_only():
    est = FrfEstimate([1.0, 2.0], np.ones((2, 1, 1)), np.ones((2, 1, 1)), ["u"], ["y"])
    with pytest.raises(ValueError, match="read-only"):
        est.H[0, 0, 0] = 2.0
    with pytest.raises(ValueError, match=r"must both be \(2, 2, 1\)"):
        FrfEstimate([1.0, 2.0], np.ones((2, 1, 1)), np.ones((2, 1, 1)), ["u"], ["y1", "y2"])
    h, c = est.channel("y", "u")
    np.testing.assert_allclose(h, [1.0, 1.0])


def test_model_frf_and_comparison_flag_a_wrong_delay():
    from orchestrator.frf import compare_frf, model_frf

    est = closed_loop_multisine()
    f = est.frequency_hz
    # Reference for the y rows only, listed in another order: pairs are matched by names.
    T = closed_loop()
    swapped = model_frf(T[::-1, :], f, inputs=["e1", "e2"], outputs=["y2", "y1"])
    y_only = FrfEstimate(f, est.H[:, :2], est.coherence[:, :2], ["e1", "e2"], ["y1", "y2"])
    good = compare_frf(y_only, swapped)
    assert good.within(db=0.5, deg=3.0) and good.coherent_share == 1.0
    assert good.max_error_db < 1e-3
    # One extra sample of delay is 0.9 deg per 10 Hz at 8 kHz: 45 deg at 1 kHz -> flagged.
    late = model_frf(
        T * control.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], H), f, inputs=["e1", "e2"], outputs=["y1", "y2"]
    )
    bad = compare_frf(y_only, late)
    assert not bad.within() and bad.max_error_deg == pytest.approx(45.0, abs=0.5)
    with pytest.raises(ValueError, match="lacks a measured connector"):
        compare_frf(est, swapped)


def test_comparison_counts_points_without_coherence():
    from orchestrator.frf import compare_frf

    f = np.array([1.0, 2.0, 3.0])
    H1 = np.ones((3, 1, 1), complex)
    meas = FrfEstimate(f, 1.1 * H1, np.array([np.nan, 0.5, 0.99])[:, None, None], ["u"], ["y"])
    cmp = compare_frf(meas, FrfEstimate(f, H1, np.ones((3, 1, 1)), ["u"], ["y"]))
    np.testing.assert_array_equal(cmp.mask[:, 0, 0], [True, False, True])
    assert cmp.max_error_db == pytest.approx(20 * np.log10(1.1))
    assert cmp.within(db=0.9) and not cmp.within(db=0.8)

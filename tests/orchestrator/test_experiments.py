"""Experiments against known discrete linear systems: every FRF is compared with the analytic FRF of the
discrete system (ZOH plant, one-sample delay, Tustin PD controller) at z = exp(j w h).

Tolerances: 0.5 dB and 3 deg wherever coherence > 0.95 (the acceptance criterion of the identification);
noise-free steady-state estimates are in fact exact to ~1e-3 dB, so the tolerance is loose on purpose and
the test still fails for any sign, delay, phase-reference or bin error (each is >> 3 deg somewhere).
"""

from __future__ import annotations

import numpy as np
import pytest
from _exp_helpers import (
    DivergesAbove,
    Drifting,
    H,
    closed_loop,
    closed_loop_simulator,
    db_deg_errors,
    frf,
    open_loop_simulator,
    plant,
)

from orchestrator.errors import ExperimentError
from orchestrator.experiments import (
    ExperimentIncomplete,
    analyse,
    frequencies_hz,
    parse_experiment,
    plan,
    run_experiment,
    signals,
)
from orchestrator.experiments.runup import speed_profile

HEAD = f"""
[experiment]
kind = "{{kind}}"
inputs = ["e1", "e2"]
outputs = ["y1", "y2"]
amplitude = 0.1
step_size = {H!r}
units = "m/V"
"""

STEPPED = (
    HEAD.format(kind="stepped_sine")
    + """
[stepped_sine]
frequencies_hz = { start = 5.0, stop = 1000.0, points = 30, spacing = "log" }
settle_cycles = 10
settle_s = 0.15
measure_cycles = 5
"""
)

MULTISINE = (
    HEAD.format(kind="multisine")
    + """
[multisine]
f_min_hz = 5.0
f_max_hz = 1000.0
frequency_resolution_hz = 5.0
settle_periods = 1
periods = 4
"""
)


def assert_matches(est, ref, *, db=0.5, deg=3.0, min_share=0.8):
    """|error| < db and deg wherever coherence > 0.95, and that mask covers at least ``min_share``."""
    mask = est.coherence > 0.95
    assert mask.mean() >= min_share, f"only {mask.mean():.0%} of the points are coherent"
    e_db, e_deg = db_deg_errors(est.H, ref)
    assert np.abs(e_db[mask]).max() < db
    assert np.abs(e_deg[mask]).max() < deg


@pytest.fixture(scope="module")
def stepped():
    return run_experiment(
        parse_experiment(STEPPED), closed_loop_simulator(), scheduler="serial", progress=False
    )


def test_stepped_sine_closed_loop_matches_analytic_frf(stepped):
    assert stepped.complete and stepped.H.shape == (30, 2, 2)
    assert stepped.frequency_hz[0] == pytest.approx(5.0) and stepped.frequency_hz[-1] == pytest.approx(1000.0)
    assert_matches(stepped, frf(closed_loop(), stepped.frequency_hz), min_share=1.0)


def assert_within_random_error(est, ref, n_averages):
    """Noisy data: relative errors consistent with the H1 random error of Bendat & Piersol,
    ``eps = sqrt((1 - g2) / (2 n g2))``: none beyond 10 eps, at most 2 % beyond 4 eps (Gaussian: 0.006 %;
    the margin covers the upward bias and scatter of the coherence estimated from few averages)."""
    g2 = np.clip(est.coherence, 1e-12, 1 - 1e-15)
    eps = np.sqrt((1 - g2) / (2 * n_averages * g2))
    rel = np.abs(est.H / ref - 1)
    assert np.all(rel < 10 * eps)
    assert np.mean(rel > 4 * eps) <= 0.02


def test_multisine_closed_loop_matches_analytic_frf():
    est = run_experiment(
        parse_experiment(MULTISINE), closed_loop_simulator(), scheduler="serial", progress=False
    )
    assert est.frequency_hz.size == 200
    np.testing.assert_allclose(est.frequency_hz, 5.0 * np.arange(1, 201), rtol=1e-12)
    assert_matches(est, frf(closed_loop(), est.frequency_hz), min_share=1.0)


def test_multisine_with_noise_has_errors_explained_by_its_coherence():
    exp = parse_experiment(MULTISINE.replace("periods = 4", "periods = 8"))
    est = run_experiment(exp, closed_loop_simulator(noise=2e-4, seed=7), scheduler="serial", progress=False)
    ref = frf(closed_loop(), est.frequency_hz)
    # The noise is seen: the weakest (cross-coupling, high-frequency) lines lose coherence ...
    assert est.coherence.min() < 0.9 and np.mean(est.coherence > 0.95) > 0.8
    # ... and the errors are what that coherence predicts.
    assert_within_random_error(est, ref, n_averages=8)


def test_periodic_chirp_matches_analytic_frf():
    text = (
        HEAD.format(kind="chirp")
        + """
[chirp]
f_start_hz = 5.0
f_stop_hz = 1000.0
sweep_s = 0.5
method = "logarithmic"
settle_periods = 1
periods = 2
"""
    )
    est = run_experiment(parse_experiment(text), closed_loop_simulator(), scheduler="serial", progress=False)
    assert est.frequency_hz[0] == pytest.approx(6.0) and est.frequency_hz[-1] == pytest.approx(1000.0)
    assert_matches(est, frf(closed_loop(), est.frequency_hz), min_share=1.0)


def test_impact_h1_matches_open_loop_plant_where_coherent():
    text = f"""
[experiment]
kind = "impact"
inputs = ["f1", "f2"]
outputs = ["y1", "y2"]
amplitude = 1.0
step_size = {H!r}

[impact]
width_s = 5e-4
record_s = 1.0
hits = 4
f_max_hz = 1000.0
"""
    exp = parse_experiment(text)
    est = run_experiment(exp, open_loop_simulator(), scheduler="serial", progress=False)
    assert est.frequency_hz[-1] <= 1000.0 and est.frequency_hz[0] == pytest.approx(1.0)
    ref = frf(plant(), est.frequency_hz)
    assert_matches(est, ref, min_share=1.0)
    exp8 = parse_experiment(text.replace("hits = 4", "hits = 8"))
    noisy = run_experiment(exp8, open_loop_simulator(noise=2e-5, seed=3), scheduler="serial", progress=False)
    assert noisy.coherence.min() < 0.9
    assert_within_random_error(noisy, ref, n_averages=8)


def test_runup_tracks_1x_response_of_the_unbalance():
    text = f"""
[experiment]
kind = "runup"
outputs = ["y1", "y2"]
step_size = {H!r}

[runup]
speed_input = "speed"
speed_units = "rpm"
force_inputs = ["e1"]
unbalance_oz_in = 0.03
speed_start_hz = 20.0
speed_stop_hz = 200.0
ramp_s = 6.0
settle_s = 0.3
points = 37
"""
    exp = parse_experiment(text)
    resp = run_experiment(
        exp, closed_loop_simulator(extra_inputs=("speed",)), scheduler="serial", progress=False
    )
    me = 0.03 * 0.028349523125 * 0.0254
    assert resp.unbalance_kg_m == pytest.approx(me, rel=1e-12)
    np.testing.assert_allclose(resp.speed_hz, np.linspace(20, 200, 37))
    expected = frf(closed_loop(), resp.speed_hz)[:, :, 0] * me * (2 * np.pi * resp.speed_hz[:, None]) ** 2
    # A ramp of 30 Hz/s through the 121 Hz mode (zeta 0.11) lags the steady state by up to 2.7 % (it halves
    # with the ramp rate: a property of run-ups, not of the tracking); elsewhere the error is < 0.5 %.
    np.testing.assert_allclose(resp.amplitude_m, np.abs(expected), rtol=0.03)
    np.testing.assert_allclose(np.angle(resp.response / expected, deg=True), 0.0, atol=2.0)


def test_runup_signals_are_speed_and_rotating_unbalance_force():
    text = f"""
[experiment]
kind = "runup"
outputs = ["y1"]
step_size = {H!r}
[runup]
speed_input = "speed"
speed_units = "rpm"
force_inputs = ["fx", "fy"]
unbalance_kg_m = 1e-4
speed_start_hz = 10.0
speed_stop_hz = 20.0
ramp_s = 1.0
settle_s = 0.25
"""
    exp = parse_experiment(text)
    (sig,) = signals(exp)
    omega, theta = speed_profile(exp, H)
    assert sig["speed"].size == round(1.5 / H) + 1
    np.testing.assert_allclose(sig["speed"][[0, -1]], [600.0, 1200.0])
    np.testing.assert_allclose(np.hypot(sig["fx"], sig["fy"]), 1e-4 * omega**2, rtol=1e-12)
    # Forward whirl: fy lags fx by a quarter turn; the angle advances by Omega h per step.
    np.testing.assert_allclose(np.diff(theta), omega[:-1] * H, rtol=1e-9)
    np.testing.assert_allclose(np.arctan2(sig["fy"], sig["fx"]), np.angle(np.exp(1j * theta)), atol=1e-9)


def test_multisine_has_schroeder_phases_rms_and_only_the_excited_lines():
    exp = parse_experiment(MULTISINE)
    u = signals(exp)[0]["e1"]
    N = round(1 / (5.0 * H))
    period = u[:N]
    np.testing.assert_allclose(u[N : 2 * N], period)
    assert np.sqrt(np.mean(period**2)) == pytest.approx(0.1, rel=1e-12)
    spectrum = np.abs(np.fft.rfft(period))
    lines = np.arange(1, 201)
    assert np.all(np.delete(spectrum, lines) < 1e-9 * spectrum.max())
    np.testing.assert_allclose(spectrum[lines], spectrum[1], rtol=1e-9)
    assert np.abs(period).max() / 0.1 < 2.0  # Schroeder: crest factor well below that of zero phases


def test_stepped_sine_signals_and_offline_analysis_equal_the_run(stepped):
    exp = parse_experiment(STEPPED)
    sig = signals(exp)
    runs = plan(exp)
    assert len(sig) == len(runs) == 60
    assert all(s[r.input].shape == (r.n_steps + 1,) for s, r in zip(sig, runs, strict=True))
    sim = closed_loop_simulator()
    series = [
        sim(s, step_size=H, n_steps=r.n_steps, outputs=["y1", "y2"]) for s, r in zip(sig, runs, strict=True)
    ]
    offline = analyse(exp, series)
    np.testing.assert_allclose(offline.H, stepped.H, rtol=1e-12, atol=0)


def test_stepped_sine_through_dask_equals_serial():
    text = STEPPED.replace(
        '{ start = 5.0, stop = 1000.0, points = 30, spacing = "log" }', "[50.0, 120.0, 400.0]"
    )
    exp = parse_experiment(text)
    sim = closed_loop_simulator()
    serial = run_experiment(exp, sim, scheduler="serial", progress=False)
    parallel = run_experiment(exp, sim, n_workers=2, progress=False)
    np.testing.assert_allclose(parallel.H, serial.H, rtol=1e-12, atol=0)


def test_unstable_loop_is_reported_incomplete():
    text = STEPPED.replace('{ start = 5.0, stop = 1000.0, points = 30, spacing = "log" }', "[20.0, 200.0]")
    with pytest.raises(ExperimentIncomplete, match="not settled|not finite") as info:
        run_experiment(
            parse_experiment(text), closed_loop_simulator(gain=-3.0), scheduler="serial", progress=False
        )
    partial = info.value.partial
    assert not partial.complete and "4 of 4 runs failed" in partial.reason
    assert partial.frequency_hz.size == 0


def test_failing_points_are_dropped_and_the_rest_kept():
    sim = DivergesAbove(closed_loop_simulator(), limit_hz=300.0)
    with pytest.raises(ExperimentIncomplete, match="response not settled") as info:
        run_experiment(parse_experiment(STEPPED), sim, scheduler="serial", progress=False)
    partial = info.value.partial
    assert not partial.complete
    f_all = np.geomspace(5.0, 1000.0, 30)
    np.testing.assert_allclose(partial.frequency_hz, f_all[f_all < 300.0])
    assert_matches(partial, frf(closed_loop(), partial.frequency_hz), min_share=1.0)


def test_multisine_without_settling_is_refused_as_not_periodic():
    # The fixed rule: settle = "auto" would settle as many periods as the poles need.
    text = MULTISINE.replace("settle_periods = 1", 'settle_periods = 0\nsettle = "fixed"')
    with pytest.raises(ExperimentIncomplete, match="not periodic"):
        run_experiment(parse_experiment(text), closed_loop_simulator(), scheduler="serial", progress=False)


def test_impact_record_too_short_is_refused():
    text = f"""
[experiment]
kind = "impact"
inputs = ["f1"]
outputs = ["y1"]
amplitude = 1.0
step_size = {H!r}
[impact]
width_s = 5e-4
record_s = 0.05
hits = 2
"""
    with pytest.raises(ExperimentIncomplete, match="has not decayed"):
        run_experiment(parse_experiment(text), open_loop_simulator(), scheduler="serial", progress=False)


@pytest.mark.parametrize(
    ("extra", "kwargs", "limit"),
    [
        ("nyquist_hz = 500.0\n", {}, "500"),
        ("", {"nyquist_hz": 800.0}, "800"),
        ("", {"step_size": 1e-3}, "500"),
    ],
)
def test_excitation_at_or_above_nyquist_is_refused(extra, kwargs, limit):
    text = STEPPED.replace('units = "m/V"\n', 'units = "m/V"\n' + extra)
    with pytest.raises(ExperimentError, match=f"reaches the Nyquist frequency {limit} Hz"):
        run_experiment(
            parse_experiment(text), closed_loop_simulator(), scheduler="serial", progress=False, **kwargs
        )


def test_unknown_connector_is_refused_before_running():
    text = STEPPED.replace('inputs = ["e1", "e2"]', 'inputs = ["e1", "e3"]')
    with pytest.raises(ExperimentError, match="input connector 'e3' is not a system input"):
        run_experiment(parse_experiment(text), closed_loop_simulator(), scheduler="serial", progress=False)


def test_missing_step_size_is_refused():
    text = STEPPED.replace(f"step_size = {H!r}\n", "")
    with pytest.raises(ExperimentError, match="no step_size"):
        run_experiment(parse_experiment(text), closed_loop_simulator(), scheduler="serial", progress=False)


def test_analyse_refuses_wrong_number_of_series():
    with pytest.raises(ExperimentError, match="1 time series given, the experiment has 2 runs"):
        analyse(parse_experiment(MULTISINE), [{}])


def test_reported_frequencies_are_known_before_running(stepped):
    np.testing.assert_allclose(frequencies_hz(parse_experiment(STEPPED)), stepped.frequency_hz, rtol=0)
    est = run_experiment(
        parse_experiment(MULTISINE), closed_loop_simulator(), scheduler="serial", progress=False
    )
    np.testing.assert_allclose(frequencies_hz(parse_experiment(MULTISINE)), est.frequency_hz, rtol=0)


def test_stepped_sine_with_noise_is_not_mistaken_for_unsettled():
    """Strong noise at weak high-frequency points: no false 'not settled'; errors as coherence predicts."""
    text = STEPPED.replace(
        '{ start = 5.0, stop = 1000.0, points = 30, spacing = "log" }', "[30.0, 121.0, 600.0, 1000.0]"
    )
    est = run_experiment(
        parse_experiment(text), closed_loop_simulator(noise=5e-4, seed=11), scheduler="serial", progress=False
    )
    assert est.complete
    assert est.coherence.min() < 0.9  # the 1 kHz cross terms drown in the noise
    g2 = np.clip(est.coherence, 1e-12, 1 - 1e-15)
    # Least-squares amplitude error over w samples: rms |dH| / |H| = sqrt(2 (1 - g2) / (w g2)), w >= 40 here
    # (worst over 20 seeds: 4.7 times that).
    rel = np.abs(est.H / frf(closed_loop(), est.frequency_hz) - 1)
    w = np.round(5 / (est.frequency_hz * H))[:, None, None]
    assert np.all(rel < 6 * np.sqrt(2 * (1 - g2) / (w * g2)))


@pytest.mark.parametrize("text", [STEPPED, MULTISINE], ids=["stepped_sine", "multisine"])
def test_a_drifting_level_is_refused(text):
    """A level running away linearly (integrator wind-up) is neither a harmonic nor a stationary residual."""
    text = text.replace('{ start = 5.0, stop = 1000.0, points = 30, spacing = "log" }', "[50.0, 400.0]")
    with pytest.raises(ExperimentIncomplete, match="response drifts"):
        run_experiment(
            parse_experiment(text),
            Drifting(closed_loop_simulator(), rate=0.5),
            scheduler="serial",
            progress=False,
        )


def test_a_constant_offset_is_not_a_drift_and_does_not_bias_the_frf():
    text = STEPPED.replace('{ start = 5.0, stop = 1000.0, points = 30, spacing = "log" }', "[50.0, 400.0]")
    sim = Drifting(closed_loop_simulator(), rate=0.0, offset=3.0)
    est = run_experiment(parse_experiment(text), sim, scheduler="serial", progress=False)
    assert_matches(est, frf(closed_loop(), est.frequency_hz), min_share=1.0)

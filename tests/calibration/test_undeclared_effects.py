"""Calibration on data nobody planned for (issue 12): a "rig" the calibration never sees.

The rig is examples/hmbtr with the tests' own signal-path FMU (fmu_sources/RigSignalPath.py: coupling matrix,
RC low-pass, lead network, transport delay, integrated its own way) spliced into its sensor path and its
actuator command path. Its FRFs come from its analytic loop, where that FMU (no provider) is identified by
co-simulating it alone, or from a co-simulated experiment; 1 % complex noise is added. ``rotorcosim
calibrate`` gets only the dataset directory and the nominal examples/hmbtr: the rig's FMU, its parameters
and where it sits never reach it.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from _rig import build_rig_fmu, make_rig, noisy_dataset, rig_frf

from orchestrator.cli import main

REL = 0.10  # "recovered within 10 %"


def _calibrate(system_dir, data, out, capsys):
    rc = main(["calibrate", str(system_dir), "--data", str(data), "--out", str(out), "--scheduler",
               "serial", "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    return json.loads(captured.out)


@pytest.fixture(scope="module")
def rig(built_examples, tmp_path_factory):
    out = tmp_path_factory.mktemp("rig")
    fmu = build_rig_fmu(out)
    return make_rig(built_examples / "hmbtr", out / "rig", fmu, paths=("sensor", "actuator"))


@pytest.fixture
def hmbtr(built_examples):
    return built_examples / "hmbtr"


def _rig_dataset(rig, truth, out, **kw):
    Hm, outputs = rig_frf(rig, truth)
    return noisy_dataset(Hm, outputs, out, **kw)


def _only(r, kind):
    found = [e for e in r["effects"] if e["type"] == kind]
    assert len(found) == 1, [(e["type"], e["target"]) for e in r["effects"]]
    return found[0]


def test_clean_rig_gives_no_effect_found_for_ten_noise_draws(rig, hmbtr, tmp_path, capsys):
    """Rig = nominal model (the rig FMU a pass-through), noise only: nothing invented, in every draw."""
    Hm, outputs = rig_frf(rig, {})
    verdicts = []
    for seed in range(10):
        data = noisy_dataset(Hm, outputs, tmp_path / f"data{seed}", seed=seed)
        r = _calibrate(hmbtr, data, tmp_path / f"cal{seed}", capsys)
        assert r["effects"] == [], (seed, [(e["type"], e["target"]) for e in r["effects"]])
        verdicts.append(r["verdict"])
        # The floor estimated from the scatter between lines is the 1 % noise (metric ~ RMS |ln R| = 0.01).
        assert r["noise_floor"]["error"] == pytest.approx(0.01, rel=0.25)
    assert all(v.startswith("no effect found") for v in verdicts), verdicts
    report = (tmp_path / "cal0" / "report.md").read_text()
    assert report.rstrip().splitlines()[-1].startswith("Error")  # the verdict section closes the report
    assert "## Verdict" in report and "no effect found" in report


def test_sensor_transport_delay_60_us_is_found_in_the_sensor_path(rig, hmbtr, tmp_path, capsys):
    """Closed-loop FRFs from the excitation (added to the command) to the sensor signal are the same for a
    delay in the sensor path and one in the command path (one delay around the loop and one between input
    and output either way): the calibration must find the delay, name the sensor path, and say it cannot
    tell the two apart rather than pick one silently."""
    data = _rig_dataset(rig, {"rig_sensor.delay_s": 60e-6}, tmp_path / "data")
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    assert len(r["effects"]) == 1, [(x["type"], x["target"]) for x in r["effects"]]  # no bandwidth + fudges
    e = r["effects"][0]
    options = [e] + e["alternatives"]
    sensor = [x for x in options if x["type"] == "sensor_delay" and "every channel" in x["target"]]
    assert sensor, [(x["type"], x["target"]) for x in options]
    assert sensor[0]["parameters"]["delay"] == pytest.approx(60e-6, rel=REL)
    assert e["parameters"]["delay"] == pytest.approx(60e-6, rel=REL)
    if e["type"] != "sensor_delay":
        assert "cannot tell them apart" in e["evidence"]
    assert r["verdict"].startswith("explained to the noise floor")
    assert r["error_after_reloaded"] == pytest.approx(r["error_after"], rel=1e-6)  # the written SSP


def test_sensor_low_pass_2_khz_is_found_as_a_sensor_lag(rig, hmbtr, tmp_path, capsys):
    data = _rig_dataset(rig, {"rig_sensor.cutoff_hz": 2000.0}, tmp_path / "data")
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    e = _only(r, "sensor_lag")
    assert e["parameters"]["time_constant"] == pytest.approx(1 / (2 * np.pi * 2000.0), rel=REL)
    assert {x["type"] for x in r["effects"]} == {"sensor_lag"}
    assert r["verdict"].startswith("explained to the noise floor")


def test_one_sensor_channel_reading_10_percent_low_is_found_on_that_channel(rig, hmbtr, tmp_path, capsys):
    data = _rig_dataset(rig, {"rig_sensor.m_22": 0.9}, tmp_path / "data")
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    e = _only(r, "sensor_channel_gain")
    assert "controller.ch_2.y" in e["target"]  # the NDE sensor, not the DE one
    assert e["parameters"]["gain"] == pytest.approx(0.9, rel=REL)
    assert r["verdict"].startswith("explained to the noise floor")


@pytest.mark.slow
def test_crosstalk_and_a_weak_nde_amplifier_together(rig, hmbtr, tmp_path, capsys):
    """8 % crosstalk into the DE sensor and the NDE axis delivering 82 %: both found, each where it is."""
    truth = {"rig_sensor.m_12": 0.08, "rig_actuator.m_22": 0.82}
    data = _rig_dataset(rig, truth, tmp_path / "data")
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    xt = _only(r, "sensor_crosstalk")
    assert xt["parameters"]["g_12"] == pytest.approx(0.08, rel=REL)
    assert abs(xt["parameters"]["g_21"]) < 0.1 * 0.08
    gain = _only(r, "axis_current_gain")
    assert "amplifier.axis_2.u" in gain["target"]
    assert gain["parameters"]["gain"] == pytest.approx(0.82, rel=REL)
    assert r["verdict"].startswith("explained to the noise floor")
    for e in r["effects"]:  # the report labels both values
        assert e["value_at_acceptance"] is not None
    report = (tmp_path / "cal" / "report.md").read_text()
    assert "value at acceptance" in report and "jointly refitted" in report


@pytest.mark.slow
def test_effect_outside_the_library_is_partly_explained_at_its_band(rig, hmbtr, tmp_path, capsys):
    """A lead network in the sensor path (zero at 500 Hz, pole at 1 kHz): no candidate has phase lead in
    the sensor path, so the verdict must say a residual remains, and where."""
    data = _rig_dataset(rig, {"rig_sensor.lead_hz": 500.0}, tmp_path / "data")
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    assert r["verdict"].startswith("partly explained"), r["verdict"]
    bands = r["verdict_detail"]["bands"]
    assert bands
    # The lead acts from its zero (500 Hz) upwards (phase peak at sqrt(500 * 1000) = 707 Hz, gain 2 above
    # 1 kHz): what the fitted effects cannot absorb must be largest there, not at the low end.
    assert any(b["f_lo_hz"] <= 707.0 <= b["f_hi_hz"] and 350.0 <= b["peak_hz"] <= 1000.0 for b in bands), bands
    assert all(b["error"] > b["noise_floor_error"] for b in bands)
    assert "remains at" in (tmp_path / "cal" / "report.md").read_text()


def test_clean_time_series_gives_no_effect_and_reports_the_time_domain_residual(hmbtr, tmp_path, capsys):
    """Random-excitation records of the nominal loop with 1 % output noise (poor coherence near Nyquist)."""
    from _truth import timeseries_dataset

    # 2^15 samples: 4.9 Hz lines. At 2^14 (9.8 Hz lines) the estimate leaves 1.9 x the floor at 908-977 Hz
    # on exc_DE_x->y_DE_x, where the fundamental FRF is smooth: a bias of the short segments (presumably the
    # folded response, from near 5 kHz - 940 Hz, varying faster than those lines resolve), not noise.
    data = timeseries_dataset(hmbtr, tmp_path / "data", {}, n=2 ** 15, seed=11)
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    assert r["effects"] == [] and r["verdict"].startswith("no effect found"), r["verdict"]
    td = r["time_domain_residual"]
    assert td["relative_rms_after"] == pytest.approx(td["relative_rms_before"], rel=1e-9)
    report = (tmp_path / "cal" / "report.md").read_text()
    assert "Time-domain residual" in report and "Total relative RMS" in report


@pytest.mark.slow
def test_cosimulated_rig_with_a_sensor_delay(rig, hmbtr, tmp_path, capsys):
    """The real path: the rig co-simulated (its FMU stepped by the master) with the example's multisine."""
    from orchestrator.experiments import load_experiment
    from orchestrator.experiments.identify import identify
    from orchestrator.master import SystemSimulator

    sim = SystemSimulator(str(rig), overrides=(("rig_sensor.delay_s", 60e-6),), algorithm="gauss_seidel")
    identify(load_experiment(hmbtr / "experiments" / "multisine.toml"), sim, tmp_path / "data",
             scheduler="serial", progress=False)
    r = _calibrate(hmbtr, tmp_path / "data", tmp_path / "cal", capsys)
    e = _only(r, "sensor_delay")
    assert e["parameters"]["delay"] == pytest.approx(60e-6, rel=REL)
    assert r["error_after"] <= 0.5 * r["error_before"]
    assert not r["verdict"].startswith("no effect found")


"""``rotorcosim calibrate`` on HMBTR data with effects the nominal model lacks (issue 5).

Each "measured" dataset comes from a *truth configuration*: the examples/hmbtr system with parameter
values the nominal one does not have, evaluated by its analytic loop (equal to the co-simulation to
rounding, tests/orchestrator/test_hmbtr_closed_loop.py) or co-simulated, plus complex measurement noise and
a band of lost coherence. ``calibrate`` receives only the dataset directory and the nominal system: the
truth overrides never reach it.
"""

from __future__ import annotations

import json

import pytest
from _truth import truth_dataset
from numpy.testing import assert_allclose

from orchestrator.cli import main

LBF_IN = 4.4482216152605 / 0.0254  # N/m per lbf/in


def _calibrate(system_dir, data, out, capsys):
    rc = main(["calibrate", str(system_dir), "--data", str(data), "--out", str(out), "--scheduler",
               "serial", "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    return json.loads(captured.out)


@pytest.fixture
def hmbtr(built_examples):
    return built_examples / "hmbtr"


def test_housing_mode_is_found_with_its_frequency(hmbtr, tmp_path, capsys):
    truth = {"rotor.pedestal.AMB_NDE.mass": 5.0, "rotor.pedestal.AMB_NDE.frequency_hz": 150.0,
             "rotor.pedestal.AMB_NDE.damping_ratio": 0.04}
    data = truth_dataset(hmbtr, tmp_path / "data", truth)
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    first = r["effects"][0]
    assert first["type"] == "housing_mode" and "AMB_NDE" in first["target"]
    assert_allclose(first["parameters"]["frequency_hz"], 150.0, rtol=0.03)
    assert r["error_after"] <= 0.2 * r["error_before"]
    assert r["error_after_reloaded"] == pytest.approx(r["error_after"], rel=1e-6)  # the written system


def test_actuator_stiffness_change_is_found_within_10_percent(hmbtr, tmp_path, capsys):
    # The example's nominal k_x is now Table 8's measured -2.6 lbf/in (docs/validation_notes/hmbtr_timing.md);
    # the "rig" has the project's magnetic-circuit estimate instead (eqs. 19-20, -2767 N/m).
    k_x = -2767.0882259175146
    assert abs(k_x / (-2.6 * LBF_IN)) > 6  # a real change from the nominal
    truth = {"amplifier.force_law": "linear", "amplifier.position_stiffness": k_x}
    # The controller's bearing stiffness (~6e4 N/m) dwarfs k_x: the change moves the closed-loop FRFs by
    # only a few % RMS, so this dataset is quieter (0.2 %) for "after <= 20 % of before" to be reachable.
    data = truth_dataset(hmbtr, tmp_path / "data", truth, noise=0.002)
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    first = r["effects"][0]
    assert first["type"] == "actuator_stiffness"
    assert_allclose(first["parameters"]["position_stiffness"], k_x, rtol=0.10)
    assert r["error_after"] <= 0.2 * r["error_before"]


def _delay_effect(r):
    """The accepted delay: ``time_delay`` (the controller's), or ``sensor_delay`` on every channel with
    ``time_delay`` among its alternatives (the two give the same FRFs from the excitation, added to the command,
    to the sensor signal: the data cannot tell them apart, and the report must say so)."""
    for e in r["effects"]:
        if e["type"] == "time_delay":
            return e
        if e["type"] == "sensor_delay" and any(a["type"] == "time_delay" for a in e["alternatives"]):
            assert "cannot tell them apart" in e["evidence"]
            return e
    raise AssertionError([(e["type"], e["target"]) for e in r["effects"]])


def test_extra_delay_is_found_within_20_us(hmbtr, tmp_path, capsys):
    data = truth_dataset(hmbtr, tmp_path / "data", {"controller.extra_delay": 120e-6})
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    assert len(r["effects"]) == 1
    assert abs(_delay_effect(r)["parameters"]["delay"] - 120e-6) < 20e-6
    assert r["error_after"] <= 0.2 * r["error_before"]


def test_added_mass_is_found_within_10_percent(hmbtr, tmp_path, capsys):
    data = truth_dataset(hmbtr, tmp_path / "data", {"rotor.added_mass.AMB_NDE": 0.4})
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    first = r["effects"][0]
    assert first["type"] == "added_mass" and "AMB_NDE" in first["target"]
    assert_allclose(first["parameters"]["mass"], 0.4, rtol=0.10)
    assert r["error_after"] <= 0.2 * r["error_before"]


def test_two_effects_together_are_both_found(hmbtr, tmp_path, capsys):
    truth = {"rotor.pedestal.AMB_DE.mass": 8.0, "rotor.pedestal.AMB_DE.frequency_hz": 30.0,
             "rotor.pedestal.AMB_DE.damping_ratio": 0.05, "controller.extra_delay": 100e-6}
    data = truth_dataset(hmbtr, tmp_path / "data", truth)
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    found = {e["type"]: e for e in r["effects"]}
    assert "housing_mode" in found
    assert_allclose(found["housing_mode"]["parameters"]["frequency_hz"], 30.0, rtol=0.03)
    assert abs(_delay_effect(r)["parameters"]["delay"] - 100e-6) < 20e-6
    assert r["error_after"] <= 0.2 * r["error_before"]
    assert (tmp_path / "cal" / "report.md").is_file() and (tmp_path / "cal" / "overlay.png").is_file()


def test_data_the_model_fits_within_noise_gives_no_effect(hmbtr, tmp_path, capsys):
    data = truth_dataset(hmbtr, tmp_path / "data", {}, noise=0.02, seed=3)
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    assert r["effects"] == [] and r["no_effect_found"]
    assert r["augmented_system"] is None
    assert "No effect found" in (tmp_path / "cal" / "report.md").read_text()


def test_thesis_case_housing_modes_and_measured_kx_from_cosimulated_multisine(hmbtr, tmp_path, capsys):
    """HMBTR thesis Sect. 3.7: housing modes near 30 and 150 Hz and a k_x that differs from the model's
    (the thesis: measured -2.6 vs theory -9.03 lbf/in). The example's nominal is now the measured value; the
    "rig" here has the project's magnetic-circuit estimate (-2767 N/m, -15.8 lbf/in): the theory value's
    1.1e3 N/m change is ~2 % of the bearing stiffness, below what this quantized co-simulated dataset resolves.

    The data are co-simulated (nonlinear-capable FMUs, 16-bit converters: quantization noise included)
    with the closed-loop multisine experiment the example ships; the report must name the effects.
    """
    from orchestrator.experiments import load_experiment
    from orchestrator.experiments.identify import identify
    from orchestrator.master import SystemSimulator

    truth = {"rotor.pedestal.AMB_DE.mass": 8.0, "rotor.pedestal.AMB_DE.frequency_hz": 30.0,
             "rotor.pedestal.AMB_DE.damping_ratio": 0.05, "rotor.pedestal.AMB_NDE.mass": 6.0,
             "rotor.pedestal.AMB_NDE.frequency_hz": 150.0, "rotor.pedestal.AMB_NDE.damping_ratio": 0.04,
             "amplifier.force_law": "linear", "amplifier.position_stiffness": -2767.0882259175146}
    sim = SystemSimulator(str(hmbtr), overrides=tuple(sorted(truth.items())), algorithm="gauss_seidel")
    identify(load_experiment(hmbtr / "experiments" / "multisine.toml"), sim, tmp_path / "data",
             scheduler="serial", progress=False)
    r = _calibrate(hmbtr, tmp_path / "data", tmp_path / "cal", capsys)
    housings = sorted(e["parameters"]["frequency_hz"] for e in r["effects"] if e["type"] == "housing_mode")
    assert len(housings) == 2
    assert_allclose(housings, [30.0, 150.0], rtol=0.03)
    assert "actuator_stiffness" in {e["type"] for e in r["effects"]}
    assert r["error_after"] <= 0.2 * r["error_before"]
    report = (tmp_path / "cal" / "report.md").read_text()
    assert "housing_mode" in report and "actuator_stiffness" in report


def test_timeseries_dataset_with_a_housing_mode_finds_it_at_the_nde_bearing(hmbtr, tmp_path, capsys):
    """Time series (one excited input per file, random excitation, output noise) of the loop at h = Ts/4,
    periodic at the record rate: the fundamental-harmonic H1 (the controller's folded frequencies as extra
    regressors) feeds the same calibration; the 150 Hz / 5 kg housing under the NDE bearing must be found,
    and the time-domain residual against the exact periodic model must fall to the output noise."""
    from _truth import timeseries_dataset

    truth = {"rotor.pedestal.AMB_NDE.mass": 5.0, "rotor.pedestal.AMB_NDE.frequency_hz": 150.0,
             "rotor.pedestal.AMB_NDE.damping_ratio": 0.04}
    data = timeseries_dataset(hmbtr, tmp_path / "data", truth, n=2 ** 15, seed=7)
    r = _calibrate(hmbtr, data, tmp_path / "cal", capsys)
    first = r["effects"][0]
    assert first["type"] == "housing_mode" and "AMB_NDE" in first["target"], [e["type"] for e in r["effects"]]
    assert_allclose(first["parameters"]["frequency_hz"], 150.0, rtol=0.10)
    assert_allclose(first["parameters"]["mass"], 5.0, rtol=0.10)
    assert r["error_after"] <= 0.3 * r["error_before"]
    assert r["verdict"].startswith("explained to the noise floor"), r["verdict"]
    td = r["time_domain_residual"]
    # 1e-5 V of output noise on ~5e-4 V of response: a relative RMS of ~0.02 is the noise itself.
    assert td["relative_rms_after"] <= 0.3 * td["relative_rms_before"]
    assert td["relative_rms_after"] < 0.03
    report = (tmp_path / "cal" / "report.md").read_text()
    assert "Time-domain residual" in report and (tmp_path / "cal" / "residual_spectrum.png").is_file()

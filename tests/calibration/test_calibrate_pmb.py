"""The seed's own correction (Marth et al. Sect. 6) found without being told: PMB stiffness 20 % low and the
upper Shore A20 damper 12 K warmer, from a "measured" unbalance run-up of the verification rotor."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from orchestrator.calibration.pmb_model import PmbCalibrationModel
from orchestrator.cli import main

SYSTEM = Path(__file__).resolve().parents[2] / "examples" / "pmb_viscoelastic" / "system.toml"
CASES = [("upper_plane", "upper_pmb"), ("upper_plane", "lower_pmb"), ("lower_plane", "upper_pmb"),
         ("lower_plane", "lower_pmb")]


def _measured(tmp_path, truth: dict, *, noise=0.01):
    model = PmbCalibrationModel.load(SYSTEM, parameter_set="verification")
    for key, value in truth.items():
        comp, param = key.split(".", 1)
        model = model.with_parameter(comp, param, value)
    speed_hz = np.linspace(15.0, 200.0, 60)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        H = model.frf(speed_hz, CASES)
    rng = np.random.default_rng(1)
    H = H * (1 + noise * (rng.normal(size=H.shape) + 1j * rng.normal(size=H.shape)) / np.sqrt(2))
    data = tmp_path / "data"
    data.mkdir()
    lines = ['[experiment]\nkind = "unbalance_response"\nsystem = "pmb_viscoelastic"\n']
    for j, (case, plane) in enumerate(CASES):
        name = f"{case}__{plane}.csv"
        rows = np.column_stack([speed_hz, np.abs(H[:, j]), np.degrees(np.angle(H[:, j]))])
        np.savetxt(data / name, rows, delimiter=",", header="speed_hz,amplitude_m,phase_deg", comments="")
        lines.append(f'[[channels]]\ninput = "{case}"\noutput = "{plane}"\nfile = "{name}"\nunits = "m"\n')
    (data / "dataset.toml").write_text("\n".join(lines))
    return data


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_weaker_magnets_and_warmer_upper_damper_are_both_found(tmp_path, capsys):
    data = _measured(tmp_path, {"pmb.pmb_stiffness_scale": 0.8, "ring_upper.temperature": 298.15 + 12.0})
    rc = main(["calibrate", str(SYSTEM), "--data", str(data), "--out", str(tmp_path / "cal"),
               "--parameter-set", "verification", "--scheduler", "serial", "--json"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    r = json.loads(captured.out)
    found = {e["type"]: e for e in r["effects"]}
    assert set(found) == {"magnet_stiffness", "support_temperature"}
    assert_allclose(found["magnet_stiffness"]["parameters"]["pmb_stiffness_scale"], 0.8, rtol=0.10)
    assert "ring_upper" in found["support_temperature"]["target"]
    assert abs(found["support_temperature"]["parameters"]["temperature"] - 310.15) < 2.0
    assert r["error_after"] <= 0.2 * r["error_before"]
    assert r["error_after_reloaded"] == pytest.approx(r["error_after"], rel=1e-6)
    assert "calibrated" in (tmp_path / "cal" / "augmented" / "system.toml").read_text()

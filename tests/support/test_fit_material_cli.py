"""``rotorcosim fit-material`` end to end, in process (orchestrator/commands/fit_material.py)."""

import json
from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose

from fmus.support.catalog import elastomer_shore_a20
from fmus.support.material import load_material
from orchestrator.cli import main

CSV = (
    Path(__file__).resolve().parents[2]
    / "examples"
    / "pmb_viscoelastic"
    / "materials"
    / "synthetic_isotherms_a20.csv"
)


def test_fit_material_command_writes_material_and_plot(tmp_path, capsys):
    out, png = tmp_path / "a20_fit.toml", tmp_path / "master.png"
    code = main(
        [
            "fit-material",
            str(CSV),
            "--out",
            str(out),
            "--plot",
            str(png),
            "--glass-transition-c",
            "-60",
            "--json",
        ]
    )
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["material"] == str(out) and result["plot"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the shipped CSV is the A20 catalog material with 1 % noise (seed 2026), 7 frequencies per isotherm:
    # |E*| comes back within 1 % at the reference isotherm, within 5 % at the outermost ones (0 and 60 degC,
    # where the shift is least constrained; measured 3.2 %)
    fitted, truth = load_material(out), elastomer_shore_a20()
    w = 2 * np.pi * np.logspace(0, 2, 20)
    for t, rtol in ((298.15, 0.01), (273.15, 0.05), (333.15, 0.05)):
        assert_allclose(np.abs(fitted.complex_modulus(w, t)), np.abs(truth.complex_modulus(w, t)), rtol=rtol)
    assert 0.7 < result["rms_storage_error_pct"] < 2.0 and 0.7 < result["rms_loss_factor_error_pct"] < 2.0


def test_fit_material_bad_csv_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("temperature_c,frequency_hz\n0,1\n")
    assert main(["fit-material", str(bad), "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.csv: header: missing column(s)" in err


def test_fit_material_rejects_a_silly_number_of_terms(tmp_path, capsys):
    assert main(["fit-material", str(CSV), "--out", str(tmp_path / "x.toml"), "--n-terms", "0"]) == 2
    assert "--n-terms: expected 1..60 Maxwell terms, got 0" in capsys.readouterr().err

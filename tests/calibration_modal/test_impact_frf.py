"""FE model updating from impact-test FRFs: a free-free rotor whose section the test stiffens itself; its FRFs
(modal superposition with 1 % modal damping, computed here from the true rotor's mass and stiffness matrices,
plus complex noise) are all the code under test sees besides the nominal rotor file."""

import json
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
import tomli_w

from fmus.rotor.definition import _read_toml, fe_rotor_from_data
from orchestrator.calibration.modal.dataset import read_modal_dataset
from orchestrator.calibration.modal.update import load_inputs, update
from orchestrator.cli import main

NOMINAL = Path(__file__).parent / "rotor_nominal.toml"
FORCE = "DE_end"
RESPONSES = ("DE_end", "probe_1", "disk_1", "mid", "probe_2", "NDE_end")
ZETA = 0.01
NOISE = 0.02  # RMS relative complex noise of a line


def free_free(d):
    d = dict(d)
    d.pop("bearings", None)
    return d


def write_nominal(tmp_path):
    p = tmp_path / "nominal_free_free.toml"
    p.write_text(tomli_w.dumps(free_free(_read_toml(NOMINAL))))
    return p


def impact_dataset(folder: Path, factor: float, seed: int, quantity="acceleration"):
    """FRFs of the free-free nominal rotor with the DE span's E I times ``factor``, force at DE_end in x."""
    d = free_free(_read_toml(NOMINAL))
    d["shaft"][1]["stiffness_diameter"] = 0.06 * factor**0.25
    model = fe_rotor_from_data(d, "true rotor").model()
    M, _, _, K = model.matrices(0.0)
    w2, phi = sla.eigh(K, M)  # mass-normalized undamped modes (rigid-body ones included)
    wr = np.sqrt(np.clip(w2, 0.0, None))
    f = np.arange(20.0, 900.0, 0.25)
    w = 2 * np.pi * f
    dof = lambda s: model.dof(model.station_node(s), "x")  # noqa: E731
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    chans = []
    for s in RESPONSES:
        num = phi[dof(s)] * phi[dof(FORCE)]
        H = (num[None, :] / (wr**2 - w[:, None] ** 2 + 2j * ZETA * wr * w[:, None])).sum(1)
        Y = H * {"displacement": 1, "velocity": 1j * w, "acceleration": -(w**2)}[quantity]
        Y = Y * (1 + NOISE / np.sqrt(2) * (rng.standard_normal(f.size) + 1j * rng.standard_normal(f.size)))
        name = f"{FORCE}_to_{s}.csv"
        np.savetxt(folder / name, np.column_stack([f, Y.real, Y.imag]), delimiter=",",
                   header="frequency_hz,real,imag", comments="")
        chans.append({"force": FORCE, "response": s, "quantity": quantity, "file": name, "noise_relative": NOISE})
    (folder / "dataset.toml").write_text(tomli_w.dumps(
        {"kind": "modal_data", "condition": "free-free", "name": "impact test", "frf": chans}))
    true_f = wr[wr > 2 * np.pi * 20] / (2 * np.pi)
    return folder, true_f[true_f < 900]


def test_stiffened_section_is_found_from_impact_frfs(tmp_path):
    folder, true_f = impact_dataset(tmp_path / "impact", 1.3, seed=1)
    data = read_modal_dataset(folder)
    # three bending modes below 900 Hz, each extracted within 3 sigma of the true rotor's (x plane only)
    assert len(data.modes) == 3
    for m, f in zip(data.modes, true_f[::2], strict=True):
        assert abs(m.frequency_hz - f) < 3 * m.uncertainty_hz
        assert m.uncertainty_hz < 1e-4 * f  # 2 % line noise, 1 % damping, 0.25 Hz lines
    assert all(e.damping_ratio == pytest.approx(ZETA, rel=0.05) for e in data.extracted)
    res = update(*load_inputs(write_nominal(tmp_path), folder))
    assert res.pairing == "MAC"  # shapes from the roving-accelerometer residues
    assert res.status == "explained", res.verdict
    assert len(res.accepted) == 1
    fit = res.accepted[0].fit
    assert fit.candidate == "section_stiffness" and "shaft[1]" in fit.target
    assert fit.values["stiffness_factor"] == pytest.approx(1.3, rel=0.02)
    assert res.before.chi2 > 100 * res.floor_before


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_nothing_injected_in_the_frfs_gives_no_effect(tmp_path, seed):
    folder, _ = impact_dataset(tmp_path / "impact", 1.0, seed=seed, quantity="velocity")
    res = update(*load_inputs(write_nominal(tmp_path), folder))
    assert res.status == "no effect found" and not res.accepted, res.verdict


def test_extracted_frequency_uncertainty_matches_the_scatter(tmp_path):
    z = []
    for seed in range(12):
        folder, true_f = impact_dataset(tmp_path / f"impact{seed}", 1.0, seed=100 + seed, quantity="displacement")
        data = read_modal_dataset(folder)
        z.append([(m.frequency_hz - f) / m.uncertainty_hz for m, f in zip(data.modes, true_f[::2], strict=True)])
    z = np.array(z)
    # normalized errors of 12 noise draws: mean 0 (no bias) and unit scatter (honest sigma), 36 values
    assert abs(z.mean()) < 0.5
    assert 0.65 < z.std() < 1.45


def _edit_and_run(tmp_path, capsys, edit):
    folder, _ = impact_dataset(tmp_path / "impact", 1.0, seed=1)
    p = folder / "dataset.toml"
    import tomllib

    d = tomllib.loads(p.read_text())
    edit(d, folder)
    p.write_text(tomli_w.dumps(d))
    code = main(["calibrate", str(write_nominal(tmp_path)), "--data", str(folder), "--out", str(tmp_path / "o")])
    return code, capsys.readouterr().err.strip(), p


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        (lambda d, f: d["frf"][0].pop("noise_relative"), "frf[0].noise_relative", "missing"),
        (lambda d, f: d["frf"][1].update(response="nowhere"), "frf[1].response", "not in the rotor"),
        (lambda d, f: d["frf"][0].update(quantity="strain"), "frf[0].quantity", "must be one of"),
        (lambda d, f: d.update(modes=[{"frequency_hz": 100.0, "uncertainty_hz": 1.0}]), "frf", "not both"),
        (lambda d, f: (f / d["frf"][2]["file"]).write_text("frequency_hz,real,imag\n1,2\n"), "line 2",
         "expected 3 or 4 columns"),
    ],
)
def test_bad_frf_datasets_give_one_line_errors(tmp_path, capsys, edit, field, message):
    code, err, _ = _edit_and_run(tmp_path, capsys, edit)
    assert code == 2
    assert len(err.splitlines()) == 1, err
    assert field in err and message in err, err


def test_cli_reports_the_frf_extraction(tmp_path, capsys):
    folder, _ = impact_dataset(tmp_path / "impact", 1.3, seed=2)
    out = tmp_path / "out"
    assert main(["calibrate", str(write_nominal(tmp_path)), "--data", str(folder), "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert [e["type"] for e in payload["effects"]] == ["section_stiffness"]
    assert len(payload["frf_channels"]) == len(RESPONSES) and len(payload["extracted_modes"]) == 3
    assert "Modes extracted from 6 impact-test FRF channels" in (out / "report.md").read_text()

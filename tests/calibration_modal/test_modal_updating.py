"""FE model updating from modal data: effects the code does not see, injected into the rotor that made the
synthetic data, must be found (and nothing where nothing was injected; a residual left where the effect is
outside the library).

The test builds the "true" rotor by its own edits of the nominal file's contents, computes its modes with the
rotor physics, adds Gaussian noise of the stated uncertainty, and hands only the nominal rotor file and the
dataset to the code under test.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from fmus.rotor.definition import _read_toml, fe_rotor_from_data
from fmus.rotor.modal import modes
from orchestrator.calibration.modal.update import load_inputs, update
from orchestrator.cli import main

NOMINAL = Path(__file__).parent / "rotor_nominal.toml"
STATIONS = {"DE_end": 0, "DE": 1, "probe_1": 3, "disk_1": 4, "mid": 6, "disk_2": 8, "probe_2": 9, "NDE": 11,
            "NDE_end": 12}
SIGMA = 0.001  # 0.1 % frequency uncertainty (1 sigma), an impact test with fine resolution


def true_rotor(effect: str) -> dict:
    d = _read_toml(NOMINAL)
    if effect == "stiffened_section":  # e.g. a shrink-fitted sleeve on the DE span: E I x 1.3
        d["shaft"][1]["stiffness_diameter"] = 0.06 * 1.3**0.25
    elif effect == "sensor_mass":  # an accelerometer and its mount, 0.8 kg at probe_1
        d.setdefault("point_masses", []).append({"node": 3, "mass": 0.8})
    elif effect == "soft_bearing":  # the DE support 40 % softer
        d["bearings"][0]["kxx"] = d["bearings"][0]["kyy"] = 1.2e7
    elif effect == "disk_off":  # impeller 1 one node towards NDE
        d["disks"][0]["node"] = 5
    elif effect == "both_bearings_in":  # both supports one node inward (a pair of discrete moves)
        d["bearings"][0]["node"], d["bearings"][1]["node"] = 2, 10
    elif effect == "bearing_damping":  # outside the library: damped supports (squeeze film)
        for b in d["bearings"]:
            b["cxx"] = b["cyy"] = 3000.0
    return d


def synthetic_dataset(path, effect, seed, *, shapes, n_modes=8, damping=False):
    model = fe_rotor_from_data(true_rotor(effect), "true rotor").model()
    res = modes(model, 0.0, keep_shapes=True)
    rng = np.random.default_rng(seed)
    out, last = [], None
    for j, f in enumerate(res.frequency_hz):
        if last is not None and abs(f - last) < 1e-6 * f:  # the second plane of a repeated root
            continue
        last = f
        entry = {"frequency_hz": float(f * (1 + SIGMA * rng.standard_normal())), "uncertainty_pct": 100 * SIGMA}
        if damping:
            entry["damping_ratio"] = float(res.damping_ratio[j])
            entry["damping_uncertainty"] = 0.002
        if shapes:
            x = res.shapes[[4 * n for n in STATIONS.values()], j]
            if np.abs(x).max() < 1e-9 * np.abs(res.shapes[:, j]).max():
                x = res.shapes[[4 * n + 1 for n in STATIONS.values()], j]  # the y-plane member
            x = (x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))).real
            x = x / np.abs(x).max()
            entry["shape"] = {s: float(v + 0.02 * rng.standard_normal()) for s, v in zip(STATIONS, x, strict=True)}
        out.append(entry)
        if len(out) == n_modes:
            break
    path.write_text(tomli_w.dumps({"kind": "modal_data", "condition": "supported", "modes": out}))
    return path


@pytest.mark.parametrize(
    ("effect", "shapes", "candidate", "target", "parameter", "value", "tol"),
    [
        ("stiffened_section", False, "section_stiffness", "shaft[1]", "stiffness_factor", 1.3, 0.03),
        ("sensor_mass", True, "added_mass", "probe_1", "mass", 0.8, 0.15),
        ("soft_bearing", False, "bearing_stiffness", "bearings[0]", "stiffness_factor", 0.6, 0.03),
        ("disk_off", True, "moved_element", "disks[0]", None, None, None),
    ],
)
def test_injected_effect_is_found_and_explains_the_data(tmp_path, effect, shapes, candidate, target, parameter,
                                                        value, tol):
    ds = synthetic_dataset(tmp_path / "modal.toml", effect, seed=1, shapes=shapes)
    rf, data = load_inputs(NOMINAL, ds)
    res = update(rf, data)
    assert res.pairing == ("MAC" if shapes else "order")
    assert res.status == "explained", res.verdict
    assert len(res.accepted) == 1
    fit = res.accepted[0].fit
    assert fit.candidate == candidate and target in fit.target
    if parameter:
        assert fit.values[parameter] == pytest.approx(value, rel=tol)
    else:
        assert "-> 5" in fit.target
    assert res.before.chi2 > 5 * res.floor_before  # the effect is well above the noise before


def test_two_bearings_moved_are_found_as_one_pair_of_moves(tmp_path):
    ds = synthetic_dataset(tmp_path / "modal.toml", "both_bearings_in", seed=1, shapes=False)
    res = update(*load_inputs(NOMINAL, ds))
    assert res.status == "explained", res.verdict
    assert len(res.accepted) == 1
    fit = res.accepted[0].fit
    assert fit.candidate == "moved_element + moved_element" and fit.k == 2
    assert {c.field: c.after for c in fit.changes} == {"bearings[0].node": "2", "bearings[1].node": "10"}


def test_nothing_injected_gives_no_effect_over_ten_noise_draws(tmp_path):
    for seed in range(10):
        ds = synthetic_dataset(tmp_path / f"modal{seed}.toml", "none", seed=seed, shapes=False)
        res = update(*load_inputs(NOMINAL, ds))
        assert res.status == "no effect found", (seed, res.verdict)
        assert not res.accepted


def test_effect_outside_the_library_leaves_a_residual(tmp_path):
    ds = synthetic_dataset(tmp_path / "modal.toml", "bearing_damping", seed=3, shapes=False, damping=True)
    res = update(*load_inputs(NOMINAL, ds))
    assert res.residual_left
    assert res.status in ("no effect found", "partly explained")
    assert "residual left" in res.verdict


def test_cli_writes_an_augmented_rotor_that_reproduces_the_fit(tmp_path, capsys):
    ds = synthetic_dataset(tmp_path / "modal.toml", "soft_bearing", seed=2, shapes=True)
    out = tmp_path / "out"
    assert main(["calibrate", str(NOMINAL), "--data", str(ds), "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["effects"][0]["type"] == "bearing_stiffness"
    assert payload["chi2_after_reloaded"] == pytest.approx(payload["chi2_after"], rel=1e-9)
    text = (out / "rotor_nominal_updated.toml").read_text()
    assert "# effect: bearing_stiffness at bearings[0] DE" in text and "bearings[0].kxx" in text
    report = (out / "report.md").read_text()
    assert "| mode | speed [rpm] | measured [Hz]" in report and report.count("| mode ") == 1 + 8
    assert (out / "frequencies.png").stat().st_size > 1000 and (out / "mac.png").stat().st_size > 1000
    assert json.loads((out / "updating.json").read_text())["verdict"].startswith("explained")


@pytest.mark.parametrize(
    ("edit", "field", "message"),
    [
        (lambda d: d["modes"][0].pop("frequency_hz"), "modes[0].frequency_hz", "missing required field"),
        (lambda d: d["modes"][1].update(uncertainty_hz=-1.0), "modes[1].uncertainty_hz", "must be > 0"),
        (lambda d: [m.update(shape={"DE": 1.0, "nowhere": 1.0}) for m in d["modes"]], "modes[0].shape.nowhere",
         "station not in"),
        (lambda d: d.update(condition="free-free"), "condition", "free-free dataset, but the rotor"),
    ],
)
def test_bad_modal_datasets_give_one_line_errors(tmp_path, capsys, edit, field, message):
    d = {"kind": "modal_data", "modes": [{"frequency_hz": 60.0, "uncertainty_hz": 0.1},
                                    {"frequency_hz": 180.0, "uncertainty_hz": 0.2}]}
    edit(d)
    p = tmp_path / "bad.toml"
    p.write_text(tomli_w.dumps(d))
    assert main(["calibrate", str(NOMINAL), "--data", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert str(p) in err and field in err and message in err

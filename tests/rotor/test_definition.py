"""Bad rotor files give one-line DefinitionErrors naming file and field (CLI exit code 2)."""

import json
from pathlib import Path

import pytest

from fmus.errors import DefinitionError
from fmus.rotor import load_rotor
from orchestrator.cli import main

GOOD = """
kind = "fe"
name = "t"
[[materials]]
name = "steel"
youngs_modulus = 2.1e11
poisson = 0.3
density = 7800.0
[[shaft]]
length = 1.0
outer_diameter = 0.05
material = "steel"
n_elements = 4
[[bearings]]
name = "B1"
node = 0
kxx = 1e7
kyy = 1e7
[[bearings]]
name = "B2"
node = 4
kxx = 1e7
kyy = 1e7
"""

CASES = [
    ("negative length", ("length = 1.0", "length = -1.0"), r"shaft\[0\]\.length: must be > 0"),
    (
        "zero diameter",
        ("outer_diameter = 0.05", "outer_diameter = 0.0"),
        r"shaft\[0\]\.outer_diameter: must be > 0",
    ),
    ("bearing on missing node", ("node = 4", "node = 9"), r"bearings\[1\]\.node: node 9 does not exist"),
    ("NaN", ('kxx = 1e7\nkyy = 1e7\n"""', ""), None),  # placeholder replaced below
    ("unknown key", ("n_elements = 4", 'n_elements = 4\ncolour = "red"'), r"shaft\[0\]\.colour: unknown key"),
    (
        "missing field",
        ('material = "steel"\nn_elements', "n_elements"),
        r"shaft\[0\]\.material: missing required field",
    ),
]
CASES[3] = (
    "NaN",
    ("youngs_modulus = 2.1e11", "youngs_modulus = nan"),
    r"materials\[0\]\.youngs_modulus: must be finite",
)


def write(tmp_path, text):
    p = tmp_path / "rotor.toml"
    p.write_text(text)
    return p


def test_good_file_loads(tmp_path):
    d = load_rotor(write(tmp_path, GOOD))
    assert d.shaft.length.size == 4 and len(d.connections) == 2


@pytest.mark.parametrize("label,edit,pattern", CASES, ids=[c[0] for c in CASES])
def test_bad_rotor_file_is_one_line_error_naming_file_and_field(tmp_path, capsys, label, edit, pattern):
    old, new = edit
    assert old in GOOD
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(DefinitionError, match=pattern):
        load_rotor(p)
    code = main(["modes", str(p), "--json"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1
    assert str(p) in err


def test_cli_modes_json_sorted_with_whirl(tmp_path, capsys):
    p = write(tmp_path, GOOD)
    assert main(["modes", str(p), "--speed-rpm", "3000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    f = [m["frequency_hz"] for m in out["modes"]]
    assert f == sorted(f) and len(f) > 4
    assert {m["whirl"] for m in out["modes"]} <= {"forward", "backward", "none"}
    assert "forward" in {m["whirl"] for m in out["modes"]}


def test_cli_campbell_json_and_plot(tmp_path, capsys):
    p = write(tmp_path, GOOD)
    png = tmp_path / "c.png"
    assert main(["campbell", str(p), "--speeds-rpm", "0:30000:31", "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["critical_speeds_rpm"]) >= 1
    assert png.stat().st_size > 1000
    assert main(["campbell", str(p), "--speeds-rpm", "bad", "--json"]) == 2


def test_fe_file_without_reduction_table_cannot_become_a_linear_model(tmp_path):
    from fmus.rotor import load_linear_model

    with pytest.raises(DefinitionError, match=r"reduction: missing required field"):
        load_linear_model(write(tmp_path, GOOD))


def test_reduction_naming_an_unknown_station_is_rejected(tmp_path):
    text = GOOD + '[stations]\nmid = 2\n[reduction]\ninputs = ["mid"]\noutputs = ["tip"]\n'
    with pytest.raises(DefinitionError, match=r"reduction\.outputs\[0\]: unknown station 'tip'"):
        load_rotor(write(tmp_path, text))


def test_modal_file_with_wrong_matrix_shape_is_rejected(tmp_path):
    src = (Path(__file__).resolve().parents[2] / "examples" / "hmbtr" / "rotor.toml").read_text()
    bad = src.replace("[-9.0, 11.2],\n]", "]", 1)
    with pytest.raises(DefinitionError, match=r"modal\.input_shapes: must be 5 rows x 2 columns"):
        load_rotor(write(tmp_path, bad))

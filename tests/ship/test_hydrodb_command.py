"""``rotorcosim hydrodb`` on a tiny hull (coarse mesh, two frequencies): runs, writes a readable file."""

import json

import pytest

from fmus.ship.hydrodb import load_hydrodb
from orchestrator.cli import main

pytest.importorskip("capytaine")

TINY = """
[hull]
length_pp = 100.0
breadth = 20.0
draft = 5.0
block_coefficient = 0.85
depth = 10.0
[loading]
gm_transverse = 2.0
roll_gyration_radius = 7.0
pitch_gyration_radius = 25.0
yaw_gyration_radius = 25.0
[mesh]
n_midbody = 2
n_end = 3
n_bottom = 2
n_side = 2
[bem]
omega_min = 0.5
omega_max = 0.8
n_omega = 2
headings_deg = [0.0, 180.0]
"""


def test_hydrodb_command_writes_database(tmp_path, capsys):
    hull = tmp_path / "hull.toml"
    hull.write_text(TINY)
    out = tmp_path / "db.nc"
    assert main(["hydrodb", "--hull", str(hull), "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["n_omega"] == 2 and result["path"] == str(out)
    db = load_hydrodb(out)
    assert db.added_mass.shape == (2, 6, 6)
    # heave stiffness of the tiny hull by hand: rho g C_B L B
    assert abs(db.hydrostatic_stiffness_bem[2, 2] / (1025 * 9.81 * 0.85 * 100 * 20) - 1) < 1e-9


def test_hydrodb_command_bad_hull_is_one_line_error(tmp_path, capsys):
    hull = tmp_path / "hull.toml"
    hull.write_text(TINY.replace("block_coefficient = 0.85", "block_coefficient = 0.5"))
    assert main(["hydrodb", "--hull", str(hull), "--out", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hull.toml: block_coefficient" in err[0]

"""``rotorcosim demo`` (the README's main job) end to end, on a copy of the examples."""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path

import numpy as np

from orchestrator.cli import main

ROOT = Path(__file__).resolve().parents[2]


def test_demo_builds_native_fmus_levitates_and_identifies(tmp_path, capsys):
    examples = tmp_path / "examples"
    shutil.copytree(ROOT / "examples", examples, ignore=shutil.ignore_patterns("resources", "*.fmu"))
    assert main(["demo", "--out", str(tmp_path / "out"), "--examples", str(examples), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    # The FE rotor's first critical speeds (Campbell): the HMBTR build has three in 0-20000 rpm.
    assert len(summary["critical_speeds_rpm"]) >= 3
    # Levitation from 0.1 mm off centre: the loop pulls the rotor back to within 1 um at 0.5 s.
    assert max(summary["levitation_final_offset_um"]) < 1.0
    for plot in summary["plots"]:
        assert Path(plot).stat().st_size > 10_000
    # The controller installed into the example is the native one (no Python inside).
    with zipfile.ZipFile(examples / "hmbtr" / "resources" / "controller.fmu") as z:
        names = z.namelist()
    assert any(n.startswith("binaries/linux64/") for n in names)
    assert not any("pythonfmu" in n for n in names)
    rows = np.loadtxt(tmp_path / "out" / "levitation.csv", delimiter=",", skiprows=1)
    assert rows.shape[0] == 10_001  # 0.5 s at the SSD's declared 50 us

"""The rotor reproduction runners behind ``rotorcosim reproduce`` (examples/*/reproduce*.toml)."""

import json
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from orchestrator.cli import main
from orchestrator.runners import get_runner

EX = Path(__file__).resolve().parents[2] / "examples"


def test_onboard_rotor_reproduce_runs_and_reports_every_row(capsys):
    # The rotor-model runs only (the base-translation run co-simulates and needs built FMUs:
    # tests/orchestrator/test_onboard_base_translation.py covers it).
    runs = ["--only", "modes_1700", "--only", "critical_speeds"]
    assert main(["reproduce", str(EX / "onboard_rotor"), *runs, "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert len(table["rows"]) == 12
    assert all(isinstance(r["model"], float) for r in table["rows"])
    axial = next(r for r in table["rows"] if r["quantity"] == "axial mode")
    assert_allclose(axial["model"], 4.22, rtol=1e-2)


def test_modes_runner_on_appendix_b_gives_table6_frequencies():
    out = get_runner("rotor_modes")(EX / "hmbtr", rotor="rotor.toml")
    assert_allclose(out["frequencies_hz"], [112.0, 245.0, 478.0], rtol=1e-2)
    assert out["n_rigid"] == 2


def test_bearing_stiffness_variant_raises_critical_speeds():
    run = get_runner("rotor_campbell")
    args = dict(rotor="rotor_fe.toml", speeds_rpm=[0.0, 16000.0, 81])
    low = run(EX / "hmbtr", **args)["critical_speeds_rpm"]
    high = run(EX / "hmbtr", **args, bearing_stiffness={"AMB_DE": 8.756e5, "AMB_NDE": 8.756e5})[
        "critical_speeds_rpm"
    ]
    assert len(low) == len(high) == 3
    assert all(h > lo for h, lo in zip(high, low, strict=True))


def test_unknown_bearing_in_variant_is_a_definition_error():
    from fmus.errors import DefinitionError

    with pytest.raises(DefinitionError, match="bearings.nope"):
        get_runner("rotor_modes")(EX / "hmbtr", rotor="rotor_fe.toml", bearing_stiffness={"nope": 1.0})

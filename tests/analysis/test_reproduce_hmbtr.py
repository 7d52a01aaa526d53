"""``rotorcosim reproduce examples/hmbtr`` runs on the built examples and carries the control-design rows
beside the rotor rows; the control numbers are those of the analyses run directly."""

import json
import math

import numpy as np
from numpy.testing import assert_allclose

from orchestrator.cli import main


def test_reproduce_hmbtr_runs_with_control_and_rotor_rows(built_examples, capsys):
    assert main(["reproduce", str(built_examples / "hmbtr"), "--json"]) == 0
    rows = {r["quantity"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    siso = rows["peak sensitivity, SISO PID (max of DE, NDE)"]
    modal = rows["peak sensitivity, modal (max of DE, NDE)"]
    assert siso["seed"] == 4.06 and modal["seed"] == 1.65
    for r in (
        siso,
        modal,
        rows["peak NDE compliance reduction, modal vs SISO"],
        rows["unbalance displacement reduction at first bending (NDE AMB)"],
    ):
        assert isinstance(r["model"], float) and math.isfinite(r["model"]), r["quantity"]
    assert rows["ISO 14839-3 zone, SISO PID"]["model"] in "ABCD"
    assert rows["first bending mode (Appendix B model)"]["seed"] == 112.0  # merged rotor rows
    assert abs(rows["first bending mode (Appendix B model)"]["deviation_pct"]) < 1.0


def test_reproduce_sensitivity_row_equals_the_iso14839_command(built_examples, capsys):
    main(["reproduce", str(built_examples / "hmbtr"), "--only", "control_designs", "--json"])
    rows = {r["quantity"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    main(["iso14839", str(built_examples / "hmbtr"), "--json"])
    cmd = json.loads(capsys.readouterr().out)
    assert rows["peak sensitivity, SISO PID (max of DE, NDE)"]["model"] == max(c["peak"] for c in cmd["channels"])


def test_continuous_design_model_is_the_limit_of_the_sampled_loop(built_examples):
    """The delay-free continuous model of the evidence rows is built from the same parameters as the
    analytic loop: with the communication step and controller period shrunk to 10 us the sampled loop's
    sensitivity converges to it (within 5 % up to 50 Hz). The modal example at its declared, faithfully timed
    configuration (200 us controller, 50 us step) is also within 5 % below 50 Hz but not equal: the sampled
    loop keeps the DAC hold's half-sample delay (1.8 degrees at 50 Hz). (Under the co-simulation's old
    timing, about 1.5 samples of loop delay, it differed by more than 20 %.)"""
    from orchestrator.analysis import analytic_sensitivity, system_loop
    from orchestrator.runners.hmbtr import continuous_sensitivity

    f = np.array([1.0, 5.0, 10.0, 20.0, 50.0])
    for system in ("hmbtr", "hmbtr_modal"):
        _, S_c, poles = continuous_sensitivity(built_examples / "hmbtr", system=f"../{system}", frequency_hz=f)
        S_c = np.diagonal(S_c, axis1=1, axis2=2)
        fine = system_loop(built_examples / system, step_size=1e-5, overrides={"controller.sample_period": 1e-5})
        assert poles.real.max() < 0
        assert_allclose(analytic_sensitivity(fine, frequency_hz=f).S, S_c, rtol=0.05)
    coarse = analytic_sensitivity(system_loop(built_examples / "hmbtr_modal"), frequency_hz=f).S
    assert 0.005 * np.abs(S_c).max() < np.abs(coarse - S_c).max() < 0.05 * np.abs(S_c).max()
